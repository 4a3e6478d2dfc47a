"""The edges of the building-shadow test that mutation testing found untested
(tools/results/mutation.md).

Each test holds shadow.py to a reference of its own: the footprint function sampled densely
along the segment (a brute-force march), the outline's extreme points and the footprint of a
building worked by hand, and the plain loop over every building for the ground grid.
"""

from __future__ import annotations

import numpy as np

from suav_sitl.buildings import as_arrays
from suav_sitl.scenario import Building
from suav_sitl.shadow import (
    NO_SHADOW,
    caster_of_point,
    in_shadow,
    ray_meets_footprint,
    shadow_caster,
    shadow_outline,
)
from suav_sitl.solar import SunPosition

CUBOID = (3.0, 3.0, 3.0)
CYLINDER = (1.0, 1.0, 3.0)
SHAPES = ((3.0, 3.0), (1.0, 1.0), (1.6, 2.4), (1.25, 4.0), (2.0, 1.0))


def sampled_footprint(px, py, ux, uy, s, x0, y0, a, b, d, e) -> np.ndarray:
    """The footprint function ((x - x0)/a)^(2d) + ((y - y0)/b)^(2e) at P + s u, s an array."""
    u = (px + s * ux - x0) / a
    w = (py + s * uy - y0) / b
    return (u * u) ** d + (w * w) ** e


def random_segments(n: int, seed: int):
    """Segments P + s u, s in [s0, s1], and superellipse footprints, as tuples of the
    arguments of ``ray_meets_footprint``. s0 may be negative (the segment starts behind P) and
    one direction in four is along an axis (u = +-x or +-y exactly)."""
    rng = np.random.default_rng(seed)
    axis_directions = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))
    for k in range(n):
        if k % 4 == 0:
            ux, uy = axis_directions[(k // 4) % 4]
        else:
            angle = rng.uniform(-np.pi, np.pi)
            ux, uy = np.cos(angle), np.sin(angle)
        px, py = rng.uniform(-60.0, 60.0, 2)
        s0 = rng.uniform(-80.0, 40.0)
        s1 = s0 + rng.uniform(0.0, 120.0)
        x0, y0 = rng.uniform(-30.0, 30.0, 2)
        a, b = rng.uniform(2.0, 30.0, 2)
        d, e = SHAPES[k % len(SHAPES)]
        yield (px, py, ux, uy, s0, s1, x0, y0, a, b, d, e)


def test_a_segment_meets_a_footprint_wherever_on_it_the_footprint_lies():
    # Against a march of 20 000 samples: a sample inside with margin means the segment meets
    # the footprint, all samples outside with margin means it does not. Segments may start
    # behind P (s0 < 0) and run either way along an axis.
    hits = misses = 0
    for args in random_segments(3000, seed=181):
        px, py, ux, uy, s0, s1, x0, y0, a, b, d, e = args
        s = np.linspace(s0, s1, 20_001)
        least = sampled_footprint(px, py, ux, uy, s, x0, y0, a, b, d, e).min()
        got = ray_meets_footprint(*args)
        if least <= 0.999:
            assert got, args
            hits += 1
        elif least >= 1.001:
            assert not got, args
            misses += 1
    assert hits > 300 and misses > 300


def test_a_segment_that_starts_or_ends_on_the_outline_meets_the_footprint():
    # The outline's extreme points (x0 +- a, y0) and (x0, y0 +- b) have F = 1 exactly (whole
    # metres), and the outline belongs to the footprint: a segment that only reaches one of
    # them meets it, whether it comes head-on along the normal or along the tangent (inside
    # the bounding box, where F > 1 elsewhere), or leaves from it; a metre short, it does not.
    x0, y0, a, b = 10.0, -20.0, 16.0, 8.0
    for d, e in SHAPES:
        footprint = (x0, y0, a, b, d, e)
        for (ex, ey), (nx, ny) in (
            ((x0 - a, y0), (-1.0, 0.0)),
            ((x0 + a, y0), (1.0, 0.0)),
            ((x0, y0 - b), (0.0, -1.0)),
            ((x0, y0 + b), (0.0, 1.0)),
        ):
            for ux, uy in ((-nx, -ny), (ny, -nx), (-ny, nx)):  # head-on, along the tangent
                px, py = ex - 5.0 * ux, ey - 5.0 * uy  # 5 m before the outline point
                assert ray_meets_footprint(px, py, ux, uy, 0.0, 5.0, *footprint)
                assert not ray_meets_footprint(px, py, ux, uy, 0.0, 4.0, *footprint)
            for ux, uy in ((nx, ny), (ny, -nx), (-ny, nx)):  # away, along the tangent
                assert ray_meets_footprint(ex, ey, ux, uy, 0.0, 5.0, *footprint)
                assert not ray_meets_footprint(ex, ey, ux, uy, 1.0, 5.0, *footprint)


def test_a_ray_that_reaches_the_roof_on_its_edge_is_in_shadow():
    # Sun at 45 degrees due north, (c, 0, c) exactly: the ray climbs one metre per metre. From
    # 10 m below the roof and 10 m south of the footprint's southmost point it reaches the
    # roof's height right at the outline: the edge belongs to the building, so in shadow;
    # from a metre lower it passes below the edge into the wall, a metre higher above it.
    c = float(np.sqrt(0.5))
    for exponents in (CUBOID, CYLINDER, (1.6, 2.4, 2.0)):
        building = Building("b", "superquadric", (10.0, -20.0, 40.0), (16.0, 8.0, 40.0), exponents)
        g = as_arrays([building]).geometry
        x, y, z = 10.0 - 16.0 - 10.0, -20.0, building.top - 10.0
        assert caster_of_point(x, y, z, c, 0.0, c, g) == 0
        assert caster_of_point(x, y, z - 1.0, c, 0.0, c, g) == 0
        assert caster_of_point(x, y, z + 1.0, c, 0.0, c, g) == NO_SHADOW
        # A point on the wall itself (F = 1 at s = 0) is in shadow too.
        assert caster_of_point(x + 10.0, y, z, -c, 0.0, c, g) == 0


def test_a_segment_that_passes_close_by_a_footprint_of_any_size_misses_it():
    # Circles of 0.1 mm to 10 m radius, passed by a segment whose closest approach to the
    # centre is the radius times (1 + 1e-11 ... 1e-3): outside, so no meeting; at (1 - 1e-6)
    # the segment cuts a chord of the footprint and meets it. The test is exact at every
    # scale, not only for footprints of metres.
    ux, uy = 0.6, 0.8
    for radius in (1e-4, 1e-2, 1.0, 10.0):
        for relative, expected in ((1e-11, False), (1e-8, False), (1e-3, False), (-1e-6, True)):
            distance = radius * (1.0 + relative)
            closest = (distance * uy, -distance * ux)  # the foot of the perpendicular
            px, py = closest[0] - 10 * radius * ux, closest[1] - 10 * radius * uy
            got = ray_meets_footprint(
                px, py, ux, uy, 0.0, 20 * radius, 0.0, 0.0, radius, radius, 1.0, 1.0
            )
            assert got is expected, (radius, relative)


def sun_vector(elevation_deg: float, north: float, east: float) -> tuple[float, float, float]:
    """A unit vector toward the sun at this elevation, its horizontal part along (north, east)
    (a unit vector given exactly, e.g. (0, 1) for due east)."""
    el = np.radians(elevation_deg)
    return (float(np.cos(el)) * north, float(np.cos(el)) * east, float(np.sin(el)))


def test_a_ray_along_a_wall_touches_the_outline_at_one_point_and_is_in_shadow():
    # Rays parallel to a footprint's axis (a sun due north, south, east or west, given
    # exactly) on the line of a wall of its bounding box, e.g. y = y0 + b, meet the footprint
    # in the single point (x0, y0 + b), where F = 1: the outline belongs to the footprint, so
    # they are in shadow, from 60 m, 1 m or 0 m before that point. A metre further out they
    # pass by: sunlit; and one step of the floating-point grid out too, although there the
    # offset from the centre, (y - y0) / b, rounds to 1 (the walls lie nearer to 0 than the
    # half-axes, so their floating-point steps are finer than those of the offsets).
    for exponents in (CUBOID, CYLINDER, (1.6, 2.4, 2.0)):
        for x0, y0 in ((-2.0, -1.0), (2.0, 1.0)):
            building = Building("b", "superquadric", (x0, y0, 40.0), (16.0, 8.0, 40.0), exponents)
            g = as_arrays([building]).geometry
            for edge, normal in (
                ((x0 + 16.0, y0), (1.0, 0.0)),
                ((x0 - 16.0, y0), (-1.0, 0.0)),
                ((x0, y0 + 8.0), (0.0, 1.0)),
                ((x0, y0 - 8.0), (0.0, -1.0)),
            ):
                for along in ((normal[1], -normal[0]), (-normal[1], normal[0])):
                    sun = sun_vector(30.0, *along)
                    for run in (60.0, 1.0, 0.0):
                        x, y = edge[0] - run * along[0], edge[1] - run * along[1]
                        out = (np.nextafter(x, x + normal[0]), np.nextafter(y, y + normal[1]))
                        case = (exponents, x0, normal, along, run)
                        assert caster_of_point(x, y, 1.0, *sun, g) == 0, case
                        assert (
                            caster_of_point(x + normal[0], y + normal[1], 1.0, *sun, g) == NO_SHADOW
                        )
                        assert caster_of_point(*out, 1.0, *sun, g) == NO_SHADOW, case


def test_a_sun_straight_overhead_shades_the_footprint_below_the_roof():
    # Sun at the zenith, (0, 0, 1) exactly: the ray is vertical, so a point is shaded iff it
    # lies inside a footprint and below that building's roof (the footprint worked by hand).
    buildings = [
        Building("box", "cuboid", (0.0, 0.0, 30.0), (20.0, 10.0, 30.0), CUBOID),
        Building("tube", "cylinder", (50.0, 10.0, 20.0), (8.0, 8.0, 20.0), CYLINDER),
        Building("quad", "superquadric", (-40.0, 40.0, 45.0), (12.0, 6.0, 15.0), (1.6, 2.4, 2.0)),
    ]
    g = as_arrays(buildings).geometry
    rng = np.random.default_rng(182)
    points = np.column_stack([rng.uniform(-70, 70, (3000, 2)), rng.uniform(0, 70, 3000)])
    got = np.array([caster_of_point(x, y, z, 0.0, 0.0, 1.0, g) for x, y, z in points])
    expected = np.full(len(points), NO_SHADOW)
    margin = np.zeros(len(points), bool)
    for k, bld in enumerate(buildings):
        (x0, y0, z0), (a, b, c), (d, e, _) = bld.center, bld.axes, bld.exponents
        f = abs((points[:, 0] - x0) / a) ** (2 * d) + abs((points[:, 1] - y0) / b) ** (2 * e)
        below = points[:, 2] < z0 + c
        expected[(f < 1) & below & (expected == NO_SHADOW)] = k
        margin |= below & (abs(f - 1) < 1e-9)
    np.testing.assert_array_equal(got[~margin], expected[~margin])
    assert (expected >= 0).sum() > 100 and (expected == NO_SHADOW).sum() > 100
    # Above a roof nothing is shaded, even over the footprint.
    assert caster_of_point(0.0, 0.0, 60.0, 0.0, 0.0, 1.0, g) == NO_SHADOW
    sun = SunPosition(np.radians(90.0), 0.0)  # the zenith through angles: cos(90 deg) ~ 6e-17
    np.testing.assert_array_equal(shadow_caster(points, sun, buildings)[~margin], expected[~margin])


def test_a_building_casts_no_shadow_on_the_plane_of_its_roof():
    # Only a roof above a point can shade it: level with the roof nothing is shaded, so the
    # shadow outline on that plane is empty; a millimetre lower it is the swept footprint.
    sun = SunPosition(np.radians(40.0), np.radians(200.0))
    building = Building("box", "cuboid", (0.0, 0.0, 30.0), (20.0, 10.0, 30.0), CUBOID)
    rng = np.random.default_rng(183)
    points = np.column_stack([rng.uniform(-80, 80, (2000, 2)), np.full(2000, building.top)])
    assert not in_shadow(points, sun, [building]).any()
    assert len(shadow_outline(building, sun, building.top)) == 0
    points[:, 2] = building.top - 1e-3
    assert in_shadow(points, sun, [building]).any()
    assert len(shadow_outline(building, sun, building.top - 1e-3)) > 4


def random_city(n: int, seed: int) -> list[Building]:
    """n turned boxes and cylinders of 10-120 m on a 600 m square (a ground grid's worth)."""
    rng = np.random.default_rng(seed)
    city = []
    for k in range(n):
        height = rng.uniform(10.0, 120.0)
        kind, exponents = ("cuboid", CUBOID) if k % 3 else ("cylinder", CYLINDER)
        axes = (rng.uniform(5.0, 30.0), rng.uniform(5.0, 30.0), height / 2)
        centre = (*rng.uniform(-300.0, 300.0, 2), height / 2)
        city.append(Building(f"b{k}", kind, centre, axes, exponents, rng.uniform(-np.pi, np.pi)))
    return city


def moved(city: list[Building], shift: np.ndarray) -> list[Building]:
    """The city moved by ``shift`` (north, east, up) [m]."""
    return [
        Building(b.name, b.kind, tuple(np.add(b.center, shift)), b.axes, b.exponents, b.yaw)
        for b in city
    ]


def test_shadows_do_not_depend_on_where_the_origin_is():
    # Moving the city and the points together (by whole metres, so that every offset is the
    # same number) moves the shadows with them: the same casters, with the ground grid (many
    # buildings) as with the loop over them all, wherever the origin is, below or above.
    city = random_city(80, seed=184)
    rng = np.random.default_rng(185)
    points = np.column_stack([rng.uniform(-350, 350, (3000, 2)), rng.uniform(0, 130, 3000)])
    for sun in (SunPosition(np.radians(35.0), np.radians(200.0)), SunPosition(0.15, 1.6)):
        g = as_arrays(city).geometry
        assert g.grid_nx > 0
        loop = g._replace(grid_nx=0, grid_ny=0)
        expected = np.array([caster_of_point(*p, *sun.direction, loop) for p in points])
        assert 0.05 < np.mean(expected >= 0) < 0.95
        for shift in ([0.0, 0.0, -500.0], [0.0, 0.0, 300.0], [1e3, -2e3, 0.0], [-1e3, 2e3, 0.0]):
            got = shadow_caster(points + shift, sun, moved(city, np.array(shift)))
            np.testing.assert_array_equal(got, expected, err_msg=str(shift))


def _gridded_city_and_points(seed: int):
    """A random city of 60 buildings, its geometry with the ground grid and without it (the
    loop over every building), and 1500 points in and around it."""
    city = random_city(60, seed=seed)
    g = as_arrays(city).geometry
    assert g.grid_nx > 0
    rng = np.random.default_rng(seed + 1)
    points = np.column_stack([rng.uniform(-350, 350, (1500, 2)), rng.uniform(0, 130, 1500)])
    return city, g, g._replace(grid_nx=0, grid_ny=0), points


def test_a_sun_on_the_horizon_finds_the_same_casters_with_the_grid_as_without():
    # At elevations of 1e-6 to 1e-20 rad the ray runs 1e6 to 1e20 m per metre of rise,
    # across the whole ground grid and beyond any integer cell index: the answer is still
    # the least index of a shading building, as the loop over every building finds it.
    city, _, loop, points = _gridded_city_and_points(186)
    for elevation in (1e-6, 1e-12, 1e-20):
        sun = SunPosition(elevation, 2.0)
        expected = np.array([caster_of_point(*p, *sun.direction, loop) for p in points])
        assert 0.05 < np.mean(expected >= 0) < 0.95
        np.testing.assert_array_equal(shadow_caster(points, sun, city), expected)


def test_suns_along_the_axes_find_the_same_casters_with_the_grid_as_without():
    # Suns due north, south, east and west and at the zenith, given exactly (a zero north or
    # east component): the ground grid walks the cells of a ray with no extent along an
    # axis, and finds the same casters as the loop over every building.
    _, g, loop, points = _gridded_city_and_points(188)
    suns = [sun_vector(20.0, *along) for along in ((1, 0), (-1, 0), (0, 1), (0, -1))]
    for sun in [*suns, (0.0, 0.0, 1.0)]:
        expected = [caster_of_point(*p, *sun, loop) for p in points]
        assert 0.05 < np.mean(np.array(expected) >= 0) < 0.95
        assert [caster_of_point(*p, *sun, g) for p in points] == expected, sun


def swept_extent(building: Building, sun: SunPosition, height: float) -> np.ndarray:
    """By hand: the bounding box [[x_min, y_min], [x_max, y_max]] of an axis-aligned
    building's shadow on the plane z = height, its footprint's box [x0 -+ a, y0 -+ b] swept
    from the run max(base - height, 0) to top - height away from the sun [m]."""
    (x0, y0, z0), (a, b, c) = building.center, building.axes
    away = -np.array([np.cos(sun.azimuth), np.sin(sun.azimuth)]) / np.tan(sun.elevation)
    runs = np.array([max(z0 - c - height, 0.0), z0 + c - height])
    shifts = runs[:, None] * away
    return np.array([[x0 - a, y0 - b] + shifts.min(0), [x0 + a, y0 + b] + shifts.max(0)])


def inside_convex(ring: np.ndarray, points: np.ndarray, tol: float) -> np.ndarray:
    """Whether each point is inside or within ``tol`` [m] of the convex ring (closed, either
    orientation)."""
    start, edge = ring[:-1], np.diff(ring, axis=0)
    cross = edge[:, 0] * (points[:, None, 1] - start[:, 1]) - edge[:, 1] * (
        points[:, None, 0] - start[:, 0]
    )
    cross /= np.hypot(*edge.T)
    return (cross >= -tol).all(1) | (cross <= tol).all(1)


def test_the_shadow_outline_spans_the_swept_footprint():
    # The outline reaches the shadow's extreme points (its bounding box is the footprint's
    # box swept away from the sun, by hand) and encloses the footprint's outline at both
    # ends of the sweep; a building above the plane or a sun below the horizon casts an
    # empty outline, still an array of (x, y) points.
    from suav_sitl.buildings import footprint_outline

    suns = [SunPosition(np.radians(el), np.radians(az)) for el, az in ((40, 200), (25, 300))]
    for sun in suns:
        for exponents in (CUBOID, CYLINDER, (1.6, 2.4, 2.0)):
            bridge = Building("b", "superquadric", (5.0, -8.0, 50.0), (20.0, 12.0, 10.0), exponents)
            for height in (12.0, 45.0):  # below the bridge's base, and between base and top
                outline = shadow_outline(bridge, sun, height)
                extent = np.array([outline.min(0), outline.max(0)])
                np.testing.assert_allclose(extent, swept_extent(bridge, sun, height), atol=1e-9)
                away = -np.array([np.cos(sun.azimuth), np.sin(sun.azimuth)]) / np.tan(sun.elevation)
                base = footprint_outline(bridge)
                for run in (max(40.0 - height, 0.0), 60.0 - height):
                    assert inside_convex(outline, base + run * away, 1e-9).all()
        assert shadow_outline(bridge, sun, 60.0).shape == (0, 2)
    down = SunPosition(np.radians(-5.0), 1.0)
    assert shadow_outline(bridge, down, 12.0).shape == (0, 2)


def test_a_point_just_in_front_of_a_sunlit_wall_is_sunlit():
    # Suns due north, south, east and west: the footprint's extreme point toward the sun,
    # e.g. (x0 + a, y0) for a sun due north, is where the sunlit wall faces it. A point up to
    # a metre in front of it, between base and roof, looks at the sun over open ground
    # (the footprint is convex): sunlit. A point as far behind it is inside: in shadow.
    for exponents in (CUBOID, CYLINDER, (1.6, 2.4, 2.0)):
        building = Building("b", "superquadric", (10.0, -20.0, 40.0), (16.0, 8.0, 40.0), exponents)
        (x0, y0, z0), (a, b, _) = building.center, building.axes
        for azimuth, (ex, ey), (nx, ny) in (
            (0.0, (x0 + a, y0), (1.0, 0.0)),
            (180.0, (x0 - a, y0), (-1.0, 0.0)),
            (90.0, (x0, y0 + b), (0.0, 1.0)),
            (270.0, (x0, y0 - b), (0.0, -1.0)),
        ):
            sun = SunPosition(np.radians(35.0), np.radians(azimuth))
            gap = np.array([0.02, 0.2, 0.5, 0.95])[:, None]
            front = np.column_stack([(ex, ey) + gap * (nx, ny), np.full(len(gap), z0)])
            behind = np.column_stack([(ex, ey) - gap * (nx, ny), np.full(len(gap), z0)])
            assert not in_shadow(front, sun, [building]).any(), (exponents, azimuth)
            assert in_shadow(behind, sun, [building]).all(), (exponents, azimuth)


BOUNDS_CHECKED_WALK = """
import numpy as np
from suav_sitl.buildings import as_arrays
from suav_sitl.scenario import Building
from suav_sitl.shadow import caster_of_point

rng = np.random.default_rng(190)
city = [
    Building(f"b{k}", "cuboid", (*rng.uniform(-300, 300, 2), 30.0), (*rng.uniform(5, 30, 2), 30.0),
             (3.0, 3.0, 3.0), rng.uniform(-3, 3))
    for k in range(60)
]
g = as_arrays(city).geometry
loop = g._replace(grid_nx=0, grid_ny=0)
points = np.column_stack([rng.uniform(-500, 500, (400, 2)), rng.uniform(0, 70, 400)])
for elevation in (1e-6, 1e-20):
    c, s = np.cos(elevation), np.sin(elevation)
    for sun in [(c, 0.0, s), (-c, 0.0, s), (0.0, c, s), (0.0, -c, s), (0.6 * c, 0.8 * c, s),
                (-0.8 * c, -0.6 * c, s), (0.5, 0.5, 0.5**0.5)]:
        for p in points:
            assert caster_of_point(*p, *sun, g) == caster_of_point(*p, *sun, loop)
print("walked")
"""


def test_the_ground_grid_walk_reads_only_its_own_cells(tmp_path):
    # Rays from inside and around a city, toward suns low enough (1e-6 and 1e-20 rad) that
    # their reach crosses the grid's every edge, compiled with bounds checking in a fresh
    # process: the walk stays within the grid's cell arrays (an index past them raises
    # IndexError) and finds the loop's casters.
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[1])
    path = os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": str(tmp_path)}
    env["PYTHONPATH"] = path
    run = subprocess.run(
        [sys.executable, "-c", BOUNDS_CHECKED_WALK], env=env, capture_output=True, text=True
    )
    assert run.returncode == 0 and run.stdout.strip() == "walked", run.stderr[-2000:]


def test_a_grid_of_small_obstacles_finds_the_same_casters_as_the_loop():
    # Forty posts and kiosks of 0.1-0.4 m half-width on a 20 m square: the ground grid's
    # cells are then under a metre wide, and the walk still finds the loop's casters.
    rng = np.random.default_rng(191)
    posts = []
    for k in range(40):
        height = rng.uniform(2.0, 10.0)
        axes = (*rng.uniform(0.1, 0.4, 2), height / 2)
        exponents = CUBOID if k % 2 else CYLINDER
        posts.append(
            Building(
                f"p{k}", "superquadric", (*rng.uniform(-10, 10, 2), height / 2), axes, exponents
            )
        )
    g = as_arrays(posts).geometry
    assert g.grid_nx > 0 and g.cell < 1.0
    loop = g._replace(grid_nx=0, grid_ny=0)
    points = np.column_stack([rng.uniform(-25, 25, (3000, 2)), rng.uniform(0, 10, 3000)])
    for sun in (SunPosition(np.radians(10.0), np.radians(200.0)), SunPosition(0.4, 0.9)):
        expected = np.array([caster_of_point(*p, *sun.direction, loop) for p in points])
        assert 0.02 < np.mean(expected >= 0) < 0.95
        np.testing.assert_array_equal(shadow_caster(points, sun, posts), expected)


def test_a_low_wide_building_shades_where_a_march_along_the_ray_meets_it():
    # Footprints far wider and longer than the building is high, turned: the test of each
    # building must clip the ray to the footprint's own box, not to one of its height.
    # Reference: the footprint function marched along the ray's stretch between the base's
    # and the roof's heights; decided where a sample is inside, or all are outside, by a margin.
    rng = np.random.default_rng(11)
    for axes, exponents, yaw in (
        ((12.0, 45.0, 3.0), (2.0, 2.0, 2.0), 0.4),
        ((40.0, 10.0, 2.5), (1.0, 3.0, 1.0), -1.1),
        ((30.0, 30.0, 4.0), (1.25, 1.25, 2.0), 2.5),
    ):
        building = Building("w", "superquadric", (5.0, -8.0, axes[2]), axes, exponents, yaw)
        g = as_arrays([building]).geometry
        c, s = np.cos(yaw), np.sin(yaw)
        decided = []
        for _ in range(300):
            px, py = rng.uniform(-60.0, 60.0, 2)
            pz = rng.uniform(0.0, 0.9 * building.top)
            elevation, azimuth = rng.uniform(0.15, 0.6), rng.uniform(-np.pi, np.pi)
            sun = (
                np.cos(elevation) * np.cos(azimuth),
                np.cos(elevation) * np.sin(azimuth),
                np.sin(elevation),
            )
            run_per_rise = np.cos(elevation) / np.sin(elevation)
            reach = np.linspace(0.0, (building.top - pz) * run_per_rise, 20001)
            dx = px + reach * np.cos(azimuth) - 5.0
            dy = py + reach * np.sin(azimuth) + 8.0
            u, v = dx * c + dy * s, -dx * s + dy * c
            footprint = np.abs(u / axes[0]) ** (2 * exponents[0]) + np.abs(v / axes[1]) ** (
                2 * exponents[1]
            )
            if footprint.min() < 1.0 - 1e-3:
                expected = 0
            elif footprint.min() > 1.0 + 1e-3:
                expected = NO_SHADOW
            else:
                continue
            decided.append(expected)
            assert caster_of_point(px, py, pz, *sun, g) == expected, (axes, px, py, pz, sun)
        assert len(decided) > 250 and decided.count(0) > 30 and decided.count(NO_SHADOW) > 30
