"""Protobuf schemas of the flight log's own channels, built at import time.

Why protobuf, for every channel:

- Rerun's MCAP importer turns Foxglove's well-known schemas (``foxglove.PoseInFrame``,
  ``foxglove.LocationFix``, ``foxglove.Log``, ...) into rerun archetypes only when they are
  protobuf-encoded; the JSON flavour of the same schemas is not recognised.
- For any other protobuf channel the importer reads the schema (a ``FileDescriptorSet``) and
  decodes the fields by reflection, so ``rerun mcap convert`` and Foxglove both show our
  energy, shadow, sun, control and wind values as named, typed fields. A JSON-schema channel would
  land in rerun as opaque bytes.
- Protobuf is compact (a 10 Hz, one-hour flight stays well under the 100 MB budget) and
  cheap to encode on the vehicle's step loop.

The messages are declared here with ``descriptor_pb2`` rather than compiled from ``.proto``
files, so no ``protoc`` is needed; the MCAP file still carries the full, standard
``FileDescriptorSet``. Every message starts with a ``google.protobuf.Timestamp``, the
message's time in UTC (the departure's UTC time plus t), as the Foxglove schemas do, and
the double ``t``, the simulation time since departure [s] (field 2, in every message).

Units: angles [rad], speeds [m/s], powers [W], irradiances [W m^-2], energy [J]; see each
field below.
"""

from __future__ import annotations

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2

from suav_sitl.flight_record import FIELDS

PACKAGE = "suav_sitl"
_FILE_NAME = "suav_sitl/flight_log.proto"

_TYPES = {
    "double": descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
    "bool": descriptor_pb2.FieldDescriptorProto.TYPE_BOOL,
    "int32": descriptor_pb2.FieldDescriptorProto.TYPE_INT32,
    "uint32": descriptor_pb2.FieldDescriptorProto.TYPE_UINT32,
    "string": descriptor_pb2.FieldDescriptorProto.TYPE_STRING,
    "bytes": descriptor_pb2.FieldDescriptorProto.TYPE_BYTES,
}

#: The protobuf type of a flight record field's dtype.
_RECORD_TYPES = {float: "double", bool: "bool", int: "int32"}


def planned_path_field(name: str) -> str:
    """The ``PlannedPath`` field of a flight record field (``t`` is ``time`` there)."""
    return "time" if name == "t" else name


#: The field of every ``suav_sitl`` message after ``timestamp``: t since departure [s].
T_FIELD = "t"
#: name -> [(field, type, repeated)], after the leading ``timestamp`` (number 1) and ``t``
#: (number 2) fields.
MESSAGES: dict[str, list[tuple[str, str, bool]]] = {
    # E_total [J], P_in and P_out [W], and the beam, diffuse and reflected terms on the
    # wing [W m^-2] (after shadow), eqs. 9-16.
    "Energy": [
        ("energy", "double", False),
        ("p_in", "double", False),
        ("p_out", "double", False),
        ("beam", "double", False),
        ("diffuse", "double", False),
        ("reflected", "double", False),
    ],
    # The shadow flag and the building that casts it (index into the scenario's buildings,
    # -1 when sunlit), section 2.3.3.
    "Shadow": [
        ("in_shadow", "bool", False),
        ("caster", "int32", False),
        ("caster_name", "string", False),
    ],
    # Sun elevation and azimuth (clockwise from north) [rad]; cos of the incidence angle on
    # the upper wing surface [-] (eq. 9).
    "Sun": [
        ("elevation", "double", False),
        ("azimuth", "double", False),
        ("cos_incidence", "double", False),
    ],
    # The bank command of this step before the limit (the roll command, or the mission
    # guidance's bank), the bank actually flown, clamped to the bank limit in effect (phi_max
    # of eq. 30, or lower if the vehicle's LIM_ROLL_CD says so), all right wing down positive
    # [rad]; and the heading from north toward east [rad], unwrapped as the dynamics
    # integrate it.
    "Control": [
        ("bank_command", "double", False),
        ("bank", "double", False),
        ("heading", "double", False),
        ("bank_limit", "double", False),
    ],
    # The wind at the aircraft: the air's velocity over the ground (steady wind, gust and
    # turbulence together), north, east and up [m/s]; the Dryden turbulence alone in its own
    # axes (u along the steady wind, v to its right, w up) [m/s]; and, for a viewer, the
    # horizontal wind speed [m/s] and the direction it blows from, clockwise from north
    # (meteorological, as the scenario's [wind] from) [rad], 0 in still air.
    "Wind": [
        ("north", "double", False),
        ("east", "double", False),
        ("up", "double", False),
        ("turbulence_u", "double", False),
        ("turbulence_v", "double", False),
        ("turbulence_w", "double", False),
        ("speed", "double", False),
        ("from_direction", "double", False),
    ],
    # One MAVLink frame as it went over the wire. direction: "uplink" (ground -> vehicle) or
    # "downlink" (vehicle -> ground).
    "MavlinkFrame": [
        ("direction", "string", False),
        ("name", "string", False),
        ("msg_id", "uint32", False),
        ("system_id", "uint32", False),
        ("component_id", "uint32", False),
        ("data", "bytes", False),
    ],
    # The planned path: one array per field of the flight record (suav_sitl.flight_record;
    # local frame, x north, y east, z up [m]; same units as the plan file), plus whether
    # the plan is feasible. The record's field t is called time here.
    "PlannedPath": [
        ("method", "string", False),
        ("objective", "string", False),
        ("feasible", "bool", False),
        *((planned_path_field(f.name), _RECORD_TYPES[f.dtype], True) for f in FIELDS),
    ],
}

#: The full names of the ``suav_sitl`` messages, which carry their own ``t`` (field 2).
OWN_MESSAGES = frozenset(f"{PACKAGE}.{name}" for name in MESSAGES)


def _build_pool() -> descriptor_pool.DescriptorPool:
    pool = descriptor_pool.DescriptorPool()
    pool.AddSerializedFile(timestamp_pb2.DESCRIPTOR.serialized_pb)
    file_proto = descriptor_pb2.FileDescriptorProto(
        name=_FILE_NAME,
        package=PACKAGE,
        syntax="proto3",
        dependency=[timestamp_pb2.DESCRIPTOR.name],
    )
    for name, fields in MESSAGES.items():
        message = file_proto.message_type.add(name=name)
        message.field.add(
            name="timestamp",
            number=1,
            type=descriptor_pb2.FieldDescriptorProto.TYPE_MESSAGE,
            type_name=".google.protobuf.Timestamp",
            label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL,
        )
        message.field.add(
            name=T_FIELD,
            number=2,
            type=descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
            label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL,
        )
        for number, (field_name, kind, repeated) in enumerate(fields, start=3):
            message.field.add(
                name=field_name,
                number=number,
                type=_TYPES[kind],
                label=(
                    descriptor_pb2.FieldDescriptorProto.LABEL_REPEATED
                    if repeated
                    else descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL
                ),
            )
    pool.Add(file_proto)
    return pool


_POOL = _build_pool()


def message_class(name: str):
    """The generated message class ``suav_sitl.<name>``."""
    return message_factory.GetMessageClass(_POOL.FindMessageTypeByName(f"{PACKAGE}.{name}"))


Energy = message_class("Energy")
Shadow = message_class("Shadow")
Sun = message_class("Sun")
Control = message_class("Control")
Wind = message_class("Wind")
MavlinkFrame = message_class("MavlinkFrame")
PlannedPath = message_class("PlannedPath")
