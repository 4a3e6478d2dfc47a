"""Gamma of eq. 1, its gradient and the footprint, against plain numpy and finite differences."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from suav_sitl.buildings import (
    as_arrays,
    even_power,
    footprint,
    footprint_outline,
    gamma,
    gamma_gradient,
)
from suav_sitl.scenario import Building

BUILDINGS = (
    Building("box", "cuboid", (10.0, -20.0, 30.0), (15.0, 25.0, 30.0), (3.0, 3.0, 3.0)),
    Building("tube", "cylinder", (-40.0, 35.0, 50.0), (12.0, 12.0, 50.0), (1.0, 1.0, 3.0)),
    Building("blob", "superquadric", (60.0, 50.0, 20.0), (20.0, 9.0, 35.0), (1.37, 2.6, 1.5)),
    Building("high", "superquadric", (0.0, 0.0, 80.0), (30.0, 30.0, 10.0), (17.0, 4.0, 1.0)),
    Building("odd", "superquadric", (-10.0, -60.0, 40.0), (8.0, 30.0, 40.0), (2.5, 1.0, 7.25)),
)

#: The same buildings turned: yaw is the heading of each one's x axis, clockwise from north.
TURNED = tuple(
    replace(b, yaw=yaw)
    for b, yaw in zip(BUILDINGS, np.radians([30, -65, 120, 10, 200]), strict=True)
)


def reference_gamma(points, buildings):
    """Eq. 1 in plain numpy: sum over axes of ((p - c) / a)^(2 n), read as |u|^(2 n)."""
    arrays = as_arrays(buildings)
    u = (np.asarray(points)[..., None, :] - arrays.center) / arrays.axes
    return ((u * u) ** arrays.exponents).sum(-1)


def reference_gradient(points, buildings):
    arrays = as_arrays(buildings)
    u = (np.asarray(points)[..., None, :] - arrays.center) / arrays.axes
    n = arrays.exponents
    return 2 * n / arrays.axes * np.sign(u) * np.abs(u) ** (2 * n - 1)


def random_points(seed, shape):
    rng = np.random.default_rng(seed)
    return rng.uniform([-90.0, -100.0, 0.0], [100.0, 90.0, 110.0], (*shape, 3))


def test_gamma_matches_numpy_reference():
    points = random_points(0, (5000,))
    got = gamma(points, BUILDINGS)
    assert got.shape == (5000, len(BUILDINGS))
    np.testing.assert_allclose(got, reference_gamma(points, BUILDINGS), rtol=1e-12)
    # The sample sees both sides of every surface.
    assert ((got < 1).any(0) & (got > 1).any(0)).all()


def test_gamma_by_hand():
    box = BUILDINGS[0]
    # u = (25 - 10) / 15 = 1, w = (-20 + 20) / 25 = 0, v = (45 - 30) / 30 = 0.5: 1 + 0 + 1/64.
    assert gamma([25.0, -20.0, 45.0], [box])[0] == pytest.approx(1 + 0.5**6, rel=1e-15)
    # Non-integer exponent d = 1.37 on blob: u = 0.5 gives 0.25^1.37.
    blob = BUILDINGS[2]
    assert gamma([70.0, 50.0, 20.0], [blob])[0] == pytest.approx(0.25**1.37, rel=1e-14)
    # The centre is 0, a point on an axis end is exactly 1.
    assert gamma(np.array(box.center), [box])[0] == 0.0
    assert gamma([10.0, 5.0, 30.0], [box])[0] == 1.0


@pytest.mark.parametrize("shape", [(), (7,), (4, 6), (2, 3, 5)])
def test_shapes(shape):
    points = random_points(1, shape)
    k = len(BUILDINGS)
    values = gamma(points, BUILDINGS)
    grads = gamma_gradient(points, BUILDINGS)
    feet = footprint(points, BUILDINGS)
    assert values.shape == (*shape, k)
    assert grads.shape == (*shape, k, 3)
    assert feet.shape == (*shape, k)
    np.testing.assert_allclose(values, reference_gamma(points, BUILDINGS), rtol=1e-12)
    np.testing.assert_allclose(grads, reference_gradient(points, BUILDINGS), rtol=1e-12)


def test_no_buildings_and_bad_points():
    points = random_points(2, (3, 4))
    assert gamma(points, []).shape == (3, 4, 0)
    assert gamma_gradient(points, []).shape == (3, 4, 0, 3)
    with pytest.raises(ValueError, match="last axis of length 3"):
        gamma(np.zeros((4, 2)), BUILDINGS)


def test_arrays_and_buildings_agree():
    points = random_points(3, (100,))
    arrays = as_arrays(BUILDINGS)
    assert as_arrays(arrays) is arrays
    np.testing.assert_array_equal(gamma(points, arrays), gamma(points, BUILDINGS))
    np.testing.assert_array_equal(arrays.top, [b.top for b in BUILDINGS])
    assert len(arrays) == len(BUILDINGS)


def test_gradient_matches_numpy_reference():
    points = random_points(4, (5000,))
    np.testing.assert_allclose(
        gamma_gradient(points, BUILDINGS), reference_gradient(points, BUILDINGS), rtol=1e-12
    )


@pytest.mark.parametrize("city, seed", [(BUILDINGS, 5), (TURNED, 24)], ids=["aligned", "turned"])
def test_gradient_matches_finite_differences(city, seed):
    # Points near the surfaces (Gamma in [0.05, 20]), where the planner uses the normal.
    points = random_points(seed, (20000,))
    values = gamma(points, city)
    grads = gamma_gradient(points, city)
    step = 1e-5
    numeric = np.empty_like(grads)
    for j in range(3):
        offset = np.zeros(3)
        offset[j] = step
        numeric[..., j] = (gamma(points + offset, city) - gamma(points - offset, city)) / (2 * step)
    near = (values > 0.05) & (values < 20)
    assert near.sum(0).min() > 100  # every building is tested
    scale = np.linalg.norm(grads, axis=-1, keepdims=True)
    error = np.abs(numeric - grads) / scale
    assert error[near].max() < 1e-6


def test_gradient_by_hand_and_at_the_centre():
    box = BUILDINGS[0]
    # dGamma/dx = 2 d / a u^(2d - 1) = 6 / 15 at u = 1; dGamma/dz = 6 / 30 * 0.5^5.
    grad = gamma_gradient([25.0, -20.0, 45.0], [box])[0]
    np.testing.assert_allclose(grad, [6 / 15, 0.0, 6 / 30 * 0.5**5], rtol=1e-14)
    assert np.all(gamma_gradient(np.array(box.center), [box]) == 0.0)
    # The gradient is an outward normal: it points from the centre to the point.
    points = random_points(6, (500,))
    centres = as_arrays(BUILDINGS).center
    grads = gamma_gradient(points, BUILDINGS)
    assert np.all(np.einsum("nkj,nkj->nk", grads, points[:, None, :] - centres) >= 0)


def test_footprint_is_gamma_without_the_height_term():
    points = random_points(7, (3000,))
    arrays = as_arrays(BUILDINGS)
    u = (points[:, None, :2] - arrays.center[:, :2]) / arrays.axes[:, :2]
    expected = ((u * u) ** arrays.exponents[:, :2]).sum(-1)
    got = footprint(points, BUILDINGS)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    # At each building's mid-height z0 the two agree.
    for k, building in enumerate(BUILDINGS):
        level = points.copy()
        level[:, 2] = building.center[2]
        np.testing.assert_allclose(
            footprint(level, [building])[:, 0], gamma(level, [building])[:, 0], rtol=1e-12
        )
        np.testing.assert_array_equal(got[:, k], footprint(points, [building])[:, 0])


@pytest.mark.parametrize("building", BUILDINGS, ids=lambda b: b.name)
def test_footprint_outline_lies_on_the_surface(building):
    outline = footprint_outline(building, n=64)
    assert outline.shape == (65, 2)
    np.testing.assert_allclose(outline[0], outline[-1])
    points = np.column_stack([outline, np.full(len(outline), building.center[2])])
    np.testing.assert_allclose(footprint(points, [building])[:, 0], 1.0, rtol=1e-9)
    height = building.center[2] + 0.6 * building.axes[2]
    section = footprint_outline(building, n=64, height=height)
    assert section.shape == (65, 2)
    points = np.column_stack([section, np.full(len(section), height)])
    np.testing.assert_allclose(gamma(points, [building])[:, 0], 1.0, rtol=1e-9)
    assert footprint_outline(building, height=building.top + 1.0).shape == (0, 2)


# ---------------------------------------------------------------------------------------------
# Turned buildings (yaw: the heading of the building's x axis, clockwise from north)
# ---------------------------------------------------------------------------------------------


def turned_reference_gamma(points, building):
    """Eq. 1 in the building's own axes: rotate the offset by -yaw with a rotation matrix."""
    c, s = np.cos(building.yaw), np.sin(building.yaw)
    to_building = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    offset = (np.asarray(points) - building.center) @ to_building.T
    u = offset / np.asarray(building.axes)
    return ((u * u) ** np.asarray(building.exponents)).sum(-1)


def test_turned_gamma_matches_the_rotated_reference():
    points = random_points(21, (400,))
    got = gamma(points, TURNED)
    for k, building in enumerate(TURNED):
        np.testing.assert_allclose(got[:, k], turned_reference_gamma(points, building), rtol=1e-11)


def test_zero_yaw_is_the_axis_aligned_formula_bit_for_bit():
    """At yaw 0 the rotation is exact: Gamma is sum_j even_power((p_j - c_j) / a_j, n_j)."""
    points = random_points(22, (50,))
    arrays = as_arrays(BUILDINGS)
    expected = np.array(
        [
            [
                sum(
                    even_power(
                        (p[j] - arrays.center[k, j]) / arrays.axes[k, j], arrays.exponents[k, j]
                    )
                    for j in range(3)
                )
                for k in range(len(arrays))
            ]
            for p in points
        ]
    )
    np.testing.assert_array_equal(gamma(points, BUILDINGS), expected)


def test_a_quarter_turn_swaps_the_horizontal_axes():
    box = Building("box", "cuboid", (5.0, -3.0, 20.0), (30.0, 10.0, 20.0), (3.0, 3.0, 3.0))
    turned = replace(box, yaw=np.pi / 2)
    swapped = replace(box, axes=(10.0, 30.0, 20.0))
    points = random_points(23, (200,))
    np.testing.assert_allclose(gamma(points, [turned]), gamma(points, [swapped]), rtol=1e-9)
    # Its long axis now points east: 29 m east of the centre is inside, 29 m north is not.
    x0, y0, z0 = box.center
    assert gamma([x0, y0 + 29.0, z0], [turned])[0] < 1 < gamma([x0 + 29.0, y0, z0], [turned])[0]


@pytest.mark.parametrize("building", TURNED, ids=lambda b: b.name)
def test_turned_footprint_outline_lies_on_the_footprint(building):
    outline = footprint_outline(building, n=64)
    level = np.column_stack([outline, np.full(len(outline), building.center[2])])
    np.testing.assert_allclose(footprint(level, [building])[:, 0], 1.0, atol=1e-9)
