"""The log's scene channels as Foxglove messages, drawn as :mod:`~suav_sitl.record.scene`
describes the scene (the same palette and shapes as the rerun view).

- ``/scene/buildings``: :func:`buildings_update`, the buildings' superquadric meshes and,
  for an imported city, its real footprints as prisms (``footprints/obstacles`` and
  ``footprints/context``).
- ``/scene/shadows``: :func:`shadows_update`, the shadow regions at flight height and an
  arrow toward the sun.
- ``/plan/path`` and ``/plan/scene``: :func:`planned_path` (every field of the flight
  record) and :func:`planned_path_update` (the path as a line, coloured by shadow).

All times are log times: the departure in UTC plus t, in ns since the Unix epoch.
"""

from __future__ import annotations

import json
import math

import numpy as np
from foxglove_schemas_protobuf.ArrowPrimitive_pb2 import ArrowPrimitive
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.KeyValuePair_pb2 import KeyValuePair
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TriangleListPrimitive_pb2 import TriangleListPrimitive

from suav_sitl.flight_record import FIELDS
from suav_sitl.record import scene, schemas
from suav_sitl.record.scene import PALETTE, SCENE
from suav_sitl.scenario import Scenario
from suav_sitl.solar import SunPosition


def color(rgba: scene.RGBA) -> Color:
    """A palette colour as ``foxglove.Color`` (floats in [0, 1])."""
    r, g, b, a = scene.unit_rgba(rgba)
    return Color(r=r, g=g, b=b, a=a)


def _points(vertices: np.ndarray) -> list[Point3]:
    return [Point3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in vertices]


def buildings_update(scenario: Scenario, t_ns: int) -> SceneUpdate:
    """The scenario's buildings as superquadric meshes, with their shape as metadata, and its
    footprints (if any) as prisms, an entity for the obstacles and one for the context."""
    update = SceneUpdate()
    for mesh in scene.building_meshes(scenario):
        building = mesh.building
        entity = update.entities.add(id=f"building/{building.name}", frame_id=scene.FRAME_ID)
        entity.timestamp.FromNanoseconds(t_ns)
        entity.frame_locked = True
        for key, value in (
            ("name", building.name),
            ("kind", building.kind),
            ("center", json.dumps(list(building.center))),
            ("axes", json.dumps(list(building.axes))),
            ("exponents", json.dumps(list(building.exponents))),
            ("yaw", repr(building.yaw)),
            ("top", repr(building.top)),
        ):
            entity.metadata.append(KeyValuePair(key=key, value=value))
        entity.triangles.append(_triangles(mesh))
    for mesh in scene.footprint_meshes(scenario):
        kind = "obstacles" if mesh.obstacle else "context"
        entity = update.entities.add(id=f"footprints/{kind}", frame_id=scene.FRAME_ID)
        entity.timestamp.FromNanoseconds(t_ns)
        entity.frame_locked = True
        entity.metadata.append(KeyValuePair(key="names", value=json.dumps(list(mesh.names))))
        entity.triangles.append(_triangles(mesh))
    return update


def _triangles(mesh: scene.BuildingMesh | scene.FootprintMesh) -> TriangleListPrimitive:
    triangles = TriangleListPrimitive(color=color(mesh.color))
    triangles.points.extend(_points(mesh.vertices))
    triangles.indices.extend(mesh.triangles.ravel().tolist())
    return triangles


def shadows_update(scenario: Scenario, sun: SunPosition, t_ns: int) -> SceneUpdate:
    """Each building's shadow region at flight height (an entity per building, empty when
    it casts none there), and the arrow toward the sun above the goal while it is up."""
    update = SceneUpdate()
    for building, polygon in scene.shadow_regions(scenario, sun):
        entity = update.entities.add(id=f"shadow/{building.name}", frame_id=scene.FRAME_ID)
        entity.timestamp.FromNanoseconds(t_ns)
        if len(polygon) == 0:
            continue
        ring = polygon[:-1]
        fill = TriangleListPrimitive(color=color(PALETTE.shadow_fill))
        fill.points.extend(_points(ring))
        fill.indices.extend(int(i) for i in scene.fan_triangles(len(ring)).ravel())
        entity.triangles.append(fill)
        outline = LinePrimitive(
            type=LinePrimitive.LINE_LOOP,
            thickness=1.5,
            scale_invariant=True,
            color=color(PALETTE.shadow_edge),
        )
        outline.points.extend(_points(ring))
        entity.lines.append(outline)
    north, east, up = np.asarray(sun.direction, dtype=float).reshape(3)
    if up > 0:
        entity = update.entities.add(id="sun", frame_id=scene.FRAME_ID)
        entity.timestamp.FromNanoseconds(t_ns)
        entity.arrows.append(_sun_arrow(scenario, east, north, up))
    return update


def restamp(update: SceneUpdate, t_ns: int) -> SceneUpdate:
    """``update`` with every entity stamped ``t_ns`` [ns], as :func:`shadows_update` stamps
    them (so a scene drawn before it was due can be written at its time)."""
    for entity in update.entities:
        entity.timestamp.FromNanoseconds(t_ns)
    return update


def _sun_arrow(scenario: Scenario, east: float, north: float, up: float) -> ArrowPrimitive:
    """An arrow along the sun direction (``enu``), from the goal at flight height."""
    length = SCENE.sun_arrow_length
    arrow = ArrowPrimitive(
        shaft_length=length,
        shaft_diameter=4.0,
        head_length=0.25 * length,
        head_diameter=12.0,
        color=color(PALETTE.sun),
    )
    goal = scenario.flight.goal_point
    arrow.pose.position.x, arrow.pose.position.y = float(goal[1]), float(goal[0])
    arrow.pose.position.z = float(scenario.flight.height)
    # The arrow points along its x axis: yaw it to the sun's azimuth, pitch it up.
    yaw = math.atan2(north, east)
    pitch = -math.asin(max(-1.0, min(1.0, up)))
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    q = arrow.pose.orientation
    q.x, q.y, q.z, q.w = -sy * sp, cy * sp, sy * cp, cy * cp
    return arrow


def planned_path(plan, t_ns: int):
    """``suav_sitl.PlannedPath``: every field of the plan's flight record, one array each."""
    path = schemas.PlannedPath(
        method=str(plan.method), objective=str(plan.objective), feasible=bool(plan.feasible)
    )
    path.timestamp.FromNanoseconds(t_ns)
    for field in FIELDS:
        values = np.asarray(plan.samples[field.name], dtype=field.dtype).tolist()
        getattr(path, schemas.planned_path_field(field.name)).extend(values)
    return path


def planned_path_update(samples, t_ns: int) -> SceneUpdate:
    """The planned path as one line strip, each point coloured sunlit or shaded."""
    line = LinePrimitive(type=LinePrimitive.LINE_STRIP, thickness=2.0, scale_invariant=True)
    line.points.extend(_points(scene.local_to_enu(samples["x"], samples["y"], samples["z"])))
    line.colors.extend(
        color(PALETTE.plan_shadow if s else PALETTE.plan_sunlit)
        for s in np.asarray(samples["shadow"])
    )
    update = SceneUpdate()
    entity = update.entities.add(id="planned_path", frame_id=scene.FRAME_ID)
    entity.timestamp.FromNanoseconds(t_ns)
    entity.lines.append(line)
    return update
