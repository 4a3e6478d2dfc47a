"""GWO's edge that mutation testing found untested (tools/results/mutation.md): the
reference code's leader rule (`reference_leaders`) returns alpha, beta and delta, three
positions and their three fitnesses, and drops a replaced leader instead of moving it down a
rank (so wolves that come in falling order leave beta and delta empty); as in that code, a
wolf must be strictly better than a leader to take its place, alpha included; and the wolves
and their fitnesses must pair up one to one."""

from __future__ import annotations

import numpy as np
import pytest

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


def test_a_wolf_that_only_ties_alpha_does_not_replace_it():
    L, Lf = reference_leaders(X, np.array([1.0, 1.0, 2.0]), None)
    assert np.array_equal(L[0], X[0])
    assert np.array_equal(Lf, [1.0, 2.0, np.inf])
    L, Lf = reference_leaders(X[1:], np.array([1.0, 0.5]), (L, Lf))  # ties alpha, then beats it
    assert np.array_equal(L[0], X[2])
    assert np.array_equal(Lf, [0.5, 2.0, np.inf])


@pytest.mark.parametrize("n", [2, 4])
def test_wolves_and_fitnesses_that_do_not_pair_up_are_refused(n):
    with pytest.raises(ValueError):
        reference_leaders(X, np.arange(n, dtype=float), None)
