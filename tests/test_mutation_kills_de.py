"""DE's edge that mutation testing found untested (tools/results/mutation.md): like every
method it runs its whole budget, ``max_iter`` iterations, even when its population has
converged. scipy's differential evolution stops once the spread of the population's
energies falls to ``atol + tol * |mean|``; with ``atol = -inf`` it never does."""

from __future__ import annotations

import numpy as np

from suav_sitl.optim import minimize


def test_de_runs_its_whole_budget_on_a_converged_population():
    """A flat objective: every energy equal from the first population on, spread 0."""
    result = minimize(
        lambda X: np.zeros(len(X)), [(-1.0, 1.0)] * 3, method="de", pop_size=8, max_iter=12, seed=3
    )
    assert result.nit == 12 and len(result.history) == 13
