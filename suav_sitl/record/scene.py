"""Geometry for the log and its replay: frames, attitude quaternions, building meshes, shadows.

The project's local frame is x north, y east, z up, which is left-handed. Foxglove and rerun
expect right-handed frames, so everything 3-D in the log and in the rerun view is in the
frame ``enu``: x east, y north, z up, with its origin at the local origin (0, 0, 0), which
sits at the scenario's site (latitude, longitude) on the ground. The aircraft's body frame
is FLU (x forward, y left, z up): its yaw in ``enu`` is pi/2 - heading, and its roll is the
bank (right wing down positive), pitch 0.

The scene is described once, here, for both the log's scene channels (Foxglove
``SceneUpdate`` messages) and the rerun view: what is drawn (:data:`SCENE`: mesh
resolutions, when the shadows are redrawn, the sun arrow, the aircraft's drawing scale) and
in which colours (:data:`PALETTE`). Buildings are drawn as the superquadrics the planner
avoids (:func:`superquadric_mesh`, turned by their yaw); an imported city's real footprints
are drawn beside them as prisms (:func:`footprint_meshes`), the low context ones lighter.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from suav_sitl.buildings import gamma_gradient, turned_offsets
from suav_sitl.city.geometry import ring_area
from suav_sitl.scenario import Building, Footprint, Scenario
from suav_sitl.sun import SunPosition

FRAME_ID = "enu"

RGBA = tuple[int, int, int, int]


@dataclass(frozen=True)
class Palette:
    """The scene's colours, 8-bit RGBA; :func:`unit_rgba` gives Foxglove's 0-1 floats."""

    tall_building: RGBA = (150, 156, 170, 255)  # reaches above the flight height
    low_building: RGBA = (190, 196, 205, 255)
    footprint: RGBA = (120, 104, 92, 140)  # a real outline the superquadrics were fitted to
    context_footprint: RGBA = (222, 216, 204, 200)  # a low real building, scene context only
    shadow_fill: RGBA = (40, 60, 140, 150)  # a building's shadow region at flight height
    shadow_edge: RGBA = (70, 110, 255, 255)
    plan_sunlit: RGBA = (255, 200, 120, 255)  # the planned path
    plan_shadow: RGBA = (140, 170, 255, 255)
    flight_sunlit: RGBA = (255, 120, 0, 255)  # the flown path
    flight_shadow: RGBA = (30, 70, 255, 255)
    sun: RGBA = (255, 215, 0, 255)  # the arrow toward the sun
    sun_blocked: RGBA = (120, 120, 120, 255)  # ... when a building is in its way
    wind: RGBA = (90, 230, 200, 255)  # the arrow of the wind at the aircraft
    aircraft: RGBA = (235, 60, 60, 255)
    start: RGBA = (60, 200, 80, 255)
    goal: RGBA = (220, 60, 200, 255)

    def building(self, building: Building, flight_height: float) -> RGBA:
        """Tall buildings (above the flight height, which they can shade) are darker."""
        return self.tall_building if building.top > flight_height else self.low_building

    def footprint_color(self, obstacle: bool) -> RGBA:
        """Real outlines: obstacles (covered by superquadrics) and context (not)."""
        return self.footprint if obstacle else self.context_footprint


@dataclass(frozen=True)
class SceneStyle:
    """What the scene draws, and how finely."""

    building_mesh: tuple[int, int] = (48, 16)  # superquadric_mesh's (n_around, n_up)
    shadow_points: int = 48  # points of a shadow outline
    shadow_update: float = math.radians(0.5)  # redraw the shadows once the sun moved this far
    sun_arrow_length: float = 120.0  # [m]
    wind_arrow_scale: float = 10.0  # [m of arrow per m/s]: 5 m/s is 50 m over a 750 m scene
    aircraft_scale: float = 20.0  # a 3.2 m span is invisible over a kilometre of city
    aircraft_span: float = 3.2  # [m]


PALETTE = Palette()
SCENE = SceneStyle()


def unit_rgba(color: RGBA) -> tuple[float, float, float, float]:
    """8-bit RGBA to floats in [0, 1]."""
    return tuple(c / 255.0 for c in color)


@dataclass(frozen=True)
class BuildingMesh:
    """A building's surface in ``enu``: see :func:`superquadric_mesh`."""

    building: Building
    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    color: RGBA


def building_meshes(scenario: Scenario) -> list[BuildingMesh]:
    """The scenario's buildings as drawn, in the palette's colours."""
    n_around, n_up = SCENE.building_mesh
    meshes = []
    for building in scenario.buildings:
        vertices, triangles, normals = superquadric_mesh(building, n_around, n_up)
        color = PALETTE.building(building, scenario.flight.height)
        meshes.append(BuildingMesh(building, vertices, triangles, normals, color))
    return meshes


@dataclass(frozen=True)
class FootprintMesh:
    """Real building outlines (``Scenario.footprints``) of one kind as one mesh in ``enu``:
    the obstacles or the context buildings, each extruded from the ground to its height."""

    obstacle: bool
    names: tuple[str, ...]
    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    color: RGBA


def footprint_meshes(scenario: Scenario) -> list[FootprintMesh]:
    """The scenario's footprints as prisms, one mesh for the obstacles and one for the
    context buildings (either left out when there are none; both when no footprints)."""
    meshes = []
    for obstacle in (True, False):
        chosen = [f for f in scenario.footprints if f.obstacle == obstacle]
        if not chosen:
            continue
        parts = [prism_mesh(f) for f in chosen]
        offsets = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
        meshes.append(
            FootprintMesh(
                obstacle,
                tuple(f.name for f in chosen),
                np.vstack([p[0] for p in parts]),
                np.vstack([p[1] + o for p, o in zip(parts, offsets, strict=True)]).astype(
                    np.uint32
                ),
                np.vstack([p[2] for p in parts]),
                PALETTE.footprint_color(obstacle),
            )
        )
    return meshes


def shadow_regions(scenario: Scenario, sun: SunPosition) -> Iterator[tuple[Building, np.ndarray]]:
    """Each building and its shadow outline at flight height (empty (0, 3) when none)."""
    for building in scenario.buildings:
        yield building, shadow_polygon(building, sun, scenario.flight.height, SCENE.shadow_points)


def shadow_redraws(
    elevation: np.ndarray, azimuth: np.ndarray, step: float | None = None
) -> list[int]:
    """The steps at which the shadows are redrawn: the first, then each one where the sun
    has moved ``step`` [rad] (default :attr:`SceneStyle.shadow_update`) in elevation or
    azimuth since the last."""
    suns = zip(np.asarray(elevation).tolist(), np.asarray(azimuth).tolist(), strict=True)
    steps, last = [], None
    for k, sun in enumerate(suns):
        if last is None or sun_moved(last, sun, step):
            steps.append(k)
            last = sun
    return steps


def sun_moved(
    last: tuple[float, float], sun: tuple[float, float], step: float | None = None
) -> bool:
    """Whether the sun (elevation, azimuth) [rad] has moved ``step`` [rad] (default
    :attr:`SceneStyle.shadow_update`) since ``last``, enough to redraw the shadows."""
    step = SCENE.shadow_update if step is None else step
    return abs(sun[0] - last[0]) >= step or abs(sun[1] - last[1]) >= step


def path_colors(shadow, sunlit: RGBA, shaded: RGBA) -> np.ndarray:
    """(N, 4) uint8 colours of a path's points, by their shadow flags."""
    flags = np.asarray(shadow, dtype=bool)[:, None]
    return np.where(flags, np.array(shaded), np.array(sunlit)).astype(np.uint8)


def local_to_enu(x, y, z) -> np.ndarray:
    """Local (north, east, up) [m] to ``enu`` (east, north, up), stacked on a last axis of 3."""
    return np.stack(np.broadcast_arrays(np.asarray(y, float), np.asarray(x, float), z), -1)


def wind_arrows(samples) -> np.ndarray | None:
    """The wind arrow of each step in ``enu`` [m], :attr:`SceneStyle.wind_arrow_scale` m per
    m/s of the logged wind (north, east, up); None in still air (no arrow to draw)."""
    north, east, up = (
        np.asarray(samples[f"wind_{c}"], dtype=float) for c in ("north", "east", "up")
    )
    if not (np.any(north) or np.any(east) or np.any(up)):
        return None
    return SCENE.wind_arrow_scale * local_to_enu(north, east, up)


def enu_to_local(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``enu`` points (..., 3) back to local (x north, y east, z up)."""
    points = np.asarray(points, dtype=float)
    return points[..., 1], points[..., 0], points[..., 2]


def attitude_quaternion(heading, bank) -> np.ndarray:
    """Body (FLU) to ``enu`` rotation as quaternions (x, y, z, w), shape (..., 4).

    Yaw pi/2 - heading about up, then roll ``bank`` about the forward axis (pitch 0).
    """
    half_yaw = 0.5 * (np.pi / 2 - np.asarray(heading, dtype=float))
    half_roll = 0.5 * np.asarray(bank, dtype=float)
    cy, sy, cr, sr = np.cos(half_yaw), np.sin(half_yaw), np.cos(half_roll), np.sin(half_roll)
    return np.stack(np.broadcast_arrays(cy * sr, sy * sr, sy * cr, cy * cr), -1)


def heading_and_bank(quaternion: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`attitude_quaternion`: heading wrapped to (-pi, pi], and bank [rad]."""
    q = np.asarray(quaternion, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    heading = np.mod(np.pi / 2 - yaw + np.pi, 2 * np.pi) - np.pi
    return heading, roll


def superquadric_surface(
    building: Building, lat: np.ndarray, lon: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Points of a building's surface Gamma = 1 (eq. 1) and its unit outward normals, local.

    Uses the superellipsoid parametrisation, which lies exactly on Gamma = 1, in the
    building's axes: u = |cos t|^(1/d) sgn(cos p)|cos p|^(1/d),
    v = |cos t|^(1/e) sgn(sin p)|sin p|^(1/e), w = sgn(sin t)|sin t|^(1/f), for latitudes
    ``lat`` t and longitudes ``lon`` p [rad] (broadcast together). The offsets (a u, b v) are
    turned by the building's yaw to north and east; the normals are the gradient of Gamma.

    Returns points and normals, each of shape (..., 3) in the local frame (x north, y east,
    z up) [m].
    """
    (x0, y0, z0), (a, b, c), (d, e, f) = building.center, building.axes, building.exponents
    lat, lon = np.broadcast_arrays(np.asarray(lat, float), np.asarray(lon, float))
    cos_t, sin_t = np.abs(np.cos(lat)), np.sin(lat)

    def signed_root(value, exponent):
        return np.sign(value) * np.abs(value) ** (1.0 / exponent)

    u = cos_t ** (1 / d) * signed_root(np.cos(lon), d)
    v = cos_t ** (1 / e) * signed_root(np.sin(lon), e)
    w = signed_root(sin_t, f)
    # At the poles the longitude is meaningless: there u = v = 0 exactly.
    pole = np.abs(np.abs(lat) - np.pi / 2) < 1e-12
    u, v, w = np.where(pole, 0.0, u), np.where(pole, 0.0, v), np.where(pole, np.sign(lat), w)
    # Back from the building's axes to north and east (the turn by -yaw), then the normals
    # are the gradient of Gamma there.
    north, east = turned_offsets(a * u, b * v, math.cos(building.yaw), -math.sin(building.yaw))
    points = np.stack([x0 + north, y0 + east, z0 + c * w], -1)
    normals = gamma_gradient(points, [building])[..., 0, :]
    return points, normals / np.linalg.norm(normals, axis=-1, keepdims=True)


def superquadric_mesh(
    building: Building, n_around: int = 64, n_up: int = 24
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Surface Gamma = 1 of a building (eq. 1), turned by its yaw, as a closed triangle mesh
    in ``enu`` (see :func:`superquadric_surface`).

    Returns
    -------
    vertices : (N, 3) [m], triangles : (M, 3) vertex indices (counter-clockwise seen from
    outside), normals : (N, 3) unit outward normals (the gradient of Gamma).
    """
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_up + 1)[1:-1]
    lon = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    grid_lat = np.concatenate([[-np.pi / 2], np.repeat(lat, n_around), [np.pi / 2]])
    grid_lon = np.concatenate([[0.0], np.tile(lon, len(lat)), [0.0]])
    local, gradient = superquadric_surface(building, grid_lat, grid_lon)
    vertices = local_to_enu(local[:, 0], local[:, 1], local[:, 2])
    normals = local_to_enu(gradient[:, 0], gradient[:, 1], gradient[:, 2])

    rings, bottom, top = len(lat), 0, 1 + len(lat) * n_around

    def index(ring, k):
        return 1 + ring * n_around + np.mod(k, n_around)

    k = np.arange(n_around)
    faces = [np.column_stack([np.full(n_around, bottom), index(0, k + 1), index(0, k)])]
    for ring in range(rings - 1):
        lower, upper = index(ring, k), index(ring + 1, k)
        lower_next, upper_next = index(ring, k + 1), index(ring + 1, k + 1)
        faces.append(np.column_stack([lower, lower_next, upper_next]))
        faces.append(np.column_stack([lower, upper_next, upper]))
    faces.append(
        np.column_stack([np.full(n_around, top), index(rings - 1, k), index(rings - 1, k + 1)])
    )
    triangles = np.vstack(faces).astype(np.uint32)
    # The local frame is left-handed, so the winding is fixed here, in enu, by the normals.
    first = triangles[len(triangles) // 2]
    face_normal = np.cross(
        vertices[first[1]] - vertices[first[0]], vertices[first[2]] - vertices[first[0]]
    )
    if np.dot(face_normal, normals[first].sum(axis=0)) < 0:
        triangles = triangles[:, ::-1].copy()
    return vertices, triangles, normals


def shadow_polygon(building: Building, sun: SunPosition, height: float, n: int = 96) -> np.ndarray:
    """Closed outline (m, 3) in ``enu`` of a building's shadow on the plane z = ``height``.

    Empty (0, 3) when the building does not shade that height (see ``shadow.shadow_outline``).
    """
    from suav_sitl.shadow import shadow_outline

    outline = shadow_outline(building, sun, height, n)
    if len(outline) == 0:
        return np.zeros((0, 3))
    return local_to_enu(outline[:, 0], outline[:, 1], np.full(len(outline), float(height)))


def fan_triangles(n_vertices: int) -> np.ndarray:
    """Triangle fan over a convex polygon of ``n_vertices`` (not repeating the first)."""
    k = np.arange(1, n_vertices - 1)
    return np.column_stack([np.zeros_like(k), k, k + 1]).astype(np.uint32)


def runs(flags: Sequence[bool]) -> list[tuple[int, int, bool]]:
    """Maximal runs of equal flags as (start, stop, value), stop exclusive."""
    flags = np.asarray(flags, dtype=bool)
    if len(flags) == 0:
        return []
    edges = np.flatnonzero(np.diff(flags.astype(np.int8))) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [len(flags)]])
    return [(int(s), int(e), bool(flags[s])) for s, e in zip(starts, stops, strict=True)]


def aircraft_mesh(span: float) -> tuple[np.ndarray, np.ndarray]:
    """A flat arrow-like glider in its body frame (FLU), wingspan ``span`` [m].

    Returns vertices (N, 3) and triangles (M, 3). Drawn double-sided by the viewer.
    """
    s = span / 2
    vertices = np.array(
        [
            [0.45 * s, 0.0, 0.0],  # nose
            [-0.9 * s, 0.0, 0.0],  # tail
            [0.05 * s, s, 0.0],  # left tip leading edge
            [-0.15 * s, s, 0.0],  # left tip trailing edge
            [0.05 * s, -s, 0.0],  # right tip
            [-0.15 * s, -s, 0.0],
            [0.15 * s, 0.0, 0.0],  # wing root leading edge
            [-0.25 * s, 0.0, 0.0],  # wing root trailing edge
            [-0.75 * s, 0.3 * s, 0.0],  # tailplane
            [-0.75 * s, -0.3 * s, 0.0],
            [-0.9 * s, 0.0, 0.25 * s],  # fin top
        ]
    )
    triangles = np.array(
        [
            [0, 7, 1],  # fuselage strip (seen as a thin triangle)
            [6, 2, 3],
            [6, 3, 7],
            [6, 5, 4],
            [6, 7, 5],
            [1, 8, 7],
            [1, 7, 9],
            [1, 10, 7],
        ],
        dtype=np.uint32,
    )
    return vertices, triangles


def prism_mesh(footprint: Footprint) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A footprint's outline extruded from the ground to its height, with a flat roof, in
    ``enu``; flat shaded (each wall and the roof has its own vertices).

    The courtyards (``holes``) are not cut out: the roof covers them. Returns vertices (N, 3)
    [m], triangles (M, 3) counter-clockwise seen from outside, and unit normals (N, 3).
    """
    ring = local_to_enu(*np.asarray(footprint.polygon, dtype=float).T, 0.0)
    if ring_area(ring) < 0:  # counter-clockwise seen from above, in enu
        ring = ring[::-1]
    n, height = len(ring), float(footprint.height)
    bottom, after = ring, np.roll(ring, -1, axis=0)
    lift = np.array([0.0, 0.0, height])
    # Wall i: bottom i, bottom i+1, top i+1, top i.
    walls = np.stack([bottom, after, after + lift, bottom + lift], axis=1).reshape(-1, 3)
    edge = after - bottom
    outward = np.column_stack([edge[:, 1], -edge[:, 0], np.zeros(n)])
    outward /= np.maximum(np.linalg.norm(outward, axis=1, keepdims=True), 1e-12)
    corner = 4 * np.arange(n)[:, None]
    wall_faces = np.vstack([corner + [0, 1, 2], corner + [0, 2, 3]])
    vertices = np.vstack([walls, ring + lift])
    triangles = np.vstack([wall_faces, 4 * n + polygon_triangles(ring[:, :2])])
    normals = np.vstack([np.repeat(outward, 4, axis=0), np.tile([0.0, 0.0, 1.0], (n, 1))])
    return vertices, triangles.astype(np.uint32), normals


def polygon_triangles(ring: np.ndarray) -> np.ndarray:
    """Triangles (n - 2, 3) covering a simple counter-clockwise polygon (n, 2), by ear
    clipping: a corner is cut off when it is convex and no other corner lies in its
    triangle. Convex polygons (most buildings) are fanned at once. Indices into ``ring``."""
    ring = np.asarray(ring, dtype=float)
    left = list(range(len(ring)))
    if np.all(_turns(ring) >= 0):
        return fan_triangles(len(ring))
    triangles = []
    while len(left) > 3:
        points = ring[left]
        turns = _turns(points)
        ears = (i for i in range(len(left)) if turns[i] > 0 and not _holds_others(points, i))
        i = next(ears, int(np.argmax(turns)))  # none in a degenerate ring: the most convex
        triangles.append((left[i - 1], left[i], left[(i + 1) % len(left)]))
        del left[i]
    triangles.append(tuple(left))
    return np.array(triangles, dtype=np.uint32)


def _turns(points: np.ndarray) -> np.ndarray:
    """Cross product at each corner of a ring: positive where it turns left (convex)."""
    before, after = np.roll(points, 1, axis=0), np.roll(points, -1, axis=0)
    a, b = points - before, after - points
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def _holds_others(points: np.ndarray, i: int) -> bool:
    """Whether any other corner lies in (or on) the triangle of corner ``i``."""
    m = len(points)
    a, b, c = points[i - 1], points[i], points[(i + 1) % m]
    others = np.delete(points, [(i - 1) % m, i, (i + 1) % m], axis=0)

    def side(p, q):
        return (q[0] - p[0]) * (others[:, 1] - p[1]) - (q[1] - p[1]) * (others[:, 0] - p[0])

    inside = (side(a, b) >= 0) & (side(b, c) >= 0) & (side(c, a) >= 0)
    return bool(np.any(inside))
