"""The standard test functions against references of their own (tools/results/mutation.md):
scipy's Rosenbrock and pymoo's Rastrigin, Ackley and Griewank at random points of their
boxes, hand-worked values at points where the cosines are +-1, each function's minimum,
values on a batch of shape (..., dim) point by point, and the boxes of the WOA and GWO
papers' benchmark tables (F1, F5, F9, F10, F11)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymoo.problems.single import Ackley, Griewank, Rastrigin
from scipy.optimize import rosen

from suav_sitl.optim.functions import (
    FUNCTIONS,
    ackley,
    box,
    griewank,
    rastrigin,
    rosenbrock,
    sphere,
)

PYMOO = {"rastrigin": Rastrigin, "ackley": Ackley, "griewank": Griewank}
# F1, F5, F9, F10 and F11 of the WOA and GWO papers' tables: [-w, w] in every dimension
HALF_WIDTHS = {
    "sphere": 100.0,
    "rosenbrock": 30.0,
    "rastrigin": 5.12,
    "ackley": 32.0,
    "griewank": 600.0,
}
lattice = st.lists(st.integers(-5, 5), min_size=1, max_size=6)


def _points(name: str, n: int, dim: int, seed: int) -> np.ndarray:
    """n random points (n, dim) in the named function's box."""
    w = HALF_WIDTHS[name]
    return np.random.default_rng(seed).uniform(-w, w, (n, dim))


@pytest.mark.parametrize("dim", [2, 3, 5, 30])
def test_rosenbrock_is_scipys_rosen(dim):
    for x in np.vstack([_points("rosenbrock", 20, dim, dim), _points("sphere", 5, dim, 0) / 50]):
        assert rosenbrock(x) == pytest.approx(rosen(x), rel=1e-12)


@pytest.mark.parametrize("dim", [2, 3, 10])
def test_rosenbrock_is_zero_at_ones_only(dim):
    assert rosenbrock(np.ones(dim)) == 0.0
    assert rosenbrock(np.zeros(dim)) == dim - 1  # (0 - 1)^2 for each of the dim - 1 terms
    # x = (1, 2): 100 (2 - 1^2)^2 + (1 - 1)^2 = 100
    assert rosenbrock([1.0, 2.0]) == 100.0


@pytest.mark.parametrize("name", sorted(PYMOO))
@pytest.mark.parametrize("dim", [1, 2, 5, 30])
def test_rastrigin_ackley_and_griewank_are_pymoos(name, dim):
    X = _points(name, 40, dim, dim)
    expected = PYMOO[name](n_var=dim).evaluate(X)[:, 0]
    assert FUNCTIONS[name][0](X) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_rastrigin_by_hand():
    # x = (0.5, 1): 0.25 - 10 cos(pi) + 10 + 1 - 10 cos(2 pi) + 10 = 0.25 + 20 + 1 + 0 = 21.25
    assert rastrigin([0.5, 1.0]) == pytest.approx(21.25, abs=1e-12)
    assert rastrigin(np.zeros(4)) == 0.0


@settings(max_examples=60, deadline=None)
@given(lattice)
def test_rastrigin_on_the_integer_lattice_is_the_sphere(k):
    """cos(2 pi k) = 1: each term is k^2; half a step off it, cos = -1, k^2 + 20."""
    k = np.array(k, dtype=float)
    assert rastrigin(k) == pytest.approx(np.sum(k**2), abs=1e-9)
    assert rastrigin(k + 0.5) == pytest.approx(np.sum((k + 0.5) ** 2) + 20 * k.size, abs=1e-9)


def test_ackley_by_hand():
    assert ackley(np.zeros(3)) == pytest.approx(0.0, abs=1e-14)
    # x = (1, 1): rms 1, mean cos = 1, so 20 - 20 exp(-0.2) - e + e = 3.6253849384403627
    assert ackley([1.0, 1.0]) == pytest.approx(3.6253849384403627, rel=1e-14)
    # x = (0.5, 0.5): rms 0.5, mean cos = -1: 20 - 20 exp(-0.1) + e - 1/e = 4.2536540265...
    assert ackley([0.5, 0.5]) == pytest.approx(20 - 20 * math.exp(-0.1) + 2 * math.sinh(1))


@settings(max_examples=60, deadline=None)
@given(lattice)
def test_ackley_on_the_integer_lattice_depends_on_the_radius_only(k):
    """cos(2 pi k) = 1: the e terms cancel, leaving 20 (1 - exp(-0.2 |k| / sqrt(dim)))."""
    k = np.array(k, dtype=float)
    rms = np.linalg.norm(k) / math.sqrt(k.size)
    assert ackley(k) == pytest.approx(20 * (1 - math.exp(-0.2 * rms)), abs=1e-12)


def test_griewank_by_hand():
    assert griewank(np.zeros(5)) == 0.0
    # cos(x_i / sqrt(i)) = 1 at x_1 = 20 pi: (20 pi)^2 / 4000 = pi^2 / 10
    assert griewank([20 * math.pi, 0.0]) == pytest.approx(math.pi**2 / 10, rel=1e-12)
    # x = (0, sqrt(2) pi): cos 0 cos(pi) = -1, so 2 pi^2 / 4000 + 1 + 1
    assert griewank([0.0, math.sqrt(2) * math.pi]) == pytest.approx(2 + math.pi**2 / 2000)
    # x = (pi, sqrt(2) pi, sqrt(3) pi): (-1)^3 = -1, so (1 + 2 + 3) pi^2 / 4000 + 2
    x = math.pi * np.sqrt([1.0, 2.0, 3.0])
    assert griewank(x) == pytest.approx(2 + 6 * math.pi**2 / 4000)


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
@pytest.mark.parametrize("shape", [(2, 3), (4,), (1, 1)])
def test_a_batch_is_its_points_one_by_one(name, shape):
    """Points (..., dim) map to values (...): the same as each point of dim alone."""
    f = FUNCTIONS[name][0]
    dim = 5
    X = _points(name, math.prod(shape), dim, 7).reshape(*shape, dim)
    values = f(X)
    assert values.shape == shape
    for index in np.ndindex(*shape):
        assert values[index] == pytest.approx(f(X[index]), rel=1e-13, abs=1e-13)


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_every_function_is_zero_at_its_minimiser(name):
    for dim in (1, 2, 7):
        minimiser = np.ones(dim) if name == "rosenbrock" else np.zeros(dim)
        assert FUNCTIONS[name][0](minimiser) == pytest.approx(0.0, abs=1e-14)


def test_sphere_is_the_squared_norm():
    X = _points("sphere", 6, 4, 1)
    assert sphere(X) == pytest.approx(np.linalg.norm(X, axis=-1) ** 2, rel=1e-13)


def test_the_boxes_are_the_papers():
    assert {name: w for name, (_, w) in FUNCTIONS.items()} == HALF_WIDTHS


@pytest.mark.parametrize("name", sorted(HALF_WIDTHS))
@pytest.mark.parametrize("dim", [0, 1, 2, 30])
def test_box_is_dim_copies_of_the_symmetric_interval(name, dim):
    w = HALF_WIDTHS[name]
    assert box(name, dim) == [(-w, w)] * dim
