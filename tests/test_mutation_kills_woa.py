"""WOA's edges that mutation testing found untested (tools/results/mutation.md): a whale with
p < 0.5 searches toward a random whale (eq. 35) when |A| >= 1, the bound included, and
encircles the leader (eq. 31) when |A| < 1. A = 2 a r1 - a is exactly +-1 for a = 2 and
r1 = 0.75 or 0.25, draws that numpy's generator can make. A whale with p = 0.5, the bound
included, spirals (eq. 34)."""

from __future__ import annotations

import numpy as np
import pytest

from suav_sitl.optim.woa import whale_moves


class ScriptedDraws:
    """Stands for the generator: hands out given values in the order whale_moves asks for
    them (r1 for A, r2 for C, p, then l and the random whales' indices)."""

    def __init__(self, r1: float, r2: float, p: float, mate: list[int]):
        self.randoms = [r1, r2, p]
        self.mate = mate

    def random(self, n):
        return np.full(n, self.randoms.pop(0))

    def uniform(self, low, high, n):
        return np.zeros(n)

    def integers(self, n, size):
        return np.array(self.mate)


X = np.array([[0.0, 1.0], [10.0, -4.0]])
TARGET = np.array([3.0, 2.0])
A_IS_ONE = {"r1": 0.75, "A": 1.0}
A_IS_MINUS_ONE = {"r1": 0.25, "A": -1.0}


@pytest.mark.parametrize("case", [A_IS_ONE, A_IS_MINUS_ONE])
def test_a_whale_at_the_bound_of_a_searches_toward_a_random_whale(case):
    r2 = 0.25
    draws = ScriptedDraws(r1=case["r1"], r2=r2, p=0.2, mate=[1, 0])
    moved = whale_moves(draws, X, TARGET, a=2.0, b=1.0)
    mates, C = X[[1, 0]], 2 * r2
    assert np.array_equal(moved, mates - case["A"] * np.abs(C * mates - X))  # eq. 35


def test_a_whale_just_inside_the_bound_encircles_the_leader():
    r1, r2, a = np.nextafter(0.75, 0.0), 0.25, 2.0
    draws = ScriptedDraws(r1=r1, r2=r2, p=0.2, mate=[1, 0])
    moved = whale_moves(draws, X, TARGET, a=a, b=1.0)
    A, C = 2 * a * r1 - a, 2 * r2
    assert abs(A) < 1.0
    assert np.array_equal(moved, TARGET - A * np.abs(C * TARGET - X))  # eq. 31


@pytest.mark.parametrize("r1", [0.75, 0.6])  # |A| = 1 and |A| = 0.4
def test_a_whale_at_p_one_half_spirals_around_the_leader(r1):
    """Eq. 34 takes the spiral for p >= 0.5, the bound included, whatever |A|; with l = 0 the
    spiral puts the whale at X* + |X* - X| (eq. 33)."""
    draws = ScriptedDraws(r1=r1, r2=0.25, p=0.5, mate=[1, 0])
    moved = whale_moves(draws, X, TARGET, a=2.0, b=1.0)
    assert np.array_equal(moved, TARGET + np.abs(TARGET - X))
