"""GWO's edge that mutation testing found untested (tools/results/mutation.md): the
reference code's leader rule (`reference_leaders`) returns alpha, beta and delta, three
positions and their three fitnesses, and drops a replaced leader instead of moving it down a
rank (so wolves that come in falling order leave beta and delta empty); as in that code, a
wolf must be strictly better than a leader to take its place."""

from __future__ import annotations

import numpy as np

from suav_sitl.optim.gwo import reference_leaders

X = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])


def test_wolves_in_rising_order_fill_alpha_beta_and_delta():
    L, Lf = reference_leaders(X, np.array([1.0, 2.0, 3.0]), None)
    assert np.array_equal(L, X)
    assert np.array_equal(Lf, [1.0, 2.0, 3.0])


def test_wolves_in_falling_order_leave_only_alpha():
    L, Lf = reference_leaders(X, np.array([3.0, 2.0, 1.0]), None)
    assert np.array_equal(L[0], X[2])
    assert np.array_equal(Lf, [1.0, np.inf, np.inf])


def test_a_wolf_that_only_ties_a_leader_does_not_take_a_rank():
    wolves = np.vstack([X, [[6.0, 7.0]]])
    L, Lf = reference_leaders(wolves, np.array([1.0, 2.0, 2.0, 4.0]), None)  # ties beta
    assert np.array_equal(Lf, [1.0, 2.0, 4.0])
    assert np.array_equal(L, wolves[[0, 1, 3]])
    L, Lf = reference_leaders(wolves, np.array([1.0, 2.0, 3.0, 3.0]), None)  # ties delta
    assert np.array_equal(L, wolves[:3])
