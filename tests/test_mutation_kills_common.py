"""The shared optimiser machinery's edges that mutation testing found untested
(tools/results/mutation.md): the best point is the first found at its fitness, the smallest
population is accepted, a callback sees its results as in progress (status -1), bounds of the
wrong shape and their first bad pair are refused by name, and a run that ends before its
budget without being stopped says its method's convergence test stopped it (status 2)."""

from __future__ import annotations

import numpy as np
import pytest

from suav_sitl.optim import minimize
from suav_sitl.optim._common import MIN_POP_SIZE, Run, as_bounds

BOUNDS = [(-1.0, 1.0)] * 3


def flat(X):
    return np.zeros(len(X))


def test_the_best_point_is_the_first_found_at_its_fitness():
    """On a flat objective every point ties the best: none replaces the first."""
    seen = []
    result = minimize(
        flat,
        BOUNDS,
        "pso",
        pop_size=6,
        max_iter=5,
        seed=1,
        callback=lambda r: seen.append(r.x.copy()),
    )
    assert len(seen) == 5
    for x in seen:
        np.testing.assert_array_equal(x, result.x)


def test_the_smallest_population_is_accepted_and_one_fewer_refused():
    assert MIN_POP_SIZE == 5
    assert minimize(flat, BOUNDS, "woa", pop_size=5, max_iter=1, seed=0).nfev == 10
    with pytest.raises(ValueError, match="pop_size must be an integer of at least 5"):
        minimize(flat, BOUNDS, "woa", pop_size=4, max_iter=1, seed=0)


def test_a_callback_sees_each_result_in_progress():
    statuses = []
    result = minimize(
        flat,
        BOUNDS,
        "gwo",
        pop_size=5,
        max_iter=3,
        seed=0,
        callback=lambda r: statuses.append((r.status, r.message)),
    )
    assert statuses == [(-1, "in progress")] * 3
    assert result.status == 0


@pytest.mark.parametrize(
    "bounds", [np.zeros((3, 3)), np.zeros((0, 2)), [(0.0, 1.0, 2.0)]], ids=["3x3", "0x2", "1x3"]
)
def test_bounds_that_are_not_low_high_pairs_are_refused(bounds):
    with pytest.raises(ValueError, match="non-empty sequence of \\(low, high\\) pairs"):
        as_bounds(bounds)


def test_the_first_bad_pair_is_named():
    with pytest.raises(ValueError, match=r"pair 1 is \(2.0, 1.0\)"):
        as_bounds([(0.0, 1.0), (2.0, 1.0), (3.0, 3.0)])


def test_a_run_that_ends_before_its_budget_reports_its_convergence_test():
    run = Run(flat, True, None, "test")
    for _ in range(3):
        run.evaluate(np.zeros((5, 2)))
    result = run.result(max_iter=10)
    assert result.status == 2 and result.nit == 2
    assert result.message == "The method's own convergence test stopped it at iteration 2."
