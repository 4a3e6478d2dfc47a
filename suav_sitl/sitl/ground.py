"""The ground link: fly a Plan on a MAVLink vehicle and compare planned against flown.

:class:`GroundLink` is a small ground station (system 255, component 190) on UDP. It
uploads the plan's mission (with the mission protocol's timeouts and retries), switches to
GUIDED, arms, streams ``plan.bank`` as SET_ATTITUDE_TARGET roll commands at the plan's dT,
reads the telemetry back into :class:`TelemetryState` records and compares them with the
plan (:class:`FlightResult`). Its parts, each in its own module:

- :mod:`~suav_sitl.sitl.ground_commands`: COMMAND_LONG with retries, modes, arming, roll;
- :mod:`~suav_sitl.sitl.ground_mission`: mission upload, download and clear;
- :mod:`~suav_sitl.sitl.ground_flight`: the flight loop, lockstep or realtime (the speed
  must match the vehicle's ``--speed``);
- :mod:`~suav_sitl.sitl.ground_telemetry`: the telemetry assembled into flight records;
- :mod:`~suav_sitl.sitl.flight_result`: planned against flown.

Hooks, for a recorder (see :class:`FlightObserver`): ``link.add_observer(observer)`` where
the observer has any of

- ``on_mavlink(event: MavlinkEvent)``: every MAVLink message the link sends or receives, with
  its name, id, raw frame, the simulated time and the wall time;
- ``on_telemetry(state: TelemetryState)``: every complete telemetry record of the vehicle;
- ``on_flight_start(plan, info: dict)`` and ``on_flight_end(result: FlightResult)``.

Times given to observers are the vehicle's simulated time (``time_boot_ms`` / 1000: seconds
since its departure). A fresh vehicle starts at 0; otherwise ``info["first_step"] * dt`` is
the time of the flight's first step. An observer that raises is removed (with a warning), so
a recorder bug cannot crash a flight.
"""

from __future__ import annotations

import math
import time
import warnings
from collections import deque
from collections.abc import Callable
from typing import NamedTuple

from suav_sitl.sitl import ground_commands, ground_flight, ground_mission
from suav_sitl.sitl.flight_result import FlightResult, FlightSummary, compare, summarize
from suav_sitl.sitl.ground_commands import COMMAND_TIMEOUT
from suav_sitl.sitl.ground_telemetry import TelemetryCollector, TelemetryState
from suav_sitl.sitl.link import HOST, LinkError, UdpLink
from suav_sitl.sitl.mav import (
    GROUND_COMPONENT,
    GROUND_SYSTEM,
    VEHICLE_COMPONENT,
    VEHICLE_SYSTEM,
    mavlink,
)
from suav_sitl.sitl.mission import MissionItem

#: Rounds of COMMAND_RETRIES attempts before a command is given up (see GroundLink.command).
COMMAND_ROUNDS = 4

__all__ = [
    "FlightObserver",
    "FlightResult",
    "FlightSummary",
    "GroundLink",
    "LinkError",
    "MavlinkEvent",
    "TelemetryState",
    "compare",
    "summarize",
]

HEARTBEAT_PERIOD = 1.0


class MavlinkEvent(NamedTuple):
    """One MAVLink message on the ground link (a named tuple: the link makes one per
    message, and a tuple is made in a third of a frozen dataclass's time)."""

    direction: str  # "tx" (ground -> vehicle) or "rx" (vehicle -> ground)
    name: str  # message name, e.g. "ATTITUDE"
    msg_id: int
    sim_time: float  # [s] vehicle time: the message's time_boot_ms, else the latest seen; NaN
    wall_time: float  # [s] time.time()
    raw: bytes  # the MAVLink 2 frame as on the wire
    message: object  # the pymavlink message object (``.to_dict()`` gives its fields)


class FlightObserver:
    """The hooks a recorder can implement (all optional; this base class does nothing)."""

    def on_mavlink(self, event: MavlinkEvent) -> None: ...

    def on_telemetry(self, state: TelemetryState) -> None: ...

    def on_flight_start(self, plan, info: dict) -> None: ...

    def on_flight_end(self, result: FlightResult) -> None: ...


class GroundLink:
    """A ground station for one SITL vehicle at ``host:port``.

    ``observers``: objects with any of the :class:`FlightObserver` hooks. ``dt``: the
    vehicle's step [s], needed to read its exact (TUNNEL) records before :meth:`fly` (which
    sets it from the plan); without it, telemetry records come from the float32 fields.
    ``signing_key``: the 32-byte MAVLink 2 signing key (see
    :func:`~suav_sitl.sitl.link.signing_key`); the link then signs what it sends and
    refuses unsigned frames.
    """

    def __init__(
        self,
        port: int,
        host: str = HOST,
        system: int = GROUND_SYSTEM,
        component: int = GROUND_COMPONENT,
        observers: list | None = None,
        dt: float | None = None,
        signing_key: bytes | None = None,
    ):
        self.link = UdpLink.client(port, system, component, host)
        if signing_key is not None:
            self.link.sign(signing_key)
        self.link.observers.append(self._on_frame)
        self.system, self.component = system, component
        self.observers: list = list(observers or [])
        self.collector = TelemetryCollector(dt)
        self.statustexts: list[str] = []
        self.reached: list[int] = []
        self.heartbeat = None
        self.messages: dict[str, object] = {}  # the latest message of each type
        self.counts: dict[str, int] = {}  # messages received, by type
        self.sim_time = math.nan
        self._unread: deque = deque()
        self._next_heartbeat = 0.0

    @property
    def states(self) -> list[TelemetryState]:
        """The vehicle's telemetry records, one per step time, in order."""
        return self.collector.states

    @property
    def completions(self) -> int:
        """Complete records received, repeats included."""
        return self.collector.completions

    @property
    def dt(self) -> float | None:
        """The vehicle's step [s], to read its exact records (:meth:`fly` sets it)."""
        return self.collector.dt

    @dt.setter
    def dt(self, value: float | None) -> None:
        self.collector.dt = value

    # -- hooks -----------------------------------------------------------------------------
    def add_observer(self, observer) -> None:
        """Register an object with any of the :class:`FlightObserver` methods."""
        self.observers.append(observer)

    def notify(self, method: str, *args) -> None:
        """Call hook ``method`` of each observer; one that raises is removed, with a warning."""
        for observer in list(self.observers):
            hook = getattr(observer, method, None)
            if hook is None:
                continue
            try:
                hook(*args)
            except Exception as error:  # noqa: BLE001 - an observer must not crash a flight
                warnings.warn(
                    f"flight observer {observer!r} failed in {method}: {error!r}; removed",
                    stacklevel=2,
                )
                self.observers.remove(observer)

    def _on_frame(self, direction: str, message, raw: bytes, address) -> None:
        if not self.observers:
            return
        stamp = getattr(message, "time_boot_ms", None)
        # time_boot_ms is the vehicle's step time, also in our roll commands (the step they fly)
        sim_time = stamp / 1000.0 if stamp is not None else self.sim_time
        event = MavlinkEvent(
            direction, message.get_type(), message.get_msgId(), sim_time, time.time(), raw, message
        )
        self.notify("on_mavlink", event)

    # -- plumbing --------------------------------------------------------------------------
    def close(self) -> None:
        self.link.close()

    def __enter__(self) -> GroundLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def send(self, message) -> None:
        self.link.send(message)

    def _for_us(self, message) -> bool:
        if (message.get_srcSystem(), message.get_srcComponent()) != (
            VEHICLE_SYSTEM,
            VEHICLE_COMPONENT,
        ):
            return False
        target = getattr(message, "target_system", None)
        if target not in (None, 0, self.system):
            return False
        target = getattr(message, "target_component", None)
        return target in (None, 0, self.component)

    def pump(self, timeout: float = 0.0) -> list:
        """Read what arrives within ``timeout`` [s], keep the telemetry, send our heartbeat.
        Returns the vehicle's messages meant for us."""
        now = time.monotonic()
        if now >= self._next_heartbeat:
            self._next_heartbeat = now + HEARTBEAT_PERIOD
            self.send(
                mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3
                )
            )
        out = []
        for message, _address in self.link.receive(timeout):
            if not self._for_us(message):
                continue
            self._absorb(message)
            out.append(message)
        return out

    def wait_for(self, match: Callable, timeout: float):
        """Pump until a message for which ``match(message)`` is true; None on timeout.

        Messages that arrived with the match but after it are kept for the next call.
        """
        deadline = time.monotonic() + timeout
        while True:
            while self._unread:
                message = self._unread.popleft()
                if match(message):
                    return message
            remaining = deadline - time.monotonic()
            batch = self.pump(max(0.0, min(remaining, 0.05)))
            self._unread.extend(batch)
            if not batch and remaining <= 0:
                return None

    def idle(self, seconds: float) -> None:
        """Keep the link going (heartbeat, telemetry) for ``seconds``."""
        deadline = time.monotonic() + seconds
        while (remaining := deadline - time.monotonic()) > 0:
            self._unread.extend(self.pump(min(remaining, 0.05)))
            while len(self._unread) > 1000:
                self._unread.popleft()

    def _absorb(self, message) -> None:
        kind = message.get_type()
        self.messages[kind] = message
        self.counts[kind] = self.counts.get(kind, 0) + 1
        stamp = getattr(message, "time_boot_ms", None)
        if stamp is not None:
            self.sim_time = stamp / 1000.0
        if kind == "HEARTBEAT":
            self.heartbeat = message
        elif kind == "STATUSTEXT":
            self.statustexts.append(message.text)
        elif kind == "MISSION_ITEM_REACHED":
            self.reached.append(int(message.seq))
        elif (state := self.collector.absorb(message)) is not None:
            self.notify("on_telemetry", state)

    def connect(self, timeout: float = 10.0):
        """Wait for the vehicle's HEARTBEAT (sending ours); raises :class:`LinkError`."""
        deadline = time.monotonic() + timeout
        message = None
        while message is None and (remaining := deadline - time.monotonic()) > 0:
            self._next_heartbeat = 0.0  # say hello again (the vehicle answers new peers)
            message = self.wait_for(lambda m: m.get_type() == "HEARTBEAT", min(remaining, 0.2))
        if message is None:
            raise LinkError(f"no vehicle answered on UDP {self.link.peer[0]}:{self.link.peer[1]}")
        return message

    # -- commands, missions, flights (see their modules) -----------------------------------
    def command(self, command: int, *params: float, timeout: float = COMMAND_TIMEOUT) -> int:
        """Send COMMAND_LONG (retrying) and return the COMMAND_ACK result.

        The commands the link sends are idempotent (a mode, arming), so it sends one up to
        :data:`COMMAND_ROUNDS` x :data:`~suav_sitl.sitl.ground_commands.COMMAND_RETRIES`
        times, each retransmission with its confirmation one higher: on a link that loses
        30 % of the datagrams each way, one attempt in two is answered.
        """
        attempts = COMMAND_ROUNDS * ground_commands.COMMAND_RETRIES
        return ground_commands.command(self, command, *params, timeout=timeout, attempts=attempts)

    def set_mode(self, mode: str) -> None:
        ground_commands.set_mode(self, mode)

    def arm(self) -> None:
        ground_commands.arm(self, True)

    def disarm(self) -> None:
        ground_commands.arm(self, False)

    def send_roll(self, bank: float, time_boot_ms: int) -> None:
        """SET_ATTITUDE_TARGET with the roll ``bank`` [rad] (rates and throttle ignored)."""
        self.send(ground_commands.roll_message(bank, time_boot_ms))

    def upload_mission(self, items: list[MissionItem]) -> int:
        """Upload ``items`` by the mission protocol; returns how many messages were resent.

        Each request is answered with the item it asks for; on a timeout the last message is
        sent again, for as long as the vehicle answers and the upload gets further (see
        :mod:`~suav_sitl.sitl.ground_mission`), and an upload the vehicle cancels is started
        again. Raises :class:`LinkError` when it does not succeed.
        """
        return ground_mission.upload(self, items)

    def download_mission(self) -> list[MissionItem]:
        """Download the vehicle's mission (MISSION_REQUEST_LIST, then each item)."""
        return ground_mission.download(self)

    def clear_mission(self) -> None:
        ground_mission.clear(self)

    def fly(
        self,
        plan,
        speed: float | None = None,
        upload: bool = True,
        guidance: str = "track",
        gains=None,
        prepared: ground_flight.FlightPreparation | None = None,
    ) -> FlightResult:
        """Fly ``plan`` (lockstep when ``speed`` is None, else N times real time) with the
        ``guidance`` mode (see :mod:`suav_sitl.guidance`) and its L1 ``gains``;
        ``prepared``: the flight's ``ground_flight.prepare``, made before (e.g. while the
        vehicle boots), else made here."""
        return ground_flight.fly(
            self, plan, speed, upload, guidance=guidance, gains=gains, prepared=prepared
        )
