"""``optim.minimize``'s edges that mutation testing found untested
(tools/results/mutation.md): ``gsa:paper`` is Rashedi et al. as printed, fitness masses and
no gbest term (the planning test compares it with the default only, which differs in both);
and a negative iteration budget is refused, as a fractional one is."""

from __future__ import annotations

import numpy as np
import pytest

from suav_sitl.optim import minimize


def sphere(X):
    return np.sum((X - 0.3) ** 2, axis=1)


BOUNDS = [(-1.0, 1.0)] * 3


def test_gsa_paper_is_fitness_masses_without_the_gbest_term():
    paper = minimize(sphere, BOUNDS, "gsa:paper", pop_size=10, max_iter=15, seed=2)
    printed = minimize(
        sphere, BOUNDS, "gsa", pop_size=10, max_iter=15, seed=2, mass="fitness", gbest=False
    )
    guided = minimize(
        sphere, BOUNDS, "gsa", pop_size=10, max_iter=15, seed=2, mass="fitness", gbest=True
    )
    np.testing.assert_array_equal(paper.history, printed.history)
    np.testing.assert_array_equal(paper.x, printed.x)
    assert not np.array_equal(paper.history, guided.history)


@pytest.mark.parametrize("max_iter", [-1, -2, 2.5])
def test_an_iteration_budget_that_is_not_a_whole_number_of_iterations_is_refused(max_iter):
    with pytest.raises(ValueError, match="max_iter must be a non-negative integer"):
        minimize(sphere, BOUNDS, "pso", pop_size=5, max_iter=max_iter, seed=0)


def test_no_iterations_is_a_budget():
    assert minimize(sphere, BOUNDS, "pso", pop_size=5, max_iter=0, seed=0).nit == 0
