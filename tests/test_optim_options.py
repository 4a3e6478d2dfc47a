"""Every method takes each of its settings by name through `minimize`, and a setting passed
at its default value runs exactly as the default does. The settings are the parameters of
each ``solve`` after ``(run, lo, hi, pop_size, max_iter, rng)``."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from suav_sitl.optim import METHODS, minimize

BOX = [(-10.0, 10.0)] * 3
SOLVE_ARGS = 6  # run, lo, hi, pop_size, max_iter, rng


def shifted_sphere(X: np.ndarray) -> np.ndarray:
    return np.sum((X - np.array([4.0, -3.0, 2.0])) ** 2, axis=1)


def _settings(method: str) -> dict:
    params = list(inspect.signature(METHODS[method]).parameters.values())[SOLVE_ARGS:]
    return {p.name: p.default for p in params if p.default is not None}


@pytest.mark.parametrize("method", list(METHODS))
def test_each_setting_is_taken_by_name_and_its_default_changes_nothing(method):
    settings = _settings(method)
    assert settings, f"{method} has no settings"
    plain = minimize(shifted_sphere, BOX, method=method, pop_size=8, max_iter=6, seed=1)
    named = minimize(shifted_sphere, BOX, method=method, pop_size=8, max_iter=6, seed=1, **settings)
    assert named.fun == plain.fun
    assert np.array_equal(named.x, plain.x)
