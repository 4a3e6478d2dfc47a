"""The ground side of the vehicle's telemetry: its messages assembled into flight records.

A record is complete when the messages of one ``time_boot_ms`` that make it have come:
either its two exact TUNNEL records (the step and its wind; the vehicle's dT must be known)
and GLOBAL_POSITION_INT (:data:`EXACT_SET`), or the position and attitude messages and the
flight record's NAMED_VALUE_FLOAT/INT (:data:`suav_sitl.flight_record.NAMED_FLOATS`,
:data:`~suav_sitl.flight_record.NAMED_INTS`; :data:`FLOAT32_SET`). When the exact TUNNEL
record of that step came, the record is taken from it, in double precision; otherwise from
the float32 fields. A float32 record never replaces an exact one of the same time (the rest
of a set whose exact part came first).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

from suav_sitl.flight_record import (
    BY_NAME,
    FIELDS,
    NAMED_FLOATS,
    NAMED_INTS,
    NAMES,
    TUNNEL_PAYLOAD_TYPE,
    TUNNEL_WIND_PAYLOAD_TYPE,
    WIND_NAMES,
    Field,
    unpack_tunnel,
    unpack_wind_tunnel,
)

#: The standard messages of a telemetry set that carry its time stamp and the pose.
TIMED = ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE")
_NAMED = ("NAMED_VALUE_FLOAT", "NAMED_VALUE_INT")
#: The parts of an exact record: what a lockstep ground link needs of each step.
EXACT_SET = ("TUNNEL", "TUNNEL_WIND", "GLOBAL_POSITION_INT")
#: The parts of a record from the float32 telemetry.
FLOAT32_SET = (*TIMED, *NAMED_FLOATS, *NAMED_INTS)


@dataclass(frozen=True)
class TelemetryState:
    """A complete telemetry record of the vehicle at simulated time ``t``.

    ``values`` is the flight record, one value per field of
    :data:`suav_sitl.flight_record.FIELDS` (in their units), read as attributes:
    ``state.t``, ``state.x``, ``state.energy``, ... Positions are local (x north, y east,
    z up) [m] from LOCAL_POSITION_NED, heading and bank [rad] from ATTITUDE, the rest from
    the NAMED_VALUE_FLOAT/INT flight data, unless ``exact``: then all come from the
    double-precision TUNNEL record. Latitude and longitude [deg] are from
    GLOBAL_POSITION_INT; ``wall_time`` [s] is ``time.time()`` at arrival.
    """

    values: Mapping = field(hash=False)
    latitude_deg: float
    longitude_deg: float
    wall_time: float
    bank_command: float = math.nan  # [rad] the bank commanded before the limit, if known
    exact: bool = False  # True: from the double-precision record, else the float32 fields

    def __getattr__(self, name: str):
        if name in BY_NAME:
            return self.values[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def record(self) -> dict:
        """The state as a flight record (a new dict, keyed like ``flight_record.FIELDS``)."""
        return dict(self.values)


class TelemetryCollector:
    """Assembles the vehicle's telemetry messages into :class:`TelemetryState` records.

    ``states`` holds one record per step time, in order (a lockstep repeat replaces the
    last); ``completions`` counts complete records, repeats included; ``last_ms`` is the
    ``time_boot_ms`` of the latest (older messages are dropped). ``dt`` is the vehicle's
    step [s], needed to read the exact TUNNEL records.
    """

    def __init__(self, dt: float | None = None):
        self.dt = dt
        self.states: list[TelemetryState] = []
        self.completions = 0
        self.last_ms = -1
        self._pending: dict[int, dict] = {}

    def absorb(self, message) -> TelemetryState | None:
        """Take one message; the new record it completes (not a repeat), else None."""
        kind = message.get_type()
        if kind in TIMED or kind in _NAMED:
            return self._collect(kind, message)
        if kind == "TUNNEL" and self.dt:
            return self._exact(message)
        return None

    def _exact(self, message) -> TelemetryState | None:
        """Keep a step's exact record (or its exact wind) until its set is complete."""
        if message.payload_type == TUNNEL_PAYLOAD_TYPE:
            record, command = unpack_tunnel(message.payload, self.dt)
            stamp, part = round(record["t"] * 1000.0), (record, command)
        elif message.payload_type == TUNNEL_WIND_PAYLOAD_TYPE:
            k, part = unpack_wind_tunnel(message.payload)
            stamp = round(k * self.dt * 1000.0)
        else:
            return None
        if stamp < self.last_ms:
            return None
        kind = "TUNNEL" if message.payload_type == TUNNEL_PAYLOAD_TYPE else "TUNNEL_WIND"
        parts = self._pending.setdefault(stamp, {})
        parts[kind] = part
        return self._complete(stamp, parts)

    def _collect(self, kind: str, message) -> TelemetryState | None:
        stamp = int(message.time_boot_ms)
        if stamp < self.last_ms:
            return None  # older than the record we already have
        parts = self._pending.setdefault(stamp, {})
        if kind in TIMED:
            parts[kind] = message
        else:
            parts[message.name] = message.value
        return self._complete(stamp, parts)

    def _complete(self, stamp: int, parts: dict) -> TelemetryState | None:
        """The new record of ``parts`` when they make one (see the module docstring)."""
        exact = self.dt and all(n in parts for n in EXACT_SET)
        if not exact and not all(n in parts for n in FLOAT32_SET):
            return None
        for older in [s for s in self._pending if s <= stamp]:
            del self._pending[older]
        if stamp == self.last_ms and "TUNNEL" not in parts and self.states[-1].exact:
            return None  # the float32 rest of a set whose exact record came first
        state = _state(stamp, parts)
        self.completions += 1
        if stamp == self.last_ms:
            self.states[-1] = state  # the same record again (a lockstep repeat)
            return None
        self.last_ms = stamp
        self.states.append(state)
        return state


def _state(stamp: int, parts: dict) -> TelemetryState:
    """The record of the complete set ``parts`` (messages and named values) at ``stamp``."""
    gpi = parts["GLOBAL_POSITION_INT"]
    exact = parts.get("TUNNEL")
    if exact is not None:
        record, command = exact
        wind = parts.get("TUNNEL_WIND") or {
            name: _typed(BY_NAME[name], parts[BY_NAME[name].telemetry]) for name in WIND_NAMES
        }
        record = {**record, **wind}
        return TelemetryState(
            {name: record[name] for name in NAMES},
            latitude_deg=gpi.lat * 1e-7,
            longitude_deg=gpi.lon * 1e-7,
            wall_time=time.time(),
            bank_command=command,
            exact=True,
        )
    return TelemetryState(
        _float32_record(stamp, parts),
        latitude_deg=gpi.lat * 1e-7,
        longitude_deg=gpi.lon * 1e-7,
        wall_time=time.time(),
    )


def _float32_record(stamp: int, parts: dict) -> dict:
    """The record from the standard messages (time, pose) and the named flight data."""
    lpn, att = parts["LOCAL_POSITION_NED"], parts["ATTITUDE"]
    raw = {
        "t": stamp / 1000.0,
        "x": lpn.x,
        "y": lpn.y,
        "z": -float(lpn.z),  # NED down -> up
        "heading": att.yaw,
        "bank": att.roll,
    }
    for name, key in (*NAMED_FLOATS.items(), *NAMED_INTS.items()):
        raw[key] = parts[name]
    return {f.name: _typed(f, raw[f.name]) for f in FIELDS}


def _typed(spec: Field, value) -> float | bool | int:
    """A telemetry value as its field's type; a flag travels as a float, set from 0.5."""
    if spec.dtype is bool:
        return bool(value >= 0.5)
    return spec.dtype(value)
