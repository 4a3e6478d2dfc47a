"""The recorder's hot path: a batch of queued steps and MAVLink frames to MCAP records.

``FlightRecorder.record_step`` queues the record's values that the step's messages carry,
with its command, limit and fix, as one tuple (:func:`queued_step`); ``record_mavlink`` and
``record_frames`` queue their frames (see :data:`STEP` and :data:`FRAMES`). At each drain
the recorder hands the queued steps to :meth:`StepEncoder.encode_steps`, which turns them
into rows, log times and shadow flags in one compiled loop, and the frames to
:meth:`StepEncoder.encode_frames`. Each is laid out as a row of
:mod:`suav_sitl.record.layout` (eight messages per step, one per frame), whose MCAP
message records are written in one compiled pass, with the times at which the shadow
scene is to be redrawn. The geodetic fixes that the batch's steps lack come from one
vectorised :meth:`~suav_sitl.geodesy.LocalFrame.to_geodetic` call."""

from __future__ import annotations

import math
import struct
from operator import itemgetter

import numba
import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform

from suav_sitl.flight_record import FIELDS, TOPIC_ENERGY, TOPIC_SUN, WIND_NAMES
from suav_sitl.geodesy import LocalFrame
from suav_sitl.record import scene, schemas, wire
from suav_sitl.record.layout import Encoded, Layout, Timestamp, encode_rows, string_table
from suav_sitl.scenario import Scenario
from suav_sitl.solar import SunPosition
from suav_sitl.wind import from_direction

#: The kinds of queue entries, with the arguments of ``record_step`` and ``record_mavlink``:
#: (STEP, numbers, fix): the record's values of :data:`STEP_RECORD_NAMES`, then those of
#: :data:`STEP_OPTIONS`; and the fix as given where a part of it is missing (None), else
#: None. (FRAMES, frames): a list of frames, each a tuple of ``record_mavlink``'s
#: arguments (t, data, direction, name, msg_id, system_id, component_id).
STEP, FRAMES = object(), object()


def _record_names(topic: str, message: str) -> tuple[str, ...]:
    """The flight record fields that a per-step message carries, in the message's order."""
    by_log = {f.log: f.name for f in FIELDS if f.log is not None}
    return tuple(by_log[(topic, name)] for name, _, _ in schemas.MESSAGES[message])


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


#: The flight record's fields that a step's messages carry: ``record_step`` takes their
#: values from the record, in this order, into its queue (see :data:`STEP`), followed by
#: :data:`STEP_OPTIONS`.
STEP_RECORD_NAMES = tuple(
    dict.fromkeys(
        (
            *("t", "x", "y", "z", "heading", "bank"),
            *_record_names(TOPIC_ENERGY, "Energy"),
            *_record_names(TOPIC_SUN, "Sun"),
            *WIND_NAMES,
            *("shadow", "shadow_caster", "sun_elevation", "sun_azimuth"),
        )
    )
)
#: ``record_step``'s bank command and limit, and the fix (NaN where it is not given).
STEP_OPTIONS = ("command", "limit", "latitude", "longitude", "altitude")
#: A record's values of :data:`STEP_RECORD_NAMES`, as a tuple.
step_record_values = itemgetter(*STEP_RECORD_NAMES)


def queued_step(record, bank_command, bank_limit, fix: tuple, max_bank: float) -> tuple:
    """The queue entry (:data:`STEP`) of ``record_step``'s arguments: its values of the
    record, its bank command (default: the bank flown), its bank limit (default:
    ``max_bank``) and its fix (latitude, longitude, altitude), NaN where not given."""
    options = (
        record["bank"] if bank_command is None else bank_command,
        max_bank if bank_limit is None else bank_limit,
    )
    if fix[0] is None or fix[1] is None or fix[2] is None:  # filled in with the batch
        filled = tuple(math.nan if v is None else v for v in fix)
        return STEP, step_record_values(record) + options + filled, fix
    return STEP, step_record_values(record) + options + fix, None


# Where each number is: in a queued step's numbers (record values, then options), and in
# its row (STEP_COLUMNS). The compiled loop below is given these positions.
_AT = {name: k for k, name in enumerate((*STEP_RECORD_NAMES, *STEP_OPTIONS))}
_COLUMN = {name: k for k, name in enumerate(STEP_COLUMNS)}
_COPIED = (
    *(("t", "t"), ("east", "y"), ("north", "x"), ("up", "z")),
    *((n, n) for n in _record_names(TOPIC_ENERGY, "Energy")),
    *((n, n) for n in _record_names(TOPIC_SUN, "Sun")),
    *(("bank", "bank"), ("heading", "heading")),
    *((n, n) for n in (*WIND_NAMES, *STEP_OPTIONS)),
)
_COPY_TO = np.array([_COLUMN[column] for column, _ in _COPIED], dtype=np.int64)
_COPY_FROM = np.array([_AT[name] for _, name in _COPIED], dtype=np.int64)
_WIND_SPEED, _WIND_FROM = _COLUMN["wind_speed"], _COLUMN["wind_from"]
_NORTH, _EAST = _AT[WIND_NAMES[0]], _AT[WIND_NAMES[1]]
_ELEVATION, _AZIMUTH = _AT["sun_elevation"], _AT["sun_azimuth"]
#: Where the compiled loop finds what it computes with, passed to it (numba's cache would
#: not see a change to the modules these positions come from, if it took them as globals).
_POSITIONS = np.array(
    [
        *(_AT[name] for name in ("t", "heading", "bank", "shadow", "shadow_caster")),
        *(_NORTH, _EAST, _ELEVATION, _AZIMUTH),
        *(_COLUMN[c] for c in ("qx", "qy", "qz", "qw")),
        *(_WIND_SPEED, _WIND_FROM, len(STEP_COLUMNS)),
    ],
    dtype=np.int64,
)
#: The latest log time [ns] an int64 holds, as a float that the compiled loop can compare.
_LAST_LOG_TIME = float(2**63 - 1024)


@numba.njit(cache=True, inline="always")
def _log_time(origin, t):
    """``origin + ns(t)`` [ns] (rounded half to even, as ``round``) and 0; or 0 and 1 if
    ``t`` [s] is not finite, 2 if the log time is out of the int64 range (1970 to 2262)."""
    t_ns = np.rint(t * 1e9)
    if not np.isfinite(t_ns):
        return 0, 1
    if not -origin <= t_ns <= _LAST_LOG_TIME - origin:
        return 0, 2
    return origin + np.int64(t_ns), 0


@numba.njit(cache=True)
def _frame_log_times(origin, times):
    """The log times [ns], int64, of frames at ``times`` [s]; a time that is not finite,
    or out of the int64 range, is refused (the first such time, in order, names the
    error, as for steps)."""
    log_times = np.empty(times.size, dtype=np.int64)
    for i in range(times.size):
        log_times[i], refused = _log_time(origin, times[i])
        if refused == 1:
            raise ValueError("a frame's t must be finite")
        if refused == 2:
            raise ValueError("a frame's log time must be from 1970 to 2262")
    return log_times


@numba.njit(cache=True)
def _prepare_steps(numbers, origin, sun, update, copy_to, copy_from, at):
    """The batch encoder's inputs for queued steps' ``numbers`` (steps, record values and
    options; see :data:`STEP_OPTIONS`), as the per-message encoders compute them; ``at``:
    :data:`_POSITIONS`, ``copy_to`` and ``copy_from``: the columns copied from ``numbers``.

    Returns their rows (:data:`STEP_COLUMNS`), log times [ns] (``origin + ns(t)``), shadow
    flags, casting buildings, the steps in a wind (its speed and direction, 0 here, are for
    Python's ``math.hypot``, which is not libm's), and the steps where the shadow scene is
    to be redrawn: where the sun has moved ``update`` [rad] since the last scene,
    ``sun`` (1 and its elevation and azimuth [rad], or 0), which is updated.
    """
    t_at, heading_at, bank_at, shadow_at, caster_at = at[0], at[1], at[2], at[3], at[4]
    north_at, east_at, elevation_at, azimuth_at = at[5], at[6], at[7], at[8]
    qx, qy, qz, qw, speed_at, from_at, width = at[9], at[10], at[11], at[12], at[13], at[14], at[15]
    n = numbers.shape[0]
    rows = np.empty((n, width))
    log_times = np.empty(n, dtype=np.int64)
    flags = np.empty(n, dtype=np.uint8)
    casters = np.empty(n, dtype=np.int64)
    windy = np.empty(n, dtype=np.int64)
    windy_steps = 0
    redraws = np.empty(n, dtype=np.int64)
    redrawn = 0
    for i in range(n):
        step = numbers[i]
        for k in range(copy_to.size):
            rows[i, copy_to[k]] = step[copy_from[k]]
        half_yaw, half_roll = 0.5 * (math.pi / 2 - step[heading_at]), 0.5 * step[bank_at]
        cy, sy = math.cos(half_yaw), math.sin(half_yaw)
        cr, sr = math.cos(half_roll), math.sin(half_roll)
        rows[i, qx], rows[i, qy], rows[i, qz], rows[i, qw] = cy * sr, sy * sr, sy * cr, cy * cr
        rows[i, speed_at] = rows[i, from_at] = 0.0
        if step[north_at] != 0.0 or step[east_at] != 0.0:
            windy[windy_steps] = i
            windy_steps += 1
        log_times[i], refused = _log_time(origin, step[t_at])
        if refused == 1:
            raise ValueError("a step's t must be finite")
        if refused == 2:
            raise ValueError("a step's log time must be from 1970 to 2262")
        flags[i] = 1 if step[shadow_at] != 0.0 else 0
        if not abs(step[caster_at]) < 2.0**31:
            raise ValueError("a step's shadow_caster must be a building's index, or -1")
        casters[i] = np.int64(step[caster_at])
        elevation, azimuth = step[elevation_at], step[azimuth_at]
        if (
            sun[0] == 0.0
            or abs(elevation - sun[1]) >= update
            or abs(azimuth - sun[2]) >= update  # scene.sun_moved
        ):
            sun[0], sun[1], sun[2] = 1.0, elevation, azimuth
            redraws[redrawn] = i
            redrawn += 1
    return rows, log_times, flags, casters, windy[:windy_steps], redraws[:redrawn]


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
        self.max_bank = float(scenario.aircraft.max_bank)  #: a step's default bank limit [rad]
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
        self._channel_arrays: dict[tuple[int, ...], np.ndarray] = {}
        #: The sun of the last shadow scene: 1, elevation, azimuth [rad]; 0 before the first.
        self._shadow_sun = np.zeros(3)

    def encode_steps(
        self, steps: list[tuple], channels: tuple[int, ...], sequences: list[int]
    ) -> tuple[Encoded, np.ndarray, list[tuple[int, SunPosition]]]:
        """The records of queued ``steps`` (see :data:`STEP`) on ``channels`` (one per
        message of :func:`step_layout`), numbered from ``sequences``; their log times [ns],
        int64; and (log time, sun) where the shadow scene is to be redrawn."""
        numbers = _numbers([step[1] for step in steps])
        if numbers.shape[1] != len(_AT):  # before the fixes are filled in at their columns
            raise ValueError(f"a queued step has {len(_AT)} numbers, not {numbers.shape[1]}")
        lacking = [k for k, step in enumerate(steps) if step[2] is not None]
        if lacking:
            self._fill_fixes(numbers, [steps[k][2] for k in lacking], lacking)
        rows, log_times, flags, casters, windy, redraws = _prepare_steps(
            numbers,
            self.origin,
            self._shadow_sun,
            self.shadow_update,
            _COPY_TO,
            _COPY_FROM,
            _POSITIONS,
        )
        for k in windy.tolist():
            north, east = float(numbers[k, _NORTH]), float(numbers[k, _EAST])
            rows[k, _WIND_SPEED] = math.hypot(north, east)
            rows[k, _WIND_FROM] = from_direction(north, east)
        tails, strings = self._shadow_tails, []
        for caster in casters.tolist():
            tail = tails.get(caster)
            if tail is None:
                tail = tails[caster] = wire.shadow_tail(caster, "")
            strings += (tail, b"")
        encoded = encode_rows(
            self._layout,
            rows,
            log_times,
            self._channel_array(channels),
            np.array(sequences, dtype=np.int64),
            flags=flags,
            strings=string_table(strings),
        )
        shadows = [
            (int(log_times[k]), SunPosition(numbers[k, _ELEVATION], numbers[k, _AZIMUTH]))
            for k in redraws.tolist()
        ]
        return encoded, log_times, shadows

    def _fill_fixes(self, numbers: np.ndarray, fixes: list[tuple], rows: list[int]) -> None:
        """The fixes of ``rows`` of ``numbers`` that lack a part (``fixes``: as given, None
        for a missing part), as ``record_step`` fills them in: the local position converted
        about the site (the ground there at height 0), in one call for the steps that lack
        a latitude or longitude; an altitude alone missing is z."""
        x, y, z = (numbers[rows, _AT[axis]] for axis in "xyz")
        converting = [k for k, fix in enumerate(fixes) if fix[0] is None or fix[1] is None]
        converted = {}
        if converting:
            geodetic = self._frame.to_geodetic(x[converting], y[converting], z[converting])
            latitude, longitude, height = (v.tolist() for v in geodetic)
            converted = dict(
                zip(converting, zip(latitude, longitude, height, strict=True), strict=True)
            )
        fix_at = [_AT[name] for name in ("latitude", "longitude", "altitude")]
        for k, (row, fix) in enumerate(zip(rows, fixes, strict=True)):
            defaults = converted.get(k, (None, None, float(z[k])))
            numbers[row, fix_at] = [
                d if v is None else v for v, d in zip(fix, defaults, strict=True)
            ]

    def encode_frames(
        self, frames: list[tuple], channel: int, sequence: int
    ) -> tuple[Encoded, np.ndarray]:
        """The ``suav_sitl.MavlinkFrame`` records of queued ``frames`` (see :data:`FRAMES`)
        on ``channel``, numbered from ``sequence``; and their log times [ns], int64."""
        heads = self._mavlink_heads
        strings = []  # each frame's head, then its data
        for _, data, direction, name, msg_id, system_id, component_id in frames:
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
            strings += (head, data)
        times = np.array([frame[0] for frame in frames], dtype=np.float64)
        log_times = _frame_log_times(self.origin, times)
        encoded = encode_rows(
            FRAME_LAYOUT,
            times.reshape(-1, 1),
            log_times,
            self._channel_array((channel,)),
            np.array([sequence], dtype=np.int64),
            strings=string_table(strings),
        )
        return encoded, log_times

    def _channel_array(self, channels: tuple[int, ...]) -> np.ndarray:
        """``channels`` as int64, made once."""
        array = self._channel_arrays.get(channels)
        if array is None:
            array = self._channel_arrays[channels] = np.array(channels, dtype=np.int64)
        return array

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
