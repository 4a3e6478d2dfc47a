"""Building shadows (section 2.3.3): is a point's ray toward the sun blocked by a building?

A building shades a point when the ray from the point toward the sun meets the building's
side surface: it enters the footprint (u/a)^(2d) + (v/b)^(2e) <= 1, (u, v) the offset in the
building's own axes (turned by its yaw), at a height between the building's base z0 - c and
its top z0 + c. Only buildings whose top is above the point can shade it. With many
buildings a ground grid (``buildings.Geometry``) limits the test to those the ray can reach.

The test is exact. The ray's horizontal trace is a segment s in [s0, s1]; the footprint
function F(s) along it is convex (the footprint is a superellipse with exponents >= 2), so
the segment meets the footprint iff min F <= 1. The minimum is bracketed by bisection on
F'(s), and tangent lines at the bracket give a lower bound that rejects most near misses in
a few steps. The kernel is compiled with numba because the planner calls it on every step of
every candidate path.

References
----------
.. [1] J. Wu, H. Wang, N. Li, P. Yao, Y. Huang, H. Yang, "Path planning for solar-powered UAV in
   urban environment", Neurocomputing 275 (2018) 2055-2065, :doi:`10.1016/j.neucom.2017.10.037`.
   Section 2.3.3 (steps 1-3, eq. 17). Readings (``docs/paper-corrections.md``): the ray runs from
   the point toward the sun in (north, east, up), since eq. 17 mixes eq. 6's down axis with a
   height; the side surface is eq. 1 without its z term, between the base and the roof; the
   intersection test is exact.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np

from suav_sitl.buildings import (
    BuildingArrays,
    Geometry,
    as_arrays,
    even_power,
    odd_power,
    turned_offsets,
)
from suav_sitl.scenario import Building
from suav_sitl.solar import SunPosition

NO_SHADOW = -1
#: A sun this close to the horizon (run per rise) casts rays across the whole grid: loop.
GRID_RUN_LIMIT = 1e6


@numba.njit(cache=True, inline="always")
def _footprint_along(px, py, ux, uy, s, x0, y0, a, b, d, e):
    """F(s) and F'(s) of the footprint function along the horizontal ray P + s u."""
    u = (px + s * ux - x0) / a
    w = (py + s * uy - y0) / b
    value = even_power(u, d) + even_power(w, e)
    slope = 2 * d / a * ux * odd_power(u, d) + 2 * e / b * uy * odd_power(w, e)
    return value, slope


@numba.njit(cache=True, inline="always")
def _clip_to_box(p, u, low, high, s0, s1):
    """Liang-Barsky clip of the parameter interval [s0, s1] to low <= p + s u <= high."""
    if u == 0.0:
        if p < low or p > high:
            return 1.0, 0.0
        return s0, s1
    ta = (low - p) / u
    tb = (high - p) / u
    if ta > tb:
        ta, tb = tb, ta
    return max(s0, ta), min(s1, tb)


@numba.njit(cache=True, error_model="python")
def ray_meets_footprint(px, py, ux, uy, s0, s1, x0, y0, a, b, d, e):
    """Whether the horizontal segment P + s u, s in [s0, s1], meets the footprint."""
    s0, s1 = _clip_to_box(px, ux, x0 - a, x0 + a, s0, s1)
    s0, s1 = _clip_to_box(py, uy, y0 - b, y0 + b, s0, s1)
    if s0 > s1:
        return False
    f0, g0 = _footprint_along(px, py, ux, uy, s0, x0, y0, a, b, d, e)
    if f0 <= 1.0:
        return True
    f1, g1 = _footprint_along(px, py, ux, uy, s1, x0, y0, a, b, d, e)
    if f1 <= 1.0:
        return True
    if g0 >= 0.0 or g1 <= 0.0:
        return False  # F is monotone on the interval, and both ends are outside
    for _ in range(80):
        # Tangent lines at both ends bound the convex F from below.
        s_cross = (f1 - f0 + g0 * s0 - g1 * s1) / (g0 - g1)
        if f0 + g0 * (s_cross - s0) > 1.0:
            return False
        mid = 0.5 * (s0 + s1)
        fm, gm = _footprint_along(px, py, ux, uy, mid, x0, y0, a, b, d, e)
        if fm <= 1.0:
            return True
        if gm < 0.0:
            s0, f0, g0 = mid, fm, gm
        else:
            s1, f1, g1 = mid, fm, gm
        if s1 - s0 < 1e-9:
            return False
    return False


@numba.njit(cache=True, inline="always")
def _shades(k, px, py, pz, ux, uy, run_per_rise, g: Geometry) -> bool:
    """Whether building k blocks the ray from P toward the sun (horizontal direction u)."""
    center, axes, exponents = g.center, g.axes, g.exponents
    base = center[k, 2] - axes[k, 2]
    top = center[k, 2] + axes[k, 2]
    if top <= pz:
        return False
    s0 = max(0.0, (base - pz) * run_per_rise)
    s1 = (top - pz) * run_per_rise
    # A turned building is tested in its own axes: the point, the ray and the centre turn.
    c, s = g.cos_yaw[k], g.sin_yaw[k]
    point_u, point_v = turned_offsets(px, py, c, s)
    ray_u, ray_v = turned_offsets(ux, uy, c, s)
    center_u, center_v = turned_offsets(center[k, 0], center[k, 1], c, s)
    # The footprint test's first step, here too: most rays miss the bounding box, and
    # inlined the miss costs no call (ray_meets_footprint repeats it, to the same numbers).
    a, b = axes[k, 0], axes[k, 1]
    low, high = _clip_to_box(point_u, ray_u, center_u - a, center_u + a, s0, s1)
    low, high = _clip_to_box(point_v, ray_v, center_v - b, center_v + b, low, high)
    if low > high:
        return False
    return ray_meets_footprint(
        point_u,
        point_v,
        ray_u,
        ray_v,
        s0,
        s1,
        center_u,
        center_v,
        axes[k, 0],
        axes[k, 1],
        exponents[k, 0],
        exponents[k, 1],
    )


@numba.njit(cache=True, error_model="python", _nrt=False)
def _first_caster_in_grid(px, py, pz, ux, uy, run_per_rise, g: Geometry) -> int:
    """The least index of a shading building, from the grid cells the ray's reach covers."""
    if g.highest_roof <= pz:
        return -1
    reach = (g.highest_roof - pz) * run_per_rise
    ex, ey = px + reach * ux, py + reach * uy
    i0 = max(int(math.floor((min(px, ex) - g.grid_x) / g.cell)), 0)
    i1 = min(int(math.floor((max(px, ex) - g.grid_x) / g.cell)), g.grid_nx - 1)
    j0 = max(int(math.floor((min(py, ey) - g.grid_y) / g.cell)), 0)
    j1 = min(int(math.floor((max(py, ey) - g.grid_y) / g.cell)), g.grid_ny - 1)
    best = g.center.shape[0]
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            cell = i * g.grid_ny + j
            for item in range(g.cell_start[cell], g.cell_start[cell + 1]):
                k = g.cell_items[item]
                if k < best and _shades(k, px, py, pz, ux, uy, run_per_rise, g):
                    best = k
    return best if best < g.center.shape[0] else -1


# Inlined: the rollout kernel tests every step, and inlined the test takes the kernel's
# settings (no reference counts, no zero tests: rifds.rollout._fly_one) whoever compiled it
# first. The two compiled functions it calls name theirs: the python error model (a zero
# divisor raises), and for the grid's walk no reference counts (it allocates nothing).
@numba.njit(cache=True, inline="always")
def caster_of_point(px, py, pz, sun_north, sun_east, sun_up, g: Geometry) -> int:
    """Index of the first building that shades point P, or -1 (NO_SHADOW).

    ``sun_*`` is the unit vector toward the sun; a sun at or below the horizon casts no
    building shadow (there is no beam to block). With a ground grid (many buildings) only
    the buildings in the cells the ray can reach are tested; the answer, the least index of
    a shading building, is the same as the loop's over all of them.
    """
    if sun_up <= 0.0:
        return -1
    horizontal = np.sqrt(sun_north * sun_north + sun_east * sun_east)
    if horizontal == 0.0:
        ux, uy, run_per_rise = 1.0, 0.0, 0.0
    else:
        ux, uy, run_per_rise = sun_north / horizontal, sun_east / horizontal, horizontal / sun_up
    if g.grid_nx > 0 and run_per_rise < GRID_RUN_LIMIT:
        return _first_caster_in_grid(px, py, pz, ux, uy, run_per_rise, g)
    for k in range(g.center.shape[0]):
        if _shades(k, px, py, pz, ux, uy, run_per_rise, g):
            return k
    return -1


@numba.njit(cache=True)
def _caster_kernel(points, sun_vector, g, out):
    for i in range(points.shape[0]):
        out[i] = caster_of_point(
            points[i, 0],
            points[i, 1],
            points[i, 2],
            sun_vector[0],
            sun_vector[1],
            sun_vector[2],
            g,
        )


def shadow_caster(
    points: np.ndarray, sun: SunPosition, buildings: Sequence[Building] | BuildingArrays
) -> np.ndarray:
    """Index of the building that shades each point, or -1 where the point is sunlit.

    Parameters
    ----------
    points : array_like, shape (..., 3)
        Positions (x north, y east, z up) [m].
    sun : SunPosition
        A single sun position (scalar elevation and azimuth) [rad].
    buildings : sequence of Building or BuildingArrays

    Returns
    -------
    numpy.ndarray of int, shape (...)
        The first shading building's index in ``buildings``, else -1.
    """
    arrays = as_arrays(buildings)
    points = np.asarray(points, dtype=float)
    flat = np.ascontiguousarray(points.reshape(-1, 3))
    sun_vector = np.asarray(sun.direction, dtype=float).reshape(3)
    out = np.empty(flat.shape[0], dtype=np.int64)
    _caster_kernel(flat, sun_vector, arrays.geometry, out)
    return out.reshape(points.shape[:-1])


def in_shadow(
    points: np.ndarray, sun: SunPosition, buildings: Sequence[Building] | BuildingArrays
) -> np.ndarray:
    """Whether each point lies in a building's shadow (section 2.3.3), shape (...).

    Exact ray test; see :func:`shadow_caster` for the arguments.
    """
    return shadow_caster(points, sun, buildings) != NO_SHADOW


def shadow_outline(building: Building, sun: SunPosition, height: float, n: int = 96) -> np.ndarray:
    """Outline (m, 2) of the shadow a building casts on the plane z = ``height`` [m].

    The footprint swept away from the sun between the runs (max(base, height) - height) and
    (top - height), each divided by tan(elevation): the convex hull of the two translates of
    the footprint. Empty when the building is lower than the plane or the sun is down. For
    plots; :func:`in_shadow` is the exact test.
    """
    from scipy.spatial import ConvexHull

    from suav_sitl.buildings import footprint_outline

    if building.top <= height or float(sun.elevation) <= 0:
        return np.zeros((0, 2))
    base_height = building.center[2] - building.axes[2]
    away = -np.array([np.cos(float(sun.azimuth)), np.sin(float(sun.azimuth))])
    away = away / np.tan(float(sun.elevation))
    near = max(base_height - height, 0.0) * away
    far = (building.top - height) * away
    base = footprint_outline(building, n)[:-1]
    cloud = np.vstack([base + near, base + far])
    hull = cloud[ConvexHull(cloud).vertices]
    return np.vstack([hull, hull[:1]])
