"""IWOA's edges that mutation testing found untested (tools/results/mutation.md): the
improvement rate counts only whales strictly better than before (eq. 37), so on a flat
objective it is 0 and the Gaussian variation fires (eq. 41); a varied elite is accepted only
if strictly better; ``ir_band=(0, 1)`` switches the variation off, and then the elite
reading evaluates nothing beyond the population; the Gaussian variation's draws gather at
the centre of the box with a spread of a sixth of it (eq. 39), its default."""

from __future__ import annotations

import numpy as np
import pytest

from suav_sitl.optim import minimize
from suav_sitl.optim.iwoa import vary

BOX = [(-10.0, 10.0)] * 3
POP, ITERS = 8, 6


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
