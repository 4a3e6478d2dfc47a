"""Protobuf wire encoding of the per-step messages, one ``struct.pack`` each.

Building a protobuf object and serialising it costs 1.5-3 us per message in Python; the
vehicle writes eight of them per step. These encoders write the same messages straight to the
wire format: every field is written, even at its default value, and the variable-length
fields (the timestamp, strings, bytes, negative integers) come after the fixed ones. Both
are valid protobuf, which allows fields in any order; decoding gives exactly the message
the protobuf classes would build (the tests hold each encoder against them). The field
numbers are taken from the descriptors, not typed in.

Beside each encoder, its ``*_layout`` function spells out the same bytes as segments for the
recorder's batch encoder (:mod:`suav_sitl.record.layout`), which is what a flight's log is
written with; the encoders here are its reference (tests/test_layout.py holds the two
equal).
"""

from __future__ import annotations

import struct

from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

from suav_sitl.record import schemas
from suav_sitl.record.layout import Bytes, Double, Flag, LengthDelimited, Timestamp

_FIXED64 = 1
_VARINT = 0
_LENGTH = 2


def varint(value: int) -> bytes:
    """Base-128 varint; negative values as 64-bit two's complement (as int32/int64 are)."""
    if value < 0:
        value += 1 << 64
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _field(descriptor, path: str):
    fd = None
    for name in path.split("."):
        fd = descriptor.fields_by_name[name]
        descriptor = fd.message_type
    return fd


def _tag(descriptor, path: str, wire_type: int) -> int:
    number = _field(descriptor, path).number
    tag = (number << 3) | wire_type
    if tag > 0x7F:
        raise ValueError(f"{path}: field number {number} needs a multi-byte tag")
    return tag


def length_field(tag: int, payload: bytes) -> bytes:
    return bytes([tag]) + varint(len(payload)) + payload


def timestamp_body(t_ns: int) -> bytes:
    """A ``google.protobuf.Timestamp`` (seconds, nanos) for a non-negative time in ns."""
    seconds, nanos = divmod(int(t_ns), 1_000_000_000)
    return b"\x08" + varint(seconds) + b"\x10" + varint(nanos)


_TS = 0x0A  # field 1 (timestamp), length-delimited, in every suav_sitl message
_T = 0x11  # field 2 (t), fixed64, in every suav_sitl message
_T_STRUCT = struct.Struct("<Bd")


def stamp_t(t: float) -> bytes:
    """The ``t`` field of a ``suav_sitl`` message [s since departure], tag and all."""
    return _T_STRUCT.pack(_T, t)


def stamp_fields(t: float, ts: bytes) -> bytes:
    """The ``timestamp`` and ``t`` fields of a ``suav_sitl`` message, tags and all: ``ts``
    from :func:`timestamp_body` (the message's UTC time), ``t`` since departure [s]."""
    return _T_STRUCT.pack(_T, t) + bytes([_TS, len(ts)]) + ts


def stamp_layout() -> list:
    """The segments of :func:`stamp_fields` (see :mod:`suav_sitl.record.layout`): the row's
    ``t`` and its log time."""
    return [bytes([_T]), Double("t"), Timestamp(_TS)]


def tagged_doubles(tags: tuple[int, ...], columns: tuple[str, ...]) -> list:
    """The segments of tagged doubles packed as ``"Bd" * n``."""
    return [
        s for tag, column in zip(tags, columns, strict=True) for s in (bytes([tag]), Double(column))
    ]


def _doubles(descriptor, paths: list[str]) -> tuple[struct.Struct, tuple[int, ...]]:
    tags = tuple(_tag(descriptor, p, _FIXED64) for p in paths)
    return struct.Struct("<" + "Bd" * len(paths)), tags


# --- foxglove.PoseInFrame ---------------------------------------------------------------------
_P = PoseInFrame.DESCRIPTOR
_POSE_TS = _tag(_P, "timestamp", _LENGTH)
_POSE_FRAME = _tag(_P, "frame_id", _LENGTH)
_POSE = _tag(_P, "pose", _LENGTH)
_POSITION = _tag(_P, "pose.position", _LENGTH)
_ORIENTATION = _tag(_P, "pose.orientation", _LENGTH)
_VEC = [_tag(_P, f"pose.position.{c}", _FIXED64) for c in "xyz"]
_QUAT = [_tag(_P, f"pose.orientation.{c}", _FIXED64) for c in "xyzw"]
_POSE_STRUCT = struct.Struct("<BBBBBdBdBdBBBdBdBdBd")
_POSE_LEN = _POSE_STRUCT.size - 2


def pose_in_frame(ts: bytes, frame: bytes, x, y, z, qx, qy, qz, qw) -> bytes:
    """``foxglove.PoseInFrame``; ``ts`` from :func:`timestamp_body`, ``frame`` the encoded
    frame_id field from :func:`frame_field`."""
    return (
        _POSE_STRUCT.pack(
            _POSE,
            _POSE_LEN,
            _POSITION,
            27,
            _VEC[0],
            x,
            _VEC[1],
            y,
            _VEC[2],
            z,
            _ORIENTATION,
            36,
            _QUAT[0],
            qx,
            _QUAT[1],
            qy,
            _QUAT[2],
            qz,
            _QUAT[3],
            qw,
        )
        + frame
        + bytes([_POSE_TS, len(ts)])
        + ts
    )


def pose_in_frame_layout(frame: bytes, position: tuple[str, str, str], orientation) -> list:
    """The segments of :func:`pose_in_frame`, its position and orientation (x, y, z, w)
    from the row's columns of those names."""
    return [
        bytes([_POSE, _POSE_LEN, _POSITION, 27]),
        *tagged_doubles(tuple(_VEC), position),
        bytes([_ORIENTATION, 36]),
        *tagged_doubles(tuple(_QUAT), orientation),
        frame,
        Timestamp(_POSE_TS),
    ]


def frame_field(frame_id: str, message: str = "pose") -> bytes:
    descriptor = _P if message == "pose" else LocationFix.DESCRIPTOR
    return length_field(_tag(descriptor, "frame_id", _LENGTH), frame_id.encode())


# --- foxglove.LocationFix ---------------------------------------------------------------------
_L = LocationFix.DESCRIPTOR
_FIX_TS = _tag(_L, "timestamp", _LENGTH)
_FIX_STRUCT, _FIX_TAGS = _doubles(_L, ["latitude", "longitude", "altitude"])
_COLOR_STRUCT, _COLOR_TAGS = _doubles(_L, ["color.r", "color.g", "color.b", "color.a"])


def fix_color_field(r: float, g: float, b: float, a: float = 1.0) -> bytes:
    """The ``color`` field of ``foxglove.LocationFix`` (rerun's importer wants one set)."""
    t = _COLOR_TAGS
    body = _COLOR_STRUCT.pack(t[0], r, t[1], g, t[2], b, t[3], a)
    return length_field(_tag(_L, "color", _LENGTH), body)


def location_fix(ts: bytes, frame: bytes, latitude, longitude, altitude, color=b"") -> bytes:
    """``foxglove.LocationFix`` [deg, deg, m]; ``frame`` from ``frame_field(.., "fix")``,
    ``color`` from :func:`fix_color_field` (or none)."""
    a, b, c = _FIX_TAGS
    return (
        _FIX_STRUCT.pack(a, latitude, b, longitude, c, altitude)
        + frame
        + color
        + bytes([_FIX_TS, len(ts)])
        + ts
    )


def location_fix_layout(frame: bytes, color: bytes, columns: tuple[str, str, str]) -> list:
    """The segments of :func:`location_fix`: latitude, longitude and altitude from the
    row's ``columns``."""
    return [*tagged_doubles(_FIX_TAGS, columns), frame, color, Timestamp(_FIX_TS)]


# --- suav_sitl.Energy, Sun, Control, Wind --------------------------------------------------
_ENERGY_STRUCT, _ENERGY_TAGS = _doubles(
    schemas.Energy.DESCRIPTOR, ["energy", "p_in", "p_out", "beam", "diffuse", "reflected"]
)
_SUN_STRUCT, _SUN_TAGS = _doubles(schemas.Sun.DESCRIPTOR, ["elevation", "azimuth", "cos_incidence"])
_CONTROL_STRUCT, _CONTROL_TAGS = _doubles(
    schemas.Control.DESCRIPTOR, ["bank_command", "bank", "heading", "bank_limit"]
)
_WIND_STRUCT, _WIND_TAGS = _doubles(
    schemas.Wind.DESCRIPTOR,
    [name for name, _, _ in schemas.MESSAGES["Wind"]],
)
assert _tag(schemas.Energy.DESCRIPTOR, "timestamp", _LENGTH) == _TS
assert _tag(schemas.Energy.DESCRIPTOR, schemas.T_FIELD, _FIXED64) == _T


def energy(stamp: bytes, e, p_in, p_out, beam, diffuse, reflected) -> bytes:
    """``suav_sitl.Energy``; ``stamp`` from :func:`stamp_fields`, as for every
    ``suav_sitl`` message below."""
    t = _ENERGY_TAGS
    return (
        _ENERGY_STRUCT.pack(
            t[0], e, t[1], p_in, t[2], p_out, t[3], beam, t[4], diffuse, t[5], reflected
        )
        + stamp
    )


def sun(stamp: bytes, elevation, azimuth, cos_incidence) -> bytes:
    """``suav_sitl.Sun``."""
    t = _SUN_TAGS
    return _SUN_STRUCT.pack(t[0], elevation, t[1], azimuth, t[2], cos_incidence) + stamp


def control(stamp: bytes, bank_command, bank, heading, bank_limit) -> bytes:
    """``suav_sitl.Control``."""
    t = _CONTROL_TAGS
    return (
        _CONTROL_STRUCT.pack(t[0], bank_command, t[1], bank, t[2], heading, t[3], bank_limit)
        + stamp
    )


def wind(stamp: bytes, north, east, up, turb_u, turb_v, turb_w, speed, from_direction) -> bytes:
    """``suav_sitl.Wind`` [m/s, rad]."""
    t = _WIND_TAGS
    return (
        _WIND_STRUCT.pack(
            t[0],
            north,
            t[1],
            east,
            t[2],
            up,
            t[3],
            turb_u,
            t[4],
            turb_v,
            t[5],
            turb_w,
            t[6],
            speed,
            t[7],
            from_direction,
        )
        + stamp
    )


def doubles_layout(message: str, columns: tuple[str, ...]) -> list:
    """The segments of :func:`energy`, :func:`sun`, :func:`control` or :func:`wind`
    (``message``: ``"Energy"``, ...), their values from the row's ``columns``."""
    tags = {"Energy": _ENERGY_TAGS, "Sun": _SUN_TAGS, "Control": _CONTROL_TAGS}
    tags["Wind"] = _WIND_TAGS
    return [*tagged_doubles(tags[message], columns), *stamp_layout()]


# --- suav_sitl.Shadow -------------------------------------------------------------------------
_S = schemas.Shadow.DESCRIPTOR
_IN_SHADOW = _tag(_S, "in_shadow", _VARINT)
_CASTER = _tag(_S, "caster", _VARINT)
_CASTER_NAME = _tag(_S, "caster_name", _LENGTH)


def shadow_tail(caster: int, caster_name: str) -> bytes:
    """The caster and caster_name fields of ``suav_sitl.Shadow`` (cache it per building)."""
    return bytes([_CASTER]) + varint(caster) + length_field(_CASTER_NAME, caster_name.encode())


def shadow(stamp: bytes, in_shadow: bool, tail: bytes) -> bytes:
    """``suav_sitl.Shadow``; ``tail`` from :func:`shadow_tail`."""
    return bytes([_IN_SHADOW, 1 if in_shadow else 0]) + tail + stamp


def shadow_layout() -> list:
    """The segments of :func:`shadow`: the row's flag, then its byte string 0 (the tail)."""
    return [bytes([_IN_SHADOW]), Flag(), Bytes(0), *stamp_layout()]


# --- suav_sitl.MavlinkFrame -------------------------------------------------------------------
_M = schemas.MavlinkFrame.DESCRIPTOR
_DIRECTION = _tag(_M, "direction", _LENGTH)
_NAME = _tag(_M, "name", _LENGTH)
_MSG_ID = _tag(_M, "msg_id", _VARINT)
_SYSTEM = _tag(_M, "system_id", _VARINT)
_COMPONENT = _tag(_M, "component_id", _VARINT)
_DATA = _tag(_M, "data", _LENGTH)


def mavlink_head(direction: str, name: str, msg_id: int, system_id: int, component_id: int):
    """The direction, name and id fields of ``suav_sitl.MavlinkFrame`` (cache it)."""
    return (
        length_field(_DIRECTION, direction.encode())
        + length_field(_NAME, name.encode())
        + bytes([_MSG_ID])
        + varint(msg_id)
        + bytes([_SYSTEM])
        + varint(system_id)
        + bytes([_COMPONENT])
        + varint(component_id)
    )


#: Tag and length of the ``data`` field for payloads shorter than 128 bytes.
SHORT_DATA_FIELDS = [bytes([_DATA, n]) for n in range(128)]


def data_field_size(n: int) -> bytes:
    """Tag and length of the ``data`` field of ``suav_sitl.MavlinkFrame``."""
    return bytes([_DATA]) + varint(n)


def mavlink_frame(stamp: bytes, head: bytes, data: bytes) -> bytes:
    """``suav_sitl.MavlinkFrame``; ``head`` from :func:`mavlink_head`, ``stamp`` from
    :func:`stamp_fields`."""
    n = len(data)
    size = SHORT_DATA_FIELDS[n] if n < 128 else data_field_size(n)
    return head + size + data + stamp


def mavlink_frame_layout() -> list:
    """The segments of :func:`mavlink_frame`: the row's byte string 0 (the head), then its
    byte string 1 (the frame's data)."""
    return [Bytes(0), LengthDelimited(_DATA, 1), *stamp_layout()]


def mavlink_header(data: bytes) -> tuple[int, int, int]:
    """(msg_id, system_id, component_id) from a MAVLink v1 or v2 frame, -1 when unreadable."""
    if len(data) >= 10 and data[0] == 0xFD:
        return data[7] | (data[8] << 8) | (data[9] << 16), data[5], data[6]
    if len(data) >= 6 and data[0] == 0xFE:
        return data[5], data[3], data[4]
    return -1, -1, -1


_NAMES: dict[int, str] = {}


def mavlink_name(msg_id: int) -> str:
    """The message name of a MAVLink message id (ardupilotmega dialect), or ``MSG_<id>``."""
    if not _NAMES:
        from pymavlink.dialects.v20 import ardupilotmega

        _NAMES.update({i: cls.msgname for i, cls in ardupilotmega.mavlink_map.items()})
    return _NAMES.get(msg_id, f"MSG_{msg_id}")
