"""The recorder's hot path: a batch of queued steps and MAVLink frames to MCAP records.

``FlightRecorder.record_step`` and ``record_mavlink`` queue their arguments (see
:data:`STEP`); at each drain the recorder hands the queued steps to
:meth:`StepEncoder.encode_steps` and the frames to :meth:`StepEncoder.encode_frames`, which
lay each out as a row of :mod:`suav_sitl.record.layout` (eight messages per step, one per
frame) and return the batch's MCAP message records, written in one compiled pass, with the
times at which the shadow scene is to be redrawn. The geodetic fixes of all the batch's
steps come from one vectorised :meth:`~suav_sitl.geodesy.LocalFrame.to_geodetic` call."""

from __future__ import annotations

import math
import struct
from operator import itemgetter

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform

from suav_sitl.flight_record import FIELDS, TOPIC_ENERGY, TOPIC_SUN, WIND_NAMES
from suav_sitl.geodesy import LocalFrame
from suav_sitl.record import scene, schemas, wire
from suav_sitl.record.layout import Encoded, Layout, Timestamp, encode_rows, string_table
from suav_sitl.scenario import Scenario
from suav_sitl.solar import SunPosition
from suav_sitl.wind import from_direction

#: The kinds of queue entries: (STEP, record, bank_command, bank_limit, latitude,
#: longitude, altitude) and (FRAME, t, data, direction, name, msg_id, system_id,
#: component_id), with the arguments of ``record_step`` and ``record_mavlink``.
STEP, FRAME = object(), object()


def _record_names(topic: str, message: str) -> tuple[str, ...]:
    """The flight record fields that a per-step message carries, in the message's order."""
    by_log = {f.log: f.name for f in FIELDS if f.log is not None}
    return tuple(by_log[(topic, name)] for name, _, _ in schemas.MESSAGES[message])


#: A record's values for ``wire.energy`` and ``wire.sun``, in their messages' order.
_energy_values = itemgetter(*_record_names(TOPIC_ENERGY, "Energy"))
_sun_values = itemgetter(*_record_names(TOPIC_SUN, "Sun"))
#: A record's wind fields, in ``wire.wind``'s order.
_wind_values = itemgetter(*WIND_NAMES)


def wind_message_values(record) -> tuple[float, ...]:
    """``suav_sitl.Wind``'s values of a record: the six wind fields, then the horizontal
    speed [m/s] and the direction the wind blows from, clockwise from north [rad] (0 in
    still air)."""
    values = tuple(map(float, _wind_values(record)))
    north, east = values[0], values[1]
    speed = math.hypot(north, east)
    return (*values, speed, from_direction(north, east))


#: The aircraft's body frame, child of ``enu`` on ``/tf``: x forward, y out of the left
#: wing, z up (the FLU body axes that Foxglove and ROS draw), at the aircraft's position.
BODY_FRAME_ID = "aircraft"

_T = FrameTransform.DESCRIPTOR
_FIXED64, _LENGTH = 1, 2


def _tag(message, name: str, wire_type: int) -> int:
    return (message.fields_by_name[name].number << 3) | wire_type


_TRANSFORM_STRUCT = struct.Struct("<BB" + "Bd" * 3 + "BB" + "Bd" * 4)
_TRANSFORM_HEAD = (
    (_tag(_T, "translation", _LENGTH), 27),
    (_tag(_T, "rotation", _LENGTH), 36),
)
_VECTOR_TAGS = tuple(
    _tag(_T.fields_by_name["translation"].message_type, c, _FIXED64) for c in "xyz"
)
_QUATERNION_TAGS = tuple(
    _tag(_T.fields_by_name["rotation"].message_type, c, _FIXED64) for c in "xyzw"
)
_TRANSFORM_FRAMES = wire.length_field(
    _tag(_T, "parent_frame_id", _LENGTH), scene.FRAME_ID.encode()
) + wire.length_field(_tag(_T, "child_frame_id", _LENGTH), BODY_FRAME_ID.encode())
_TRANSFORM_TS = _tag(_T, "timestamp", _LENGTH)


def frame_transform(ts: bytes, x, y, z, qx, qy, qz, qw) -> bytes:
    """``foxglove.FrameTransform`` from ``enu`` to :data:`BODY_FRAME_ID`: the body's
    position [m] and orientation in ``enu`` (the same as ``/vehicle/pose``'s); ``ts`` from
    ``wire.timestamp_body``. The reference for the transform of :func:`step_layout`, as the
    encoders of :mod:`~suav_sitl.record.wire` are for the other messages."""
    (translation, n_vec), (rotation, n_quat) = _TRANSFORM_HEAD
    v, q = _VECTOR_TAGS, _QUATERNION_TAGS
    return (
        _TRANSFORM_STRUCT.pack(
            translation,
            n_vec,
            v[0],
            x,
            v[1],
            y,
            v[2],
            z,
            rotation,
            n_quat,
            q[0],
            qx,
            q[1],
            qy,
            q[2],
            qz,
            q[3],
            qw,
        )  # fmt: skip
        + _TRANSFORM_FRAMES
        + bytes([_TRANSFORM_TS, len(ts)])
        + ts
    )


def ns(t: float) -> int:
    """Simulation time [s] to integer nanoseconds."""
    return int(round(float(t) * 1e9))


#: The columns of a step's row for :func:`step_layout`: position east, north, up [m]
#: (``/vehicle/pose``'s x, y, z in ``enu``), its orientation, the fix, then the flight
#: record's values of each message, in the message's order.
STEP_COLUMNS = (
    "t",
    "east",
    "north",
    "up",
    *("qx", "qy", "qz", "qw"),
    *("latitude", "longitude", "altitude"),
    *_record_names(TOPIC_ENERGY, "Energy"),
    *_record_names(TOPIC_SUN, "Sun"),
    *("command", "bank", "heading", "limit"),
    *WIND_NAMES,
    *("wind_speed", "wind_from"),
)


def step_layout(pose_frame: bytes, fix_frame: bytes, fix_color: bytes) -> Layout:
    """The eight messages of a step, in :data:`STEP_TOPICS`' order (see ``writer``): pose,
    fix, energy, shadow, sun, control, wind, body frame transform."""
    position, orientation = ("east", "north", "up"), ("qx", "qy", "qz", "qw")
    (translation, n_vector), (rotation, n_quaternion) = _TRANSFORM_HEAD
    transform = [
        bytes([translation, n_vector]),
        *wire.tagged_doubles(_VECTOR_TAGS, position),
        bytes([rotation, n_quaternion]),
        *wire.tagged_doubles(_QUATERNION_TAGS, orientation),
        _TRANSFORM_FRAMES,
        Timestamp(_TRANSFORM_TS),
    ]
    messages = [
        wire.pose_in_frame_layout(pose_frame, position, orientation),
        wire.location_fix_layout(fix_frame, fix_color, ("latitude", "longitude", "altitude")),
        wire.doubles_layout("Energy", _record_names(TOPIC_ENERGY, "Energy")),
        wire.shadow_layout(),
        wire.doubles_layout("Sun", _record_names(TOPIC_SUN, "Sun")),
        wire.doubles_layout("Control", ("command", "bank", "heading", "limit")),
        wire.doubles_layout("Wind", (*WIND_NAMES, "wind_speed", "wind_from")),
        transform,
    ]
    return Layout(messages, STEP_COLUMNS)


#: A MAVLink frame's ``suav_sitl.MavlinkFrame``: its head and data are the row's strings.
FRAME_LAYOUT = Layout([wire.mavlink_frame_layout()], ("t",))


def _numbers(rows: list[tuple]) -> np.ndarray:
    """The steps' rows as float64, refusing what is not a number (``None``, text), as
    packing them one by one would."""
    values = np.array(rows)
    if values.dtype.kind not in "fiub":
        raise TypeError("a step's record, command, limit and fix must be numbers")
    return values.astype(np.float64, copy=False)


class StepEncoder:
    """Encodes queue entries to MCAP message records, with the caches that make it cheap
    (shadow tails, MAVLink heads).

    ``shadow_update`` [rad]: the shadow scene is redrawn at the first step and whenever
    the sun's elevation or azimuth has moved this far since. ``origin``: the log time of
    t = 0 [ns since the Unix epoch] (``metadata.log_time_origin``); every message is
    stamped at ``origin + ns(t)``, and the ``suav_sitl`` ones also carry ``t`` [s].
    """

    def __init__(self, scenario: Scenario, shadow_update: float, origin: int = 0):
        self.shadow_update = float(shadow_update)
        self.origin = int(origin)
        self._frame = LocalFrame(scenario.site.latitude_deg, scenario.site.longitude_deg)
        self._max_bank = float(scenario.aircraft.max_bank)
        self._layout = step_layout(
            wire.frame_field(scene.FRAME_ID, "pose"),
            wire.frame_field(scene.FRAME_ID, "fix"),
            wire.fix_color_field(*scene.unit_rgba(scene.PALETTE.aircraft)),
        )
        self._shadow_tails = {
            k: wire.shadow_tail(k, b.name) for k, b in enumerate(scenario.buildings)
        }
        self._shadow_tails[-1] = wire.shadow_tail(-1, "")
        self._mavlink_heads: dict[tuple, bytes] = {}
        self._shadow_sun: tuple[float, float] | None = None  # sun of the last shadow scene

    def encode_steps(
        self, steps: list[tuple], channels: tuple[int, ...], sequences: list[int]
    ) -> tuple[Encoded, list[int], list[tuple[int, SunPosition]]]:
        """The records of queued ``steps`` (see :data:`STEP`) on ``channels`` (one per
        message of :func:`step_layout`), numbered from ``sequences``; their log times [ns];
        and (log time, sun) where the shadow scene is to be redrawn."""
        rows, log_times, flags, tails, shadows = [], [], [], [], []
        origin, max_bank, update = self.origin, self._max_bank, self.shadow_update
        for step, fix in zip(steps, self._fixes(steps), strict=True):
            _, record, bank_command, bank_limit = step[:4]
            t = float(record["t"])
            t_ns = origin + ns(t)
            heading, bank = float(record["heading"]), float(record["bank"])
            half_yaw, half_roll = 0.5 * (math.pi / 2 - heading), 0.5 * bank
            cy, sy = math.cos(half_yaw), math.sin(half_yaw)
            cr, sr = math.cos(half_roll), math.sin(half_roll)
            rows.append(
                (
                    t,
                    float(record["y"]),
                    float(record["x"]),
                    float(record["z"]),
                    *(cy * sr, sy * sr, sy * cr, cy * cr),  # yaw about z, then roll about x
                    *fix,
                    *_energy_values(record),
                    *_sun_values(record),
                    bank if bank_command is None else float(bank_command),
                    bank,
                    heading,
                    max_bank if bank_limit is None else float(bank_limit),
                    *wind_message_values(record),
                )
            )
            log_times.append(t_ns)
            flags.append(1 if record["shadow"] else 0)
            tails += (self._shadow_tail(int(record["shadow_caster"])), b"")
            sun = (float(record["sun_elevation"]), float(record["sun_azimuth"]))
            if self._shadow_sun is None or scene.sun_moved(self._shadow_sun, sun, update):
                self._shadow_sun = sun
                shadows.append((t_ns, SunPosition(np.float64(sun[0]), np.float64(sun[1]))))
        encoded = encode_rows(
            self._layout,
            _numbers(rows),
            np.array(log_times, dtype=np.int64),
            np.array(channels, dtype=np.int64),
            np.array(sequences, dtype=np.int64),
            flags=np.array(flags, dtype=np.uint8),
            strings=string_table(tails),
        )
        return encoded, log_times, shadows

    def encode_frames(
        self, frames: list[tuple], channel: int, sequence: int
    ) -> tuple[Encoded, list[int]]:
        """The ``suav_sitl.MavlinkFrame`` records of queued ``frames`` (see :data:`STEP`) on
        ``channel``, numbered from ``sequence``; and their log times [ns]."""
        heads = self._mavlink_heads
        times, log_times, strings = [], [], []  # strings: each frame's head, then its data
        last_t, t_ns, origin = None, 0, self.origin
        for _, t, data, direction, name, msg_id, system_id, component_id in frames:
            head = None
            if system_id is None or component_id is None or msg_id is None:
                if len(data) >= 10 and data[0] == 0xFD:  # MAVLink 2: read the header here
                    if msg_id is None:
                        msg_id = data[7] | (data[8] << 8) | (data[9] << 16)
                    if system_id is None:
                        system_id = data[5]
                    if component_id is None:
                        component_id = data[6]
                else:  # MAVLink 1, or not a frame at all
                    head = self._mavlink_head(
                        data, direction, name, msg_id, system_id, component_id
                    )
            if head is None:
                key = (direction, name, msg_id, system_id, component_id)
                head = heads.get(key) or self._mavlink_head(data, *key)
            if t != last_t:  # the frames of one step share their time
                last_t = t
                t_ns = origin + ns(t)
            times.append(t)
            log_times.append(t_ns)
            strings += (head, data)
        encoded = encode_rows(
            FRAME_LAYOUT,
            np.array(times, dtype=np.float64).reshape(-1, 1),
            np.array(log_times, dtype=np.int64),
            np.array([channel], dtype=np.int64),
            np.array([sequence], dtype=np.int64),
            strings=string_table(strings),
        )
        return encoded, log_times

    def _shadow_tail(self, caster: int) -> bytes:
        tail = self._shadow_tails.get(caster)
        if tail is None:
            tail = self._shadow_tails[caster] = wire.shadow_tail(caster, "")
        return tail

    def _fixes(self, steps: list[tuple]) -> list[tuple[float, float, float]]:
        """(latitude, longitude, altitude) of queued steps: the given ones, else the local
        position converted about the site (the ground there at height 0), in one call for
        the steps that lack a latitude or longitude; an altitude alone missing is z."""
        lacking = [step for step in steps if step[4] is None or step[5] is None]
        converted = iter(())
        if lacking:
            xyz = np.array([[s[1]["x"], s[1]["y"], s[1]["z"]] for s in lacking], dtype=float)
            lat, lon, height = (v.tolist() for v in self._frame.to_geodetic(*xyz.T))
            converted = zip(lat, lon, height, strict=True)
        fixes = []
        for step in steps:
            latitude, longitude, altitude = step[4:7]
            if latitude is None or longitude is None:
                fix = next(converted)
                if latitude is None and longitude is None and altitude is None:
                    fixes.append(fix)  # the common case of a record without a fix
                    continue
                latitude = fix[0] if latitude is None else latitude
                longitude = fix[1] if longitude is None else longitude
                altitude = fix[2] if altitude is None else altitude
            elif altitude is None:
                altitude = float(step[1]["z"])
            fixes.append((latitude, longitude, altitude))
        return fixes

    def _mavlink_head(self, data, direction, name, msg_id, system_id, component_id) -> bytes:
        """The direction, name and id fields of a frame, cached; ids not given are read
        from the frame's header, the name from pymavlink's ardupilotmega dialect."""
        if msg_id is None or system_id is None or component_id is None:
            header = wire.mavlink_header(data)
            msg_id = header[0] if msg_id is None else msg_id
            system_id = header[1] if system_id is None else system_id
            component_id = header[2] if component_id is None else component_id
        key = (direction, name, msg_id, system_id, component_id)
        head = self._mavlink_heads.get(key)
        if head is None:
            head = self._mavlink_heads[key] = wire.mavlink_head(
                direction,
                wire.mavlink_name(msg_id) if name is None else name,
                max(msg_id, 0),
                max(system_id, 0),
                max(component_id, 0),
            )
        return head
