"""IWOA's edges that mutation testing found untested (tools/results/mutation.md): the
improvement rate counts only whales strictly better than before (eq. 37), so on a flat
objective it is 0 and the Gaussian variation fires (eq. 41); a varied elite is accepted only
if strictly better; ``ir_band=(0, 1)`` switches the variation off, and then the elite
reading evaluates nothing beyond the population; the Gaussian variation's draws gather at
the centre of the box with a spread of a sixth of it (eq. 39), its default. An improvement
rate on the band's edges varies nothing; a varied elite is accepted when it beats every
point found before it."""

from __future__ import annotations

import numpy as np
import pytest

from suav_sitl.optim import minimize
from suav_sitl.optim.iwoa import shrink_factor, vary

BOX = [(-10.0, 10.0)] * 3
POP, ITERS = 8, 6
SETTINGS = {"ir_band": (0.15, 0.25), "epsilon": 10, "mu0": 4.0, "gauss_sd": 1 / 6}


class Flat:
    """The same fitness everywhere; remembers every point it was asked about."""

    def __init__(self):
        self.points: list[np.ndarray] = []

    def __call__(self, X: np.ndarray) -> np.ndarray:
        self.points.append(X.copy())
        return np.ones(len(X))


def _iwoa(fun, **options):
    trace: list[dict] = []
    res = minimize(fun, BOX, "iwoa", POP, ITERS, seed=2, trace=trace, **options)
    return res, trace


@pytest.mark.parametrize("variation", ["paper", "elite"])
def test_on_a_flat_objective_no_whale_improves_and_the_gaussian_variation_fires(variation):
    _, trace = _iwoa(Flat(), variation=variation)
    assert len(trace) == ITERS
    assert [step["ir"] for step in trace] == [0.0] * ITERS
    assert [step["fired"] for step in trace] == ["gauss"] * ITERS
    if variation == "elite":  # a varied elite that only ties is not accepted
        accepted = [step["accepted"] for step in trace[1:]]
        assert accepted == [False] * (ITERS - 1)


def test_the_elite_reading_evaluates_its_varied_point_once_per_iteration():
    res, _ = _iwoa(Flat(), variation="elite")
    assert res.nfev == POP * (ITERS + 1) + ITERS - 1  # the last varied point is not evaluated


def test_with_the_variation_switched_off_nothing_fires_and_nothing_extra_is_evaluated():
    sphere = lambda X: np.sum(X**2, axis=1)  # noqa: E731
    res, trace = _iwoa(sphere, variation="elite", ir_band=(0.0, 1.0))
    assert [step["fired"] for step in trace] == ["none"] * ITERS
    assert res.nfev == POP * (ITERS + 1)


def test_the_default_gaussian_spread_is_a_sixth_of_the_box():
    runs = {}
    for name, options in {"default": {}, "sixth": {"gauss_sd": 1 / 6}}.items():
        flat = Flat()
        _iwoa(flat, **options)
        runs[name] = np.concatenate(flat.points)
    assert np.array_equal(runs["default"], runs["sixth"])


def test_the_gaussian_variation_gathers_at_the_centre_of_the_box():
    rng = np.random.default_rng(0)
    lo, hi = np.array([-10.0, 0.0]), np.array([30.0, 6.0])
    X = np.zeros((20000, 2))  # zeta = 1: the varied points are the draws themselves
    settings = {"ir_band": (0.15, 0.25), "epsilon": 10, "mu0": 4.0, "gauss_sd": 1 / 6}
    drawn = vary(rng, X, 0.0, 1.0, lo, hi, **settings)
    assert drawn.mean(axis=0) == pytest.approx((lo + hi) / 2, abs=0.01 * (hi - lo).max())
    assert drawn.std(axis=0) == pytest.approx((hi - lo) / 6, rel=0.03)


@pytest.mark.parametrize("ir", [3 / 20, 0.2, 5 / 20])
def test_an_improvement_rate_on_the_bands_edges_varies_nothing(ir):
    """Eq. 41: no variation for 0.15 <= IR <= 0.25, the edges included (3 or 5 of 20
    whales improved); just outside them the whales move."""
    rng = np.random.default_rng(1)
    lo, hi = np.full(2, -10.0), np.full(2, 10.0)
    X = rng.uniform(lo, hi, (20, 2))
    assert vary(rng, X, ir, 0.5, lo, hi, **SETTINGS) is X
    for outside in (np.nextafter(0.15, 0.0), np.nextafter(0.25, 1.0)):
        assert not np.array_equal(vary(rng, X, outside, 0.5, lo, hi, **SETTINGS), X)


class Recording:
    """The sphere; remembers the fitness of every batch it evaluated."""

    def __init__(self):
        self.batches: list[np.ndarray] = []

    def __call__(self, X: np.ndarray) -> np.ndarray:
        self.batches.append(np.sum(X**2, axis=1))
        return self.batches[-1]


def test_a_varied_elite_is_accepted_when_it_beats_every_point_found_before_it():
    """``accepted`` says whether the varied elite, evaluated as the last point of the next
    batch, became the best so far: better than every point of the earlier batches (the best
    of all, not the third of the three leaders) and than its own batch's population."""
    sphere = Recording()
    _, trace = _iwoa_long(sphere)
    verdicts = []
    for t, step in enumerate(trace, start=1):  # batch 0 is the first population
        batch = sphere.batches[t]
        assert ("accepted" in step) == (len(batch) == POP + 1), t
        if "accepted" in step:
            before = np.concatenate(sphere.batches[:t]).min()
            verdicts.append(bool(batch[-1] < min(before, batch[:-1].min())))
            assert step["accepted"] == verdicts[-1], t
    assert any(verdicts) and not all(verdicts)


def _iwoa_long(fun):
    trace: list[dict] = []
    res = minimize(fun, BOX, "iwoa", POP, 40, seed=5, trace=trace, variation="elite")
    return res, trace


class Improving:
    """Whatever the points, the first ``k`` whales of each population improve on their last
    fitness and the others get worse: the improvement rate is k / pop_size every iteration."""

    def __init__(self, k: int):
        self.k, self.calls = k, 0

    def __call__(self, X: np.ndarray) -> np.ndarray:
        self.calls += 1
        return np.where(np.arange(len(X)) < self.k, -self.calls, self.calls).astype(float)


@pytest.mark.parametrize(
    ("improved", "fired"), [(2, "gauss"), (3, "none"), (4, "none"), (5, "none"), (6, "chaos")]
)
def test_the_variation_switches_at_the_bands_edges_as_eq_41_says(improved, fired):
    """IR < 0.15 Gaussian, 0.15 <= IR <= 0.25 none, IR > 0.25 chaos; 20 whales, of which
    2 to 6 improve."""
    trace: list[dict] = []
    minimize(Improving(improved), BOX, "iwoa", 20, 4, seed=0, trace=trace)
    assert [step["ir"] for step in trace] == [improved / 20] * 4
    assert [step["fired"] for step in trace] == [fired] * 4


@pytest.mark.parametrize(
    ("t", "m", "zeta"),
    [(1, 2.0, 1.0), (2, 2.0, 0.75), (3, 2.0, 5 / 9), (2, 3.0, 0.875), (4, 0.5, 1 - 0.75**0.5)],
)
def test_the_shrink_factor_is_eq_40(t, m, zeta):
    """zeta = 1 - |(t - 1) / t|^m, worked by hand for m other than Table 1's 1."""
    assert shrink_factor(t, m) == pytest.approx(zeta, rel=1e-15)


def test_the_variations_settings_are_given_by_name_only():
    rng = np.random.default_rng(0)
    lo, hi = np.zeros(2), np.ones(2)
    X = np.full((3, 2), 0.5)
    with pytest.raises(TypeError):
        vary(rng, X, 0.5, 0.5, lo, hi, (0.15, 0.25), 10, 4.0, 1 / 6)
    named = vary(rng=rng, X=X, ir=0.2, zeta=0.5, lo=lo, hi=hi, **SETTINGS)
    assert named is X
