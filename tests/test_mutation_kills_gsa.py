"""GSA's edges that mutation testing found untested (tools/results/mutation.md): the masses
of eqs. 15-16 as printed, with infinite fitness and a single agent; Kbest never below one
agent; the pull of eqs. 9-10 against a sum written out by hand, whatever G M_j is; and the
unit space, an affine map of the agents onto the bounds."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from test_mutation_kills_pso import Recorder as FirstThenLater

from suav_sitl.optim import minimize
from suav_sitl.optim.gsa import _pull, kbest, masses, rank_masses


@pytest.mark.parametrize("f", [[1.0, 2.0, 4.0, 3.0], [-2.0, 1.0, 2.0], [-5.0, -7.0, -6.5]])
def test_fitness_masses_are_eq_15_normalised_by_eq_16(f):
    """Any signs: best + worst may be 0 (the second case), best - worst never is here."""
    f = np.array(f)
    best, worst = f.min(), f.max()
    m = (f - worst) / (best - worst)
    np.testing.assert_allclose(masses(f), m / m.sum(), rtol=0, atol=1e-15)


def test_infeasible_agents_weigh_nothing_and_the_rest_keep_eq_15():
    f = np.array([np.inf, 1.0, 3.0, 2.0, np.inf])
    np.testing.assert_allclose(masses(f), [0.0, 2 / 3, 0.0, 1 / 3, 0.0], rtol=0, atol=1e-15)


def test_agents_at_minus_infinity_carry_all_the_mass():
    f = np.array([np.inf, -np.inf, 1.0, -np.inf, 2.0])
    np.testing.assert_array_equal(masses(f), [0.0, 0.5, 0.0, 0.5, 0.0])


@pytest.mark.parametrize("f", [[np.inf, np.inf, np.inf], [5.0, 5.0, 5.0]])
def test_agents_weigh_the_same_when_no_fitness_ranks_them(f):
    np.testing.assert_allclose(masses(np.array(f)), np.full(3, 1 / 3), rtol=0, atol=1e-15)


def test_a_nan_fitness_weighs_nothing_like_an_infeasible_one():
    np.testing.assert_array_equal(masses(np.array([np.nan, np.inf, 7.0])), [0.0, 0.0, 1.0])


@pytest.mark.parametrize("weigh", [masses, rank_masses])
def test_a_lone_agent_has_the_whole_mass(weigh):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # and no 0/0 on the way
        np.testing.assert_array_equal(weigh(np.array([3.0])), [1.0])


@pytest.mark.parametrize("weigh", [masses, rank_masses])
def test_of_two_agents_the_better_has_the_whole_mass(weigh):
    """Two agents: the worst weighs nothing (eq. 15, and rank N - 1 of N), the best all."""
    np.testing.assert_array_equal(weigh(np.array([2.0, 1.0])), [0.0, 1.0])


@pytest.mark.parametrize(("n", "final"), [(20, 0.02), (100, 0.001), (5, 0.0)])
def test_at_least_one_agent_attracts_at_the_last_update(n, final):
    """Kbest falls linearly from N toward final N; where final N rounds to none, one agent
    still attracts (the text at eq. 21 ends with one)."""
    max_iter = 10
    counts = [kbest(t, max_iter, n, final) for t in range(max_iter)]
    assert counts[-1] == 1
    assert all(a >= b for a, b in zip(counts, counts[1:], strict=False))
    assert counts[0] == round(n * (final + 0.9 * (1.0 - final)))


def _pull_by_hand(X, order, GM, bits):
    """Eqs. 9-10 summed pair by pair: sum_j rand_ij^d GM_j (x_j^d - x_i^d) / (R_ij + eps)."""
    eps = np.finfo(float).eps
    a = np.zeros_like(X)
    for i in range(len(X)):
        for jj, j in enumerate(order):
            diff = X[j] - X[i]
            distance = float(np.sqrt(diff @ diff))
            a[i] += (bits[i, jj] / 65536.0) * GM[jj] * diff / (distance + eps)
    return a


@pytest.mark.parametrize("GM", [[1.0, 1.0, 1.0], [2.0, 0.0, 0.5], [0.25, 1.0, 3.0]])
def test_the_pull_is_eqs_9_10_for_any_g_times_mass(GM):
    """The masses' products G M_j may be exactly 1 (G = 3 and M = 1/3 each, say), and two
    agents exactly 1 apart: the pull counts them as any others; only a zero weight or a
    zero distance pulls nothing."""
    rng = np.random.default_rng(7)
    X = rng.integers(-5, 6, size=(6, 4)).astype(float)
    X[3] = X[2] + [0.0, 1.0, 0.0, 0.0]  # agent 2 attracts agent 3 from a distance of 1
    X[0, 0] = 0.0
    X[4] = X[0] + [1e-17, 0.0, 0.0, 0.0]  # closer to agent 0 than eps: G M / (R + eps)
    X[5] = X[0]  # two agents in the same place pull each other with no force
    order = np.array([2, 0, 5])
    bits = rng.integers(0, 65536, size=(6, 3, 4)).astype(np.uint16)
    GM = np.array(GM)
    expected = _pull_by_hand(X, order, GM, bits)
    np.testing.assert_allclose(_pull(X, order, GM, bits), expected, rtol=1e-12, atol=1e-15)


def test_the_compiled_pull_sums_in_the_order_it_is_written():
    """Bit for bit its own Python: no reassociation, whose vector sums depended on where the
    arrays lay in memory, and no fused multiply-adds, which differ between machines."""
    rng = np.random.default_rng(3)
    X = rng.random((12, 9)) * 20.0
    order = np.array([4, 0, 11, 7, 2])
    GM = rng.random(5)
    bits = rng.integers(0, 65536, size=(12, 5, 9)).astype(np.uint16)
    np.testing.assert_array_equal(_pull(X, order, GM, bits), _pull.py_func(X, order, GM, bits))


class Recorder:
    """An objective that records each population it is given (a sphere around ``centre``)."""

    def __init__(self, centre: np.ndarray):
        self.centre = centre
        self.populations: list[np.ndarray] = []

    def __call__(self, X: np.ndarray) -> np.ndarray:
        self.populations.append(X.copy())
        return np.sum((X - self.centre) ** 2, axis=1)


def test_the_unit_space_maps_the_agents_affinely_onto_the_bounds():
    """``space="unit"`` moves the agents in [0, 1]^dim and evaluates lo + x (hi - lo): its
    first population is that of a run on the unit box itself, mapped onto the bounds."""
    lo, hi = np.array([100.0, -50.0, 0.0]), np.array([200.0, 50.0, 1.0])
    on_bounds = Recorder(np.array([180.0, 20.0, 0.3]))
    on_unit = Recorder(np.zeros(3))
    minimize(on_bounds, list(zip(lo, hi, strict=True)), "gsa", 10, 3, seed=4, space="unit", G0=1.0)
    minimize(on_unit, [(0.0, 1.0)] * 3, "gsa", 10, 0, seed=4)
    np.testing.assert_allclose(
        on_bounds.populations[0], lo + on_unit.populations[0] * (hi - lo), rtol=1e-15
    )
    for points in on_bounds.populations:
        assert np.all((points >= lo) & (points <= hi))
    assert np.ptp(on_bounds.populations[-1], axis=0).min() > 0.0  # not all at one corner


def test_gsa_runs_on_a_line_with_an_odd_population():
    """The pull's random draws come four to a 64-bit word: N Kbest dim = 5 x 5 x 1 = 25
    draws take seven words, not six."""
    result = minimize(Recorder(np.array([0.3])), [(-1.0, 1.0)], "gsa", 5, 4, seed=1)
    assert np.isfinite(result.fun) and abs(result.x[0]) <= 1.0


@pytest.mark.parametrize("seed", [0, 1])
def test_a_point_that_only_ties_the_best_does_not_replace_it(seed):
    """On a flat objective every later point only ties the first best: GSA must fly exactly
    as when every later point is worse, its gbest held at the first (the masses rank ties
    in index order either way, and the draws do not depend on the fitness)."""

    flat, worse = FirstThenLater(0.0, 0.0), FirstThenLater(0.0, 1.0)
    for objective in (flat, worse):
        minimize(objective, [(-10.0, 10.0)] * 3, "gsa", 6, 5, seed=seed)
    assert len(flat.populations) == len(worse.populations) == 6
    for a, b in zip(flat.populations, worse.populations, strict=True):
        assert np.array_equal(a, b)
    assert not np.array_equal(flat.populations[-1], flat.populations[0])
