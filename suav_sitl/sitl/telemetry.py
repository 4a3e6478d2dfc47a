"""What the SITL vehicle tells about itself: identity, heartbeat and the 10 Hz telemetry.

- Identity: HEARTBEAT (an ArduPilot fixed wing, MAV_AUTOPILOT_ARDUPILOTMEGA, with ArduPlane's
  custom modes and base-mode flags); AUTOPILOT_VERSION with MISSION_INT | COMMAND_INT |
  PARAM_FLOAT | SET_ATTITUDE_TARGET | MAVLINK2; HOME_POSITION.
- Telemetry at 10 Hz: GLOBAL_POSITION_INT, LOCAL_POSITION_NED, ATTITUDE, VFR_HUD,
  SYS_STATUS, BATTERY_STATUS (the stored energy is the battery) and the NAMED_VALUE_FLOATs of
  :data:`suav_sitl.flight_record.NAMED_FLOATS` plus the NAMED_VALUE_INTs of
  :data:`~suav_sitl.flight_record.NAMED_INTS`. ``time_boot_ms`` is the simulated time of the
  record, t_k = k dT since departure. Each set starts with a TUNNEL message carrying the same
  record in double precision (:func:`suav_sitl.flight_record.pack_tunnel`) and a second one
  with the step's wind (:func:`~suav_sitl.flight_record.pack_wind_tunnel`), for exact logs;
  ground stations that do not know them ignore them. Velocities are over the ground (the
  airspeed along the heading plus the wind); VFR_HUD gives both speeds, and ArduPilot's WIND
  message the wind at the aircraft.
- Rates: each ground station (each address) has its own rates, set by SET_MESSAGE_INTERVAL
  or REQUEST_DATA_STREAM (:class:`StreamRates`); by default it gets every telemetry set.
  ArduPilot keeps rates per link; here every address is a link of its own, so a watching
  ground station that asks for 4 Hz does not slow the one that flies. A lockstep ground
  link asks for its exact records at every step and for the rest at 10 Hz of wall time
  (:mod:`suav_sitl.sitl.ground_flight`). Only the messages due for some peer are built, and
  each peer gets its messages of a set together in one datagram.
"""

from __future__ import annotations

import math
import time
import zlib
from collections.abc import Callable, Collection, Iterator

from suav_sitl import __version__, dynamics
from suav_sitl.flight_record import (
    NAMED_FLOATS,
    NAMED_INTS,
    TUNNEL_PAYLOAD_TYPE,
    TUNNEL_STRUCT,
    TUNNEL_WIND_PAYLOAD_TYPE,
    TUNNEL_WIND_STRUCT,
    pack_tunnel,
    pack_wind_tunnel,
)
from suav_sitl.scenario import Scenario
from suav_sitl.sitl.link import Address
from suav_sitl.sitl.mav import AUTOPILOT, CAPABILITIES, MODE_MANUAL, VEHICLE_TYPE, mavlink
from suav_sitl.sitl.mission import local_to_geodetic
from suav_sitl.sitl.peers import Peers
from suav_sitl.sitl.vehicle import Vehicle
from suav_sitl.wind import from_direction

TELEMETRY_PERIOD = 0.1  # [s], 10 Hz

#: REQUEST_DATA_STREAM's stream ids and the telemetry messages in each, grouped as ArduPlane
#: groups them; the flight record's own messages (TUNNEL, NAMED_VALUE_*) ride with EXTRA3.
STREAMS: dict[int, tuple[str, ...]] = {
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS",),
    mavlink.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    mavlink.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    mavlink.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    mavlink.MAV_DATA_STREAM_EXTRA3: (
        "WIND",
        "BATTERY_STATUS",
        "TUNNEL",
        "NAMED_VALUE_FLOAT",
        "NAMED_VALUE_INT",
    ),
}
#: The message ids of the telemetry set.
TELEMETRY_IDS = frozenset(
    getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for names in STREAMS.values() for name in names
)


class StreamRates:
    """The message intervals each ground station asked for.

    ``intervals[address][msg_id]`` is an interval [s] (``math.inf``: not sent); a message
    with no interval goes out with every telemetry set. Intervals are wall-clock seconds.
    """

    def __init__(self):
        self.intervals: dict[Address, dict[int, float]] = {}
        self._last: dict[tuple[Address, int], float] = {}

    def set(self, address: Address, msg_id: int, interval: float | None) -> None:
        """Set (None: reset to every set) the interval [s] of ``msg_id`` for ``address``."""
        table = self.intervals.setdefault(address, {})
        if interval is None:
            table.pop(msg_id, None)
        else:
            table[msg_id] = interval
        self._last.pop((address, msg_id), None)

    def set_stream(self, address: Address, stream: int, rate_hz: float, start: bool) -> None:
        """REQUEST_DATA_STREAM: ``rate_hz`` for a stream (MAV_DATA_STREAM_ALL: every one)."""
        interval = 1.0 / rate_hz if start and rate_hz > 0 else math.inf
        groups = (
            STREAMS.values() if stream == mavlink.MAV_DATA_STREAM_ALL else [STREAMS.get(stream, ())]
        )
        for names in groups:
            for name in names:
                self.set(address, getattr(mavlink, f"MAVLINK_MSG_ID_{name}"), interval)

    def interval(self, address: Address, msg_id: int) -> float | None:
        return self.intervals.get(address, {}).get(msg_id)

    def due(self, address: Address, msg_ids: set[int], now: float) -> set[int]:
        """The ids among ``msg_ids`` that ``address`` gets in a set sent at ``now``."""
        table = self.intervals.get(address)
        if not table:
            return msg_ids
        due = set()
        for msg_id in msg_ids:
            interval = table.get(msg_id)
            if interval is None:
                due.add(msg_id)
            elif interval < math.inf:
                last = self._last.get((address, msg_id), -math.inf)
                if now - last >= 0.95 * interval:
                    self._last[(address, msg_id)] = now
                    due.add(msg_id)
        return due


class Telemetry:
    """The vehicle's messages about itself, built from its current record.

    ``boot`` is the ``time.monotonic()`` of the server's start (HOME_POSITION's time stamp);
    ``last_sent`` the time the last telemetry set went out.
    """

    def __init__(self, scenario: Scenario, vehicle: Vehicle, peers: Peers, boot: float):
        self.scenario = scenario
        self.vehicle = vehicle
        self.peers = peers
        self.boot = boot
        self.last_sent = -math.inf
        self.rates = StreamRates()
        self._builders = self._make_builders()
        #: Each message id's place in the set.
        self._rank = {msg_id: k for k, (msg_id, _) in enumerate(self._builders)}

    def heartbeat(self):
        """HEARTBEAT: ArduPlane's mode flags for the vehicle's mode, armed or not.

        As ArduPlane sets them: MANUAL is manual input; the modes that navigate by themselves
        (AUTO, GUIDED, LOITER, RTL) are guided and stabilised, never MAV_MODE_FLAG_AUTO_ENABLED.
        """
        vehicle = self.vehicle
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if vehicle.mode == MODE_MANUAL:
            base |= mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        else:
            base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
        if vehicle.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        status = mavlink.MAV_STATE_ACTIVE if vehicle.armed else mavlink.MAV_STATE_STANDBY
        return mavlink.MAVLink_heartbeat_message(
            VEHICLE_TYPE,
            AUTOPILOT,
            base,
            vehicle.mode,
            status,
            3,
        )

    def messages(self, wanted: Collection[int] | None = None) -> list:
        """The telemetry set of the current record (what goes out at 10 Hz), in its order;
        only the messages whose ids are in ``wanted`` when it is given (the others are not
        built at all)."""
        return [
            message
            for _, group in self._groups(lambda msg_id: wanted is None or msg_id in wanted)
            for message in group
        ]

    def _groups(self, wanted: Callable[[int], bool]) -> Iterator[tuple[int, list]]:
        """(message id, its messages) of the set, in its order, built one id at a time for
        the ids that ``wanted`` accepts (a NAMED_VALUE_FLOAT group holds several)."""
        record = self.vehicle.record
        t_ms = round(float(record["t"]) * 1000.0)
        for msg_id, build in self._builders:
            if wanted(msg_id):
                built = build(t_ms, record)
                yield msg_id, built if isinstance(built, list) else [built]

    def _make_builders(self) -> tuple:
        """(message id, builder) of the telemetry set, in the order it goes out."""
        ids = mavlink
        return (
            (ids.MAVLINK_MSG_ID_TUNNEL, self._exact_records),
            (ids.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, self._global_position),
            (ids.MAVLINK_MSG_ID_LOCAL_POSITION_NED, self._local_position),
            (ids.MAVLINK_MSG_ID_ATTITUDE, self._attitude),
            (ids.MAVLINK_MSG_ID_VFR_HUD, self._vfr_hud),
            (ids.MAVLINK_MSG_ID_WIND, lambda t_ms, record: _wind_message(record)),
            (ids.MAVLINK_MSG_ID_SYS_STATUS, self._sys_status),
            (ids.MAVLINK_MSG_ID_BATTERY_STATUS, self._battery_status),
            (ids.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, _named_floats),
            (ids.MAVLINK_MSG_ID_NAMED_VALUE_INT, _named_ints),
        )

    def _exact_records(self, t_ms: int, record) -> list:
        """The two TUNNEL messages: the step's record and its wind, in double precision."""
        k = round(float(record["t"]) / self.scenario.flight.dt)
        return [
            mavlink.MAVLink_tunnel_message(
                0,
                0,
                TUNNEL_PAYLOAD_TYPE,
                TUNNEL_STRUCT.size,
                pack_tunnel(k, record, self.vehicle.command),
            ),
            mavlink.MAVLink_tunnel_message(
                0, 0, TUNNEL_WIND_PAYLOAD_TYPE, TUNNEL_WIND_STRUCT.size, pack_wind_tunnel(k, record)
            ),
        ]

    def _ground_velocity(self, record) -> tuple[float, float]:
        """(north, east) [m/s] over the ground: the air velocity along the heading plus the
        wind."""
        speed, heading = self.scenario.aircraft.speed, float(record["heading"])
        vn = speed * math.cos(heading) + float(record["wind_north"])
        ve = speed * math.sin(heading) + float(record["wind_east"])
        return vn, ve

    def _global_position(self, t_ms: int, record):
        x, y, z = float(record["x"]), float(record["y"]), float(record["z"])
        vn, ve = self._ground_velocity(record)
        lat, lon, _ = local_to_geodetic(self.scenario, x, y, 0.0)
        heading_deg = math.degrees(float(record["heading"])) % 360.0
        return mavlink.MAVLink_global_position_int_message(
            t_ms,
            round(float(lat) * 1e7),
            round(float(lon) * 1e7),
            round(z * 1000.0),
            round(z * 1000.0),
            round(vn * 100.0),
            round(ve * 100.0),
            0,
            round(heading_deg * 100.0) % 36000,
        )

    def _local_position(self, t_ms: int, record):
        vn, ve = self._ground_velocity(record)
        x, y, z = float(record["x"]), float(record["y"]), float(record["z"])
        return mavlink.MAVLink_local_position_ned_message(t_ms, x, y, -z, vn, ve, 0.0)

    def _attitude(self, t_ms: int, record):
        heading, bank = float(record["heading"]), float(record["bank"])
        yaw = float(dynamics.wrap_angle(heading))
        rate = float(dynamics.turn_rate(bank, self.scenario.aircraft.speed))
        return mavlink.MAVLink_attitude_message(t_ms, bank, 0.0, yaw, 0.0, 0.0, rate)

    def _vfr_hud(self, t_ms: int, record):
        speed = self.scenario.aircraft.speed
        ground_speed = math.hypot(*self._ground_velocity(record))
        heading_deg = math.degrees(float(record["heading"])) % 360.0
        z = float(record["z"])
        return mavlink.MAVLink_vfr_hud_message(
            speed, ground_speed, round(heading_deg) % 360, 0, z, 0.0
        )

    def _remaining(self, record) -> int:
        """battery_remaining [%] of the stored energy (-1 without a capacity)."""
        capacity = self.vehicle.params["BATT_CAPACITY"]
        energy = float(record["energy"])
        return -1 if capacity <= 0 else int(max(0.0, min(100.0, 100.0 * energy / capacity)))

    def _sys_status(self, t_ms: int, record):
        counters = self.peers.link.counters
        errors = min(counters.bad_frames + counters.unknown_ids, 65535)
        remaining = self._remaining(record)
        return mavlink.MAVLink_sys_status_message(
            0, 0, 0, 0, 65535, -1, remaining, 0, errors, 0, 0, 0, 0
        )

    def _battery_status(self, t_ms: int, record):
        energy = float(record["energy"])
        consumed_hj = round((self.scenario.aircraft.initial_energy - energy) / 100.0)
        charge = (
            mavlink.MAV_BATTERY_CHARGE_STATE_OK
            if energy > 0
            else mavlink.MAV_BATTERY_CHARGE_STATE_CRITICAL
        )
        return mavlink.MAVLink_battery_status_message(
            0,
            mavlink.MAV_BATTERY_FUNCTION_ALL,
            mavlink.MAV_BATTERY_TYPE_UNKNOWN,
            32767,
            [65535] * 10,
            -1,
            -1,
            max(-(2**31), min(2**31 - 1, consumed_hj)),
            self._remaining(record),
            0,
            charge,
            [0, 0, 0, 0],
            0,
            0,
        )

    def send(self, address: Address | None, now: float | None = None) -> None:
        """Send the telemetry set to ``address``, or to every peer when it is None, each
        peer getting the messages its rates make due (:class:`StreamRates`), together in one
        datagram; a message due for no peer is not even built."""
        targets = [address] if address is not None else self.peers.targets()
        if not targets:
            return
        now = time.monotonic() if now is None else now
        self.last_sent = now
        due = {target: self.rates.due(target, TELEMETRY_IDS, now) for target in targets}
        self._send_due(due)

    def _send_due(self, due: dict[Address, set[int]]) -> None:
        """Build and pack the set in its order, each message once, numbered in that order
        for every peer; a peer's datagram goes out as soon as the last message it is due
        is packed. The exact records come first in the set, so a lockstep ground link,
        which is due little else at most steps, has them before the whole set is built
        for a ground station that watches."""
        link, rank = self.peers.link, self._rank
        last = {target: max(rank[i] for i in ids) for target, ids in due.items() if ids}
        packed: dict[Address, list] = {target: [] for target in last}
        wanted = set().union(*due.values())
        for msg_id, group in self._groups(wanted.__contains__):
            frames = [(message, link.pack_counted(message)) for message in group]
            for target, end in last.items():
                if msg_id in due[target]:
                    packed[target] += frames
                if rank[msg_id] == end:
                    link.send_packed(packed[target], target)

    def send_autopilot_version(self, address: Address) -> None:
        numbers = [int(p) if p.isdigit() else 0 for p in __version__.split(".")[:3]]
        major, minor, patch = (numbers + [0, 0, 0])[:3]
        version = (major << 24) | (minor << 16) | (patch << 8) | mavlink.FIRMWARE_VERSION_TYPE_DEV
        uid = zlib.crc32(f"suav-sitl:{self.scenario.name}".encode())
        self.peers.send(
            mavlink.MAVLink_autopilot_version_message(
                CAPABILITIES,
                version,
                0,
                0,
                0,
                b"suavsitl",
                b"\0" * 8,
                b"\0" * 8,
                0,
                0,
                uid,
                [0] * 18,
            ),
            address,
        )

    def home_position(self):
        """HOME_POSITION: the flight's start, on the ground."""
        start = self.scenario.flight.start
        lat, lon, _ = local_to_geodetic(self.scenario, start[0], start[1], 0.0)
        return mavlink.MAVLink_home_position_message(
            round(float(lat) * 1e7),
            round(float(lon) * 1e7),
            0,
            float(start[0]),
            float(start[1]),
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            round((time.monotonic() - self.boot) * 1e6),
        )


def _wind_message(record):
    """ArduPilot's WIND: where the wind blows from [deg], its horizontal and vertical speed."""
    north, east = float(record["wind_north"]), float(record["wind_east"])
    from_deg = math.degrees(from_direction(north, east))
    return mavlink.MAVLink_wind_message(from_deg, math.hypot(north, east), record["wind_up"])


def _named_floats(t_ms: int, record) -> list:
    """The flight record's NAMED_VALUE_FLOATs, as the record names them."""
    return [
        mavlink.MAVLink_named_value_float_message(t_ms, name.encode(), float(record[key]))
        for name, key in NAMED_FLOATS.items()
    ]


def _named_ints(t_ms: int, record) -> list:
    """The flight record's NAMED_VALUE_INTs, as the record names them."""
    return [
        mavlink.MAVLink_named_value_int_message(t_ms, name.encode(), int(record[key]))
        for name, key in NAMED_INTS.items()
    ]
