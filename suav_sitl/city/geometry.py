"""Plane geometry of building footprints in the local frame (x north, y east) [m].

Rings are (N, 2) arrays without the repeated last point. A footprint is an outer ring and
zero or more holes (courtyards). Everything here is small and exact: shoelace areas, the
convex hull (Andrew's monotone chain), the minimum-area bounding rectangle (one of the hull's
edges is a side of it: Freeman and Shapira 1975), half-plane clipping (Sutherland-Hodgman)
and a proper-crossing test for self-intersection.

References
----------
- Freeman, H. and Shapira, R. (1975), "Determining the minimum-area encasing rectangle for an
  arbitrary closed curve", *Communications of the ACM* 18(7), 409-413.
- Sutherland, I. E. and Hodgman, G. W. (1974), "Reentrant polygon clipping", *Communications
  of the ACM* 17(1), 32-42.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def ring_area(ring: np.ndarray) -> float:
    """Signed shoelace area [m^2] of a ring, positive counter-clockwise in (x, y)."""
    if len(ring) < 3:
        return 0.0
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_area(outer: np.ndarray, holes: tuple[np.ndarray, ...] = ()) -> float:
    """Area [m^2] of an outer ring less its holes."""
    return abs(ring_area(outer)) - sum(abs(ring_area(h)) for h in holes)


def drop_repeats(ring: np.ndarray, tolerance: float = 1e-3) -> np.ndarray:
    """The ring without consecutive points closer than ``tolerance`` [m] (nor a closing
    point equal to the first)."""
    keep = [ring[0]]
    for point in ring[1:]:
        if np.hypot(*(point - keep[-1])) > tolerance:
            keep.append(point)
    while len(keep) > 1 and np.hypot(*(keep[-1] - keep[0])) <= tolerance:
        keep.pop()
    return np.array(keep)


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
        b[..., 0] - o[..., 0]
    )


def crossing_edges(rings: list[np.ndarray], block: int = 256) -> tuple[int, int] | None:
    """Indices (into the edges of all rings, in order) of two edges that cross properly, or
    None. Edges that share an end (neighbours in a ring) never count; touching is allowed.
    Edges are compared ``block`` rows at a time, so memory stays small for long rings."""
    starts = np.concatenate(rings)
    ends = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    scale = max(float(np.ptp(starts, axis=0).max()), 1.0)
    eps = 1e-9 * scale * scale
    r, s = starts[None, :, :], ends[None, :, :]
    for first in range(0, len(starts), block):
        p, q = starts[first : first + block, None, :], ends[first : first + block, None, :]
        d1, d2 = _cross(p, q, r), _cross(p, q, s)
        d3, d4 = _cross(r, s, p), _cross(r, s, q)
        proper = (d1 * d2 < 0) & (d3 * d4 < 0)
        proper &= (np.abs(d1) > eps) & (np.abs(d2) > eps) & (np.abs(d3) > eps) & (np.abs(d4) > eps)
        hits = np.argwhere(np.triu(proper, first + 1))
        if len(hits):
            return first + int(hits[0, 0]), int(hits[0, 1])
    return None


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of (N, 2) points."""
    pts = np.unique(points, axis=0)
    if len(pts) < 3:
        return pts

    def half(sequence):
        chain: list[np.ndarray] = []
        for p in sequence:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
        return chain[:-1]

    return np.array(half(pts) + half(pts[::-1]))


@dataclass(frozen=True)
class Rectangle:
    """A rotated rectangle: centre (x, y) [m], unit axes (N, E components) and half sides
    [m]. ``axis_u`` runs along the longer side."""

    center: np.ndarray
    axis_u: np.ndarray
    axis_v: np.ndarray
    half_u: float
    half_v: float

    @property
    def yaw(self) -> float:
        """Heading of ``axis_u`` clockwise from north [rad], in [-pi/2, pi/2) (an axis and
        its reverse are one)."""
        return float((np.arctan2(self.axis_u[1], self.axis_u[0]) + np.pi / 2) % np.pi - np.pi / 2)

    def frame(self, points: np.ndarray) -> np.ndarray:
        """(u, v) coordinates [m] of points in the rectangle's frame."""
        d = points - self.center
        return np.stack([d @ self.axis_u, d @ self.axis_v], axis=-1)


def min_area_rectangle(points: np.ndarray) -> Rectangle:
    """The minimum-area rectangle enclosing the points, one of whose sides lies along an edge
    of their convex hull [Freeman and Shapira 1975]."""
    hull = convex_hull(points)
    edges = np.roll(hull, -1, axis=0) - hull
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    edges, lengths = edges[lengths > 0], lengths[lengths > 0]
    if len(edges) == 0:
        edges, lengths = np.array([[1.0, 0.0]]), np.array([1.0])
    u = edges / lengths[:, None]
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    pu, pv = hull @ u.T, hull @ v.T  # (hull points, candidate directions)
    areas = np.ptp(pu, axis=0) * np.ptp(pv, axis=0)
    k = int(np.argmin(areas))
    mid_u = 0.5 * (pu[:, k].max() + pu[:, k].min())
    mid_v = 0.5 * (pv[:, k].max() + pv[:, k].min())
    axis_u, axis_v = u[k], v[k]
    half_u, half_v = 0.5 * np.ptp(pu[:, k]), 0.5 * np.ptp(pv[:, k])
    if half_v > half_u:
        axis_u, axis_v, half_u, half_v = v[k], -u[k], half_v, half_u
    return Rectangle(mid_u * u[k] + mid_v * v[k], axis_u, axis_v, float(half_u), float(half_v))


def clip_ring(ring: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """The ring clipped to the half-plane ``points @ normal <= offset`` (Sutherland-Hodgman).

    For a non-convex ring the result can hold zero-width bridges along the cut; its shoelace
    area is still the area of the clipped region, and its points include every vertex of
    that region."""
    if len(ring) == 0:
        return ring
    side = ring @ normal - offset
    out: list[np.ndarray] = []
    for i in range(len(ring)):
        j = (i + 1) % len(ring)
        if side[i] <= 0:
            out.append(ring[i])
        if (side[i] < 0 < side[j]) or (side[j] < 0 < side[i]):
            t = side[i] / (side[i] - side[j])
            out.append(ring[i] + t * (ring[j] - ring[i]))
    return np.array(out).reshape(-1, 2)


def points_in_ring(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Whether each (x, y) point lies inside the ring (even-odd ray casting); (N,) bool."""
    x, y = points[:, 0][:, None], points[:, 1][:, None]
    x1, y1 = ring[:, 0][None, :], ring[:, 1][None, :]
    x2, y2 = np.roll(ring[:, 0], -1)[None, :], np.roll(ring[:, 1], -1)[None, :]
    straddles = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    # A crossing lies on its edge: rounding must not put it past the edge's end, where a
    # point beside the vertex, one ulp off in y, would be counted inside.
    x_cross = np.clip(x_cross, np.minimum(x1, x2), np.maximum(x1, x2))
    return np.count_nonzero(straddles & (x < x_cross), axis=1) % 2 == 1


def points_in_polygon(
    points: np.ndarray, outer: np.ndarray, holes: tuple[np.ndarray, ...] = ()
) -> np.ndarray:
    """Whether each (x, y) point lies in the outer ring and in none of the holes."""
    inside = points_in_ring(points, outer)
    for hole in holes:
        inside &= ~points_in_ring(points, hole)
    return inside
