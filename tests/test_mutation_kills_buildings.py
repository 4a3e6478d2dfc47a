"""The parts of buildings.py that mutation testing found untested (tools/results/mutation.md).

Each test holds buildings.py to a reference of its own: the ground grid to the plain test of
every building's bounding circle, the summary of a ``Geometry`` to its definition over the
buildings, one at a time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_buildings import turned_reference_gamma

from suav_sitl.buildings import (
    GRID_MAX_CELLS,
    GRID_MIN_BUILDINGS,
    as_arrays,
    even_power,
    footprint_outline,
    gamma,
    gamma_of,
    gamma_parts,
    gradient_of,
    gradient_of_parts,
    gradient_terms,
    ground_grid,
    level_gammas_into,
    level_gammas_parts_into,
    vertical_terms_into,
)
from suav_sitl.scenario import Building


def scattered_city(seed: int, count: int) -> tuple[Building, ...]:
    """``count`` turned superquadrics over a ground 900 m north-south by 300 m east-west,
    so that the grid's x and y ranges differ, south and east of the origin: its south-most
    x is not its west-most y, nor its north-most x its east-most y."""
    rng = np.random.default_rng(seed)
    return tuple(
        Building(
            f"b{k}",
            "superquadric",
            (rng.uniform(-1000.0, -100.0), rng.uniform(200.0, 500.0), rng.uniform(5.0, 40.0)),
            (rng.uniform(3.0, 30.0), rng.uniform(3.0, 30.0), rng.uniform(5.0, 40.0)),
            (rng.uniform(1.0, 4.0), rng.uniform(1.0, 4.0), rng.uniform(1.0, 4.0)),
            rng.uniform(-math.pi, math.pi),
        )
        for k in range(count)
    )


def cell_of(point: np.ndarray, grid: tuple) -> int | None:
    """The index of the grid cell holding a ground point (x, y) [m], None off the grid."""
    grid_x, grid_y, cell, nx, ny, _, _ = grid
    i, j = math.floor((point[0] - grid_x) / cell), math.floor((point[1] - grid_y) / cell)
    return i * ny + j if 0 <= i < nx and 0 <= j < ny else None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_grid_cell_lists_every_building_whose_bounding_circle_holds_a_point_of_it(seed):
    arrays = as_arrays(scattered_city(seed, 60))
    grid = ground_grid(arrays.center, arrays.axes)
    *_, nx, ny, cell_start, cell_items = grid
    assert nx > 1 and ny > 1 and len(cell_start) == nx * ny + 1
    assert cell_start[0] == 0 and cell_start[-1] == len(cell_items)
    assert (np.diff(cell_start) >= 0).all()

    radius = np.hypot(arrays.axes[:, 0], arrays.axes[:, 1])
    rng = np.random.default_rng(seed)
    for k in range(len(arrays)):  # points inside each bounding circle, out to its rim
        angle, reach = rng.uniform(0, 2 * math.pi, 40), radius[k] * np.sqrt(rng.uniform(0, 1, 40))
        for x, y in arrays.center[k, :2] + reach[:, None] * np.c_[np.cos(angle), np.sin(angle)]:
            index = cell_of((x, y), grid)
            assert index is not None, f"building {k}: ({x}, {y}) off the grid"
            assert k in cell_items[cell_start[index] : cell_start[index + 1]]


def test_a_grid_cell_lists_no_building_whose_bounding_square_misses_it():
    arrays = as_arrays(scattered_city(3, 60))
    grid_x, grid_y, cell, nx, ny, cell_start, cell_items = ground_grid(arrays.center, arrays.axes)
    radius = np.hypot(arrays.axes[:, 0], arrays.axes[:, 1])
    low = arrays.center[:, :2] - radius[:, None]
    high = arrays.center[:, :2] + radius[:, None]
    for i in range(nx):
        for j in range(ny):
            south, west = grid_x + i * cell, grid_y + j * cell
            listed = cell_items[cell_start[i * ny + j] : cell_start[i * ny + j + 1]]
            for k in listed:
                assert low[k, 0] < south + cell and high[k, 0] >= south
                assert low[k, 1] < west + cell and high[k, 1] >= west


def test_too_few_buildings_make_no_grid():
    arrays = as_arrays(scattered_city(4, GRID_MIN_BUILDINGS - 1))
    assert arrays.geometry.grid_nx == 0
    assert as_arrays(scattered_city(4, GRID_MIN_BUILDINGS)).geometry.grid_nx > 0


@pytest.mark.parametrize("count", [5, 60])
def test_the_geometry_s_summary_is_its_definition_over_the_buildings(count):
    buildings = scattered_city(5, count)
    geometry = as_arrays(buildings).geometry
    assert geometry.highest_roof == max(b.top for b in buildings)
    assert geometry.widest == max(max(b.axes[:2]) for b in buildings)
    assert geometry.flattest == min(min(b.exponents[:2]) for b in buildings)


def test_an_outline_has_96_segments_unless_told_otherwise():
    building = scattered_city(6, 1)[0]
    assert footprint_outline(building).shape == (97, 2)
    assert footprint_outline(building, n=12).shape == (13, 2)


def test_a_city_wider_than_the_grid_s_limit_gets_as_many_cells_as_the_limit_allows():
    rng = np.random.default_rng(7)
    centers = np.c_[rng.uniform(-20e3, 30e3, 40), rng.uniform(-2e3, 1e3, 40), np.full(40, 20.0)]
    axes = np.c_[rng.uniform(5.0, 15.0, (40, 2)), np.full(40, 20.0)]
    grid_x, grid_y, cell, nx, ny, cell_start, cell_items = ground_grid(centers, axes)
    radius = np.hypot(axes[:, 0], axes[:, 1])
    span = (centers[:, 0] + radius).max() - (centers[:, 0] - radius).min()
    assert cell == span / (GRID_MAX_CELLS - 1)  # the cap binds
    assert GRID_MAX_CELLS - 1 <= nx <= GRID_MAX_CELLS and ny < GRID_MAX_CELLS
    assert grid_x + nx * cell >= (centers[:, 0] + radius).max()
    assert grid_y + ny * cell >= (centers[:, 1] + radius).max()
    assert len(cell_items) >= 40


def test_building_arrays_cannot_be_changed_under_their_cached_geometry():
    arrays = as_arrays(scattered_city(8, 3))
    assert arrays.geometry.highest_roof == arrays.top.max()
    with pytest.raises(AttributeError):
        arrays.center = arrays.center + 100.0


@pytest.mark.parametrize("count", [0, 1, 4])
def test_every_array_has_a_row_per_building(count):
    arrays = as_arrays(scattered_city(9, count))
    assert len(arrays) == count
    assert arrays.center.shape == arrays.axes.shape == arrays.exponents.shape == (count, 3)
    assert arrays.yaw.shape == (count,)


SHAPES = ((3.0, 3.0, 3.0), (1.0, 1.0, 3.0), (1.37, 2.6, 1.5), (2.5, 1.0, 7.25))


@pytest.mark.parametrize("exponents", SHAPES)
def test_the_gradient_from_gamma_s_parts_is_the_gradient_everywhere(exponents):
    """Also on the axes' ends (u = +-a, v = +-b) and the centre lines (u = 0, v = 0),
    where u/a is exactly 1, -1 or 0."""
    a, b, c = 12.0, 7.0, 30.0
    d, e, f = exponents
    turn = math.radians(35.0)
    offsets = [-a, -b, -3.1, 0.0, 2.2, b, a, 19.0]
    for u in offsets:
        for v in offsets:
            for w in (-c, 0.0, 11.0):
                want = gradient_of(u, v, w, a, b, c, d, e, f, math.cos(turn), math.sin(turn))
                parts = gamma_parts(u, v, a, b, d, e)
                terms = gradient_terms(a, b, c, d, e, f, w)
                got = gradient_of_parts(*parts, *terms, math.cos(turn), math.sin(turn))
                assert got == want, (u, v, w)


@pytest.mark.parametrize("half_exponent", range(1, 17))
def test_integer_exponents_up_to_16_are_repeated_products(half_exponent):
    """The module's promise: integer exponents as products, not pow (whose last bits differ)."""
    for u in np.random.default_rng(half_exponent).uniform(-1.3, 1.3, 200):
        product = u * u
        for _ in range(half_exponent - 1):
            product *= u * u
        assert even_power(u, float(half_exponent)) == product


def test_the_level_pass_with_parts_gives_the_level_pass_s_gammas_and_gamma_s_parts():
    buildings = scattered_city(10, 30)  # d != e throughout
    geometry = as_arrays(buildings).geometry
    K = len(buildings)
    vertical = np.empty(K)
    vertical_terms_into(25.0, geometry, vertical)
    rng = np.random.default_rng(10)
    for x, y in np.c_[rng.uniform(-1000.0, -100.0, 50), rng.uniform(200.0, 500.0, 50)]:
        want, got, parts = np.empty(K), np.empty(K), np.empty((4, K))
        lowest = level_gammas_into(x, y, vertical, geometry, want)
        assert level_gammas_parts_into(x, y, vertical, geometry, got, parts) == lowest
        assert (got == want).all() and lowest == want.min()
        for k, b in enumerate(buildings):
            turn = (math.cos(b.yaw), math.sin(b.yaw))
            dx, dy = x - b.center[0], y - b.center[1]
            u, v = dx * turn[0] + dy * turn[1], -dx * turn[1] + dy * turn[0]
            np.testing.assert_allclose(
                parts[:, k], gamma_parts(u, v, *b.axes[:2], *b.exponents[:2]), rtol=1e-12
            )


@pytest.mark.parametrize("exponents", SHAPES)
def test_an_outline_goes_all_the_way_round(exponents):
    """Its points reach +-a along the building's x axis and +-b along its y axis."""
    building = Building("b", "superquadric", (30.0, -20.0, 10.0), (14.0, 6.0, 10.0), exponents, 0.6)
    outline = footprint_outline(building) - building.center[:2]
    turn = (math.cos(building.yaw), math.sin(building.yaw))
    u = outline[:, 0] * turn[0] + outline[:, 1] * turn[1]
    v = -outline[:, 0] * turn[1] + outline[:, 1] * turn[0]
    np.testing.assert_allclose([u.max(), -u.min(), v.max(), -v.min()], [14.0, 14.0, 6.0, 6.0])


@pytest.mark.parametrize("yaw", [1e-9, -1e-9, 2e-10])
def test_a_building_turned_by_a_hair_is_turned(yaw):
    """cos(yaw) is exactly 1 for these yaws, sin(yaw) is not 0: only yaw = 0 may skip the
    turn. The sum of a turned Gamma differs from the unturned one by about 1e-9 of it."""
    building = Building("b", "superquadric", (5.0, -3.0, 20.0), (10.0, 6.0, 20.0), (1.0, 1.0, 1.0))
    turned = Building(**{**building.__dict__, "yaw": yaw})
    points = np.random.default_rng(11).uniform([-60, -60, 0], [60, 60, 40], (300, 3))
    assert np.cos(yaw) == 1.0
    want = turned_reference_gamma(points, turned)
    np.testing.assert_allclose(gamma(points, [turned])[:, 0], want, rtol=1e-13)
    assert np.abs(want / turned_reference_gamma(points, building) - 1).max() > 1e-11


@pytest.mark.parametrize("exponents", SHAPES)
def test_gamma_of_a_point_in_the_building_s_axes_is_eq_1(exponents):
    building = Building("b", "superquadric", (5.0, -3.0, 20.0), (10.0, 6.0, 20.0), exponents)
    points = np.random.default_rng(12).uniform([-60, -60, 0], [60, 60, 40], (200, 3))
    want = gamma(points, [building])[:, 0]
    for point, expected in zip(points, want, strict=True):
        u, v, w = point - np.array(building.center)
        assert gamma_of(u, v, w, *building.axes, *exponents) == expected


@pytest.mark.parametrize("exponents", SHAPES)
@pytest.mark.parametrize("fraction", [-0.9, -0.3, 0.2, 0.6, 0.95])
def test_a_cross_section_at_a_height_lies_on_the_surface(exponents, fraction):
    building = Building("b", "superquadric", (5.0, -3.0, 20.0), (10.0, 6.0, 20.0), exponents, 0.4)
    height = building.center[2] + fraction * building.axes[2]
    section = footprint_outline(building, n=48, height=height)
    assert section.shape == (49, 2)
    points = np.column_stack([section, np.full(len(section), height)])
    np.testing.assert_allclose(gamma(points, [building])[:, 0], 1.0, rtol=1e-9)


def test_there_is_no_cross_section_at_or_above_the_top_or_at_or_below_the_base():
    building = Building("b", "superquadric", (5.0, -3.0, 20.0), (10.0, 6.0, 20.0), (2.0,) * 3)
    for height in (building.top, building.top + 1.0, 0.0, -1.0):
        assert footprint_outline(building, height=height).shape == (0, 2)


def test_integer_exponents_above_16_are_powers():
    """The other side of the bound: n = 17 is u^2 to the power 17 (pow), not 17 products."""
    for u in np.random.default_rng(17).uniform(-1.3, 1.3, 200):
        assert even_power(u, 17.0) == (u * u) ** 17.0


@pytest.mark.parametrize("exponents", SHAPES)
def test_an_outline_goes_round_once_and_encloses_the_footprint_s_area(exponents):
    """The shoelace area of the outline is the superellipse's, 4ab G(1 + 1/2d) G(1 + 1/2e) /
    G(1 + 1/2d + 1/2e), to within what 96 chords cut off: once round, counter-clockwise in
    (x north, y east) for a positive turn."""
    from scipy.special import gamma as gamma_function

    (a, b), (d, e) = (14.0, 6.0), exponents[:2]
    building = Building("b", "superquadric", (30.0, -20.0, 10.0), (a, b, 10.0), exponents, 0.6)
    x, y = footprint_outline(building).T
    area = 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1])
    p, q = 1 / (2 * d), 1 / (2 * e)
    exact = 4 * a * b * gamma_function(1 + p) * gamma_function(1 + q) / gamma_function(1 + p + q)
    assert area == pytest.approx(exact, rel=0.02)


def test_the_widest_half_axis_and_the_flattest_exponent_may_be_a_b_and_an_e():
    buildings = (
        Building("long", "superquadric", (0.0, 0.0, 10.0), (5.0, 40.0, 10.0), (3.0, 1.2, 2.0)),
        Building("squat", "superquadric", (90.0, 0.0, 10.0), (10.0, 8.0, 10.0), (2.0, 4.0, 2.0)),
    )
    geometry = as_arrays(buildings).geometry
    assert (geometry.widest, geometry.flattest, geometry.highest_roof) == (40.0, 1.2, 20.0)
