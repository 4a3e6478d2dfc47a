"""GWO's edge that mutation testing found untested (tools/results/mutation.md): the
reference code's leader rule (`reference_leaders`) returns alpha, beta and delta, three
positions and their three fitnesses, and drops a replaced leader instead of moving it down a
rank (so wolves that come in falling order leave beta and delta empty)."""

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
