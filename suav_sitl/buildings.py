"""Superquadric buildings (eq. 1): Gamma, its gradient and footprint tests, vectorised.

Gamma(xi) = (u/a)^(2d) + (v/b)^(2e) + ((z - z0)/c)^(2f)

where (u, v) are the horizontal offsets from the centre in the building's own axes: a
building may be turned by ``yaw`` [rad], the heading of its local x axis clockwise from
north, so u = dx cos(yaw) + dy sin(yaw) and v = -dx sin(yaw) + dy cos(yaw) with
dx = x - x0 (north) and dy = y - y0 (east). The paper's buildings are axis-aligned
(yaw = 0), for which u = dx and v = dy exactly.

Gamma > 1 is outside (safe), Gamma <= 1 is inside or on the surface. Points have shape
(..., 3) in the local frame (x north, y east, z up) [m]; results gain a trailing axis of
length K, one entry per building. The compiled functions (:func:`gamma_of`,
:func:`gradient_of`, :func:`gammas_into`, :func:`level_gammas_into`) serve the planner's
kernel, the reference rollout and the numpy functions below alike; integer exponents are
evaluated as products, not ``pow``.

References
----------
.. [1] J. Wu, H. Wang, N. Li, P. Yao, Y. Huang, H. Yang, "Path planning for solar-powered UAV in
   urban environment", Neurocomputing 275 (2018) 2055-2065, :doi:`10.1016/j.neucom.2017.10.037`.
   Eq. 1, as printed, and the normal n_k of eq. 21. The paper's buildings are axis-aligned; ``yaw``
   is the project's addition. The paper gives no exponents for its "approximately" cuboid and
   cylinder; a scenario's kinds stand for (3, 3, 3) and (1, 1, 3) (``scenario.KIND_EXPONENTS``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numba
import numpy as np

from suav_sitl.scenario import Building


class Geometry(NamedTuple):
    """The buildings as compiled code takes them: (K, 3) arrays, the yaw's (K,) cos and sin,
    and a uniform grid over the ground that lists the buildings each cell may hold.

    Cell (i, j) covers x in [grid_x + i cell, grid_x + (i + 1) cell) and the same in y; its
    buildings are ``cell_items[cell_start[i ny + j]:cell_start[i ny + j + 1]]``, every
    building whose bounding circle (radius sqrt(a^2 + b^2) about its centre, whatever its
    yaw) overlaps the cell. ``grid_nx = 0`` means no grid: few buildings are faster in a loop.
    """

    center: np.ndarray  # (x0, y0, z0) [m]
    axes: np.ndarray  # (a, b, c) [m]
    exponents: np.ndarray  # (d, e, f) [-]
    cos_yaw: np.ndarray  # [-]
    sin_yaw: np.ndarray  # [-]
    grid_x: float  # [m] south-west corner of the grid
    grid_y: float  # [m]
    cell: float  # [m] side of a cell
    grid_nx: int
    grid_ny: int
    cell_start: np.ndarray  # (nx ny + 1,) int
    cell_items: np.ndarray  # building indices, int
    highest_roof: float  # [m] the greatest z0 + c
    widest: float  # [m] the greatest horizontal half-axis, max(a, b)
    flattest: float  # [-] the least horizontal shape exponent, min(d, e)


#: Below this many buildings the grid does not pay for itself.
GRID_MIN_BUILDINGS = 24
#: At most this many cells along a side of the grid.
GRID_MAX_CELLS = 256


def ground_grid(center: np.ndarray, axes: np.ndarray):
    """The grid of :class:`Geometry` for buildings of (K, 3) centres and half-axes.

    Returns (grid_x, grid_y, cell, nx, ny, cell_start, cell_items); nx = 0 when the buildings
    are too few for a grid. The cell side is twice the median bounding radius.
    """
    K = len(center)
    if K < GRID_MIN_BUILDINGS:
        return 0.0, 0.0, 1.0, 0, 0, np.zeros(1, np.int64), np.zeros(0, np.int64)
    radius = np.hypot(axes[:, 0], axes[:, 1])
    low = (center[:, :2] - radius[:, None]).min(axis=0)
    high = (center[:, :2] + radius[:, None]).max(axis=0)
    # n cells hold a span s when s / cell < n: the side s / (n - 1) keeps to GRID_MAX_CELLS.
    widest_span = float((high - low).max())
    cell = max(2.0 * float(np.median(radius)), widest_span / (GRID_MAX_CELLS - 1))
    nx, ny = (int(v) for v in np.floor((high - low) / cell) + 1)
    first = np.floor((center[:, :2] - radius[:, None] - low) / cell).astype(np.int64)
    last = np.floor((center[:, :2] + radius[:, None] - low) / cell).astype(np.int64)
    members: list[list[int]] = [[] for _ in range(nx * ny)]
    for k in range(K):
        for i in range(first[k, 0], last[k, 0] + 1):
            for j in range(first[k, 1], last[k, 1] + 1):
                members[i * ny + j].append(k)
    counts = np.array([len(m) for m in members], dtype=np.int64)
    cell_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    cell_items = np.array([k for m in members for k in m], dtype=np.int64)
    return float(low[0]), float(low[1]), cell, nx, ny, cell_start, cell_items


@dataclass(frozen=True)
class BuildingArrays:
    """Buildings as contiguous arrays, the form the kernels take. Each array is (K, 3)."""

    center: np.ndarray  # (x0, y0, z0) [m]
    axes: np.ndarray  # (a, b, c) [m]
    exponents: np.ndarray  # (d, e, f) [-]
    names: tuple[str, ...]
    yaw: np.ndarray | None = None  # (K,) [rad], heading of each local x axis; None is 0

    @property
    def top(self) -> np.ndarray:
        """Roof heights z0 + c [m], shape (K,)."""
        return self.center[:, 2] + self.axes[:, 2]

    @cached_property
    def geometry(self) -> Geometry:
        """The arrays as one :class:`Geometry` record for compiled code (built once)."""
        yaw = np.zeros(len(self)) if self.yaw is None else np.asarray(self.yaw, dtype=float)
        center, axes = np.ascontiguousarray(self.center), np.ascontiguousarray(self.axes)
        return Geometry(
            center,
            axes,
            np.ascontiguousarray(self.exponents),
            np.cos(yaw),
            np.sin(yaw),
            *ground_grid(center, axes),
            float(np.max(center[:, 2] + axes[:, 2])) if len(center) else -math.inf,
            float(np.max(axes[:, :2])) if len(center) else 0.0,
            float(np.min(self.exponents[:, :2])) if len(center) else 1.0,
        )

    def __len__(self) -> int:
        return len(self.names)


def as_arrays(buildings: Sequence[Building] | BuildingArrays) -> BuildingArrays:
    """Stack a sequence of :class:`Building` into :class:`BuildingArrays` (no-op if already)."""
    if isinstance(buildings, BuildingArrays):
        return buildings
    buildings = list(buildings)
    if not buildings:
        empty = np.zeros((0, 3))
        return BuildingArrays(empty, empty.copy(), empty.copy(), (), np.zeros(0))
    return BuildingArrays(
        center=np.array([b.center for b in buildings], dtype=float),
        axes=np.array([b.axes for b in buildings], dtype=float),
        exponents=np.array([b.exponents for b in buildings], dtype=float),
        names=tuple(b.name for b in buildings),
        yaw=np.array([b.yaw for b in buildings], dtype=float),
    )


@numba.njit(cache=True, inline="always")
def even_power(u: float, half_exponent: float) -> float:
    """u^(2 n) for a shape exponent n >= 1: repeated products when n is an integer."""
    u2 = u * u
    n = int(half_exponent)
    if n == half_exponent and n <= 16:
        result = u2
        for _ in range(n - 1):
            result *= u2
        return result
    return u2**half_exponent


@numba.njit(cache=True, inline="always")
def odd_power(u: float, half_exponent: float) -> float:
    """u^(2 n - 1) with the sign of u, the factor in dGamma/dx."""
    if u == 0.0:
        return 0.0
    return even_power(u, half_exponent) / u


@numba.njit(cache=True, inline="always")
def turned_offsets(dx: float, dy: float, cos_yaw: float, sin_yaw: float):
    """A horizontal vector (dx north, dy east) in a building's own axes: (u, v).

    u = dx cos(yaw) + dy sin(yaw), v = -dx sin(yaw) + dy cos(yaw); with -sin(yaw) it turns
    a vector back from the building's axes to north and east.
    """
    if sin_yaw == 0.0 and cos_yaw == 1.0:  # not turned: the same numbers, a little sooner
        return dx, dy
    return dx * cos_yaw + dy * sin_yaw, -dx * sin_yaw + dy * cos_yaw


@numba.njit(cache=True, inline="always")
def gamma_of(u, v, w, a, b, c, d, e, f) -> float:
    """Gamma of eq. 1 from the offsets (u, v, w) [m] in a building's axes, its half-axes
    (a, b, c) [m] and its shape exponents (d, e, f) [-]."""
    return level_gamma(u, v, a, b, d, e, even_power(w / c, f))


@numba.njit(cache=True, inline="always")
def level_gamma(u, v, a, b, d, e, vertical) -> float:
    """Gamma of eq. 1 from the horizontal offsets (u, v) [m] in a building's axes and the
    vertical term ((z - z0) / c)^(2f), which level flight computes once per height."""
    return gamma_sum(even_power(u / a, d), even_power(v / b, e), vertical)


@numba.njit(cache=True, inline="always")
def gamma_sum(power_u, power_v, vertical) -> float:
    """Gamma of eq. 1 from its three terms (u/a)^(2d), (v/b)^(2e) and ((z - z0)/c)^(2f)."""
    total = 0.0
    total += power_u
    total += power_v
    total += vertical
    return total


@numba.njit(cache=True, inline="always")
def gradient_of(u, v, w, a, b, c, d, e, f, cos_yaw, sin_yaw):
    """(dGamma/dx, dGamma/dy, dGamma/dz) [m^-1], the normal n_k of eq. 21, from the offsets
    (u, v, w) in the building's axes; turned back to north, east, up by the yaw."""
    n_u = 2.0 * d / a * odd_power(u / a, d)
    n_v = 2.0 * e / b * odd_power(v / b, e)
    n_w = 2.0 * f / c * odd_power(w / c, f)
    return turned_gradient(n_u, n_v, n_w, cos_yaw, sin_yaw)


@numba.njit(cache=True, inline="always")
def turned_gradient(n_u, n_v, n_w, cos_yaw, sin_yaw):
    """The gradient (n_u, n_v, n_w) in a building's axes turned back to north, east, up."""
    # Back from the building's axes to north and east: the turn by -yaw.
    d_north, d_east = turned_offsets(n_u, n_v, cos_yaw, -sin_yaw)
    return d_north, d_east, n_w


@numba.njit(cache=True, inline="always")
def gradient_terms(a, b, c, d, e, f, w):
    """What :func:`gradient_of` takes from a building alone at the height offset w [m]: the
    factors 2d/a and 2e/b [m^-1] and the vertical component 2f/c ((w/c)^(2f-1)) [m^-1]."""
    return 2.0 * d / a, 2.0 * e / b, 2.0 * f / c * odd_power(w / c, f)


@numba.njit(cache=True, inline="always")
def gradient_of_parts(u_a, v_b, power_u, power_v, scale_u, scale_v, n_w, cos_yaw, sin_yaw):
    """:func:`gradient_of` from the pieces its Gamma was made of (u/a, v/b, (u/a)^(2d) and
    (v/b)^(2e)) and :func:`gradient_terms`: the same numbers, u^(2d-1) taken as u^(2d) / u."""
    n_u = scale_u * (0.0 if u_a == 0.0 else power_u / u_a)
    n_v = scale_v * (0.0 if v_b == 0.0 else power_v / v_b)
    return turned_gradient(n_u, n_v, n_w, cos_yaw, sin_yaw)


# Compiled helpers take scalars: numba calls them cheaply, while a call that passes arrays
# costs more than the formula. The loops over buildings below index the arrays once.


@numba.njit(cache=True)
def vertical_terms_into(z: float, g: Geometry, out: np.ndarray) -> None:
    """The vertical term ((z - z0) / c)^(2f) of eq. 1 of every building at height z [m]."""
    center, axes, exponents = g.center, g.axes, g.exponents
    for k in range(center.shape[0]):
        out[k] = even_power((z - center[k, 2]) / axes[k, 2], exponents[k, 2])


@numba.njit(cache=True, inline="always")
def level_gammas_into(x: float, y: float, vertical: np.ndarray, g: Geometry, out) -> float:
    """Gamma of every building at (x, y) on a level whose vertical terms are ``vertical``
    (:func:`vertical_terms_into`): the same numbers as :func:`gammas_into` there. Returns
    the smallest (inf with no buildings): at most 1 inside or on a building."""
    center, axes, exponents = g.center, g.axes, g.exponents
    lowest = math.inf
    for k in range(center.shape[0]):
        u, v = turned_offsets(x - center[k, 0], y - center[k, 1], g.cos_yaw[k], g.sin_yaw[k])
        out[k] = level_gamma(
            u, v, axes[k, 0], axes[k, 1], exponents[k, 0], exponents[k, 1], vertical[k]
        )
        lowest = min(lowest, out[k])
    return lowest


@numba.njit(cache=True, inline="always")
def gamma_parts(u, v, a, b, d, e):
    """The horizontal pieces of Gamma (eq. 1) from the offsets (u, v) [m] in a building's
    axes: u/a, v/b, (u/a)^(2d) and (v/b)^(2e), as :func:`level_gamma` computes them."""
    u_a, v_b = u / a, v / b
    return u_a, v_b, even_power(u_a, d), even_power(v_b, e)


@numba.njit(cache=True, inline="always")
def level_gammas_parts_into(x, y, vertical, g: Geometry, out, parts) -> float:
    """:func:`level_gammas_into`, with each building's :func:`gamma_parts` in the columns of
    ``parts`` (4, K), for :func:`gradient_of_parts`."""
    center, axes, exponents = g.center, g.axes, g.exponents
    lowest = math.inf
    for k in range(center.shape[0]):
        u, v = turned_offsets(x - center[k, 0], y - center[k, 1], g.cos_yaw[k], g.sin_yaw[k])
        u_a, v_b, power_u, power_v = gamma_parts(
            u, v, axes[k, 0], axes[k, 1], exponents[k, 0], exponents[k, 1]
        )
        parts[0, k] = u_a
        parts[1, k] = v_b
        parts[2, k] = power_u
        parts[3, k] = power_v
        out[k] = gamma_sum(power_u, power_v, vertical[k])
        lowest = min(lowest, out[k])
    return lowest


@numba.njit(cache=True, inline="always")
def gammas_into(x: float, y: float, z: float, g: Geometry, out: np.ndarray) -> float:
    """Gamma of every building at the point (x, y, z) [m], written to ``out[:K]``; returns
    the smallest."""
    vertical_terms_into(z, g, out)
    return level_gammas_into(x, y, out, g, out)  # each vertical term is read, then replaced


@numba.njit(cache=True)
def gradient_at(x: float, y: float, z: float, k: int, g: Geometry):
    """The gradient of Gamma (eq. 21's n_k) of building k at (x, y, z) [m^-1]."""
    center, axes, exponents = g.center, g.axes, g.exponents
    u, v = turned_offsets(x - center[k, 0], y - center[k, 1], g.cos_yaw[k], g.sin_yaw[k])
    return gradient_of(
        u,
        v,
        z - center[k, 2],
        axes[k, 0],
        axes[k, 1],
        axes[k, 2],
        exponents[k, 0],
        exponents[k, 1],
        exponents[k, 2],
        g.cos_yaw[k],
        g.sin_yaw[k],
    )


@numba.njit(cache=True)
def _gamma_kernel(points, g, out):
    for i in range(points.shape[0]):
        gammas_into(points[i, 0], points[i, 1], points[i, 2], g, out[i])


@numba.njit(cache=True)
def _gradient_kernel(points, g, out):
    for i in range(points.shape[0]):
        for k in range(g.center.shape[0]):
            out[i, k, 0], out[i, k, 1], out[i, k, 2] = gradient_at(
                points[i, 0], points[i, 1], points[i, 2], k, g
            )


def _flat_points(points: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
    points = np.asarray(points, dtype=float)
    if points.shape[-1] != 3:
        raise ValueError(f"points must have a last axis of length 3, got shape {points.shape}")
    return np.ascontiguousarray(points.reshape(-1, 3)), points.shape[:-1]


def gamma(points: np.ndarray, buildings: Sequence[Building] | BuildingArrays) -> np.ndarray:
    """Obstacle function Gamma of eq. 1 for every point and building.

    Parameters
    ----------
    points : array_like, shape (..., 3)
        Positions (x north, y east, z up) [m].
    buildings : sequence of Building or BuildingArrays
        K superquadrics.

    Returns
    -------
    numpy.ndarray, shape (..., K)
        Gamma [-]; > 1 outside, <= 1 inside or on the surface.
    """
    arrays = as_arrays(buildings)
    flat, lead = _flat_points(points)
    out = np.empty((flat.shape[0], len(arrays)))
    _gamma_kernel(flat, arrays.geometry, out)
    return out.reshape(*lead, len(arrays))


def gamma_gradient(
    points: np.ndarray, buildings: Sequence[Building] | BuildingArrays
) -> np.ndarray:
    """Gradient of Gamma (the normal n_k of eq. 21) for every point and building.

    Returns
    -------
    numpy.ndarray, shape (..., K, 3)
        (dGamma/dx, dGamma/dy, dGamma/dz) [m^-1].
    """
    arrays = as_arrays(buildings)
    flat, lead = _flat_points(points)
    out = np.empty((flat.shape[0], len(arrays), 3))
    _gradient_kernel(flat, arrays.geometry, out)
    return out.reshape(*lead, len(arrays), 3)


def footprint(points: np.ndarray, buildings: Sequence[Building] | BuildingArrays) -> np.ndarray:
    """The horizontal part of eq. 1, (u/a)^(2d) + (v/b)^(2e), shape (..., K).

    A value <= 1 puts the point over the building's footprint, the base of the side surface
    used by the shadow test (section 2.3.3).
    """
    arrays = as_arrays(buildings)
    flat, lead = _flat_points(points)
    # Points and centres on one level: the z term (0 / c)^(2f) drops out.
    level_points = flat.copy()
    level_points[:, 2] = 0.0
    level_centers = arrays.center.copy()
    level_centers[:, 2] = 0.0
    out = np.empty((flat.shape[0], len(arrays)))
    _gamma_kernel(level_points, arrays.geometry._replace(center=level_centers), out)
    return out.reshape(*lead, len(arrays))


def footprint_outline(building: Building, n: int = 96, height: float | None = None) -> np.ndarray:
    """Closed outline of a building's cross-section as (n + 1, 2) points (x, y) [m].

    With ``height`` given, the cross-section of Gamma = 1 at that height; else the footprint.
    Uses the superellipse parametrisation u = a |cos t|^(1/d) sgn(cos t) in the building's
    axes, turned by its yaw.
    """
    (x0, y0, z0), (a, b, c), (d, e, f) = building.center, building.axes, building.exponents
    scale = 1.0
    if height is not None:
        rest = 1.0 - abs((height - z0) / c) ** (2 * f)
        if rest <= 0:
            return np.zeros((0, 2))
        scale = rest
    t = np.linspace(0.0, 2 * np.pi, n + 1)
    cos_t, sin_t = np.cos(t), np.sin(t)
    u = a * scale ** (1 / (2 * d)) * np.sign(cos_t) * np.abs(cos_t) ** (1 / d)
    v = b * scale ** (1 / (2 * e)) * np.sign(sin_t) * np.abs(sin_t) ** (1 / e)
    north, east = turned_offsets(u, v, np.cos(building.yaw), -np.sin(building.yaw))
    outline = np.column_stack([x0 + north, y0 + east])
    # sin(2 pi) is -2e-16, not 0, and |.|^(1/e) magnifies it (to mm for e = 4): close exactly.
    outline[-1] = outline[0]
    return outline
