"""The simulated aircraft: the planner's 3-DOF dynamics and energy, modes and mission guidance.

The vehicle flies with the very functions the planner's rollout uses
(:func:`suav_sitl.dynamics.sample` and :func:`suav_sitl.dynamics.advance`), one step dT at a
time, with the sun and sky evaluated at t_k = k dT exactly as
:func:`suav_sitl.dynamics.solar_timeline` does, and the scenario's wind of each step
(:class:`suav_sitl.wind.WindTimeline`: steady wind, turbulence and gust). In still air (or a
steady wind) flying a plan's bank sequence therefore gives back the plan's own samples.

Where the bank of a step comes from:

- ``GUIDED``: the last roll command (SET_ATTITUDE_TARGET), unless the vehicle is in its
  roll-command failsafe, when its mission guidance flies;
- ``AUTO``: the mission guidance;
- ``LOITER``: a clockwise circle of ``WP_LOITER_RAD`` about where the mode was entered;
- ``RTL``: back to the flight's start (the home position) and a circle about it, at the
  flight height (the 3-DOF model flies level, so ArduPlane's RTL altitude does not apply);
- ``MANUAL``: wings level.

Every bank is clamped to min(phi_max, LIM_ROLL_CD). The mission guidance follows the legs
between navigation items with ArduPlane's L1 law (:mod:`suav_sitl.guidance.l1`, gains
``NAVL1_PERIOD`` and ``NAVL1_DAMPING``) on the ground velocity the last step flew (heading and
airspeed plus that step's wind), its lateral acceleration turned into a bank by eq. 29; it
loiters about the last item once the mission is done (or about where it is, without a
mission), with a look-ahead and a first-order heading loop. Mission progress (the current
item and MISSION_ITEM_REACHED) is tracked in every mode, so a failsafe rejoins the mission
where the aircraft is.

The vehicle knows nothing of MAVLink sockets; :mod:`suav_sitl.sitl.server` drives it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from suav_sitl import dynamics
from suav_sitl.buildings import as_arrays
from suav_sitl.guidance import l1
from suav_sitl.scenario import Scenario
from suav_sitl.sitl.mav import (
    MODE_AUTO,
    MODE_GUIDED,
    MODE_LOITER,
    MODE_MANUAL,
    MODE_RTL,
    mavlink,
)
from suav_sitl.sitl.mission import GLOBAL_FRAMES, MissionItem, geodetic_to_local
from suav_sitl.ufuncs import build
from suav_sitl.wind import WindTimeline

#: Heading-loop time constant [s] and look-ahead time [s] of the loiter guidance.
GUIDANCE_TAU = 1.0
LOOKAHEAD_TIME = 2.5
#: Steps of sun and sky computed at a time.
_SUN_CHUNK = 2048

#: Mission commands the guidance flies to (the others are passed over).
NAV_COMMANDS = frozenset(
    {
        mavlink.MAV_CMD_NAV_WAYPOINT,
        mavlink.MAV_CMD_NAV_LOITER_UNLIM,
        mavlink.MAV_CMD_NAV_LOITER_TURNS,
        mavlink.MAV_CMD_NAV_LOITER_TIME,
        mavlink.MAV_CMD_NAV_LAND,
        mavlink.MAV_CMD_NAV_TAKEOFF,
        mavlink.MAV_CMD_NAV_LOITER_TO_ALT,
    }
)


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


@dataclass
class Parameter:
    name: str
    value: float
    minimum: float
    maximum: float
    writable: bool
    description: str


class Parameters:
    """The vehicle's small parameter set, in a fixed order (the PARAM protocol's index)."""

    def __init__(self, scenario: Scenario, speedup: float):
        aircraft = scenario.aircraft
        limit_cd = math.degrees(aircraft.max_bank) * 100.0
        turn_radius = float(dynamics.turn_radius(aircraft.max_bank, aircraft.speed))
        self._items = [
            Parameter(
                "LIM_ROLL_CD",
                limit_cd,
                100.0,
                limit_cd,
                True,
                "roll limit [cdeg], at most the scenario's phi_max",
            ),
            Parameter(
                "WP_RADIUS",
                float(scenario.flight.arrival_radius),
                0.5,
                1000.0,
                True,
                "waypoint acceptance radius [m]",
            ),
            Parameter(
                "WP_LOITER_RAD",
                float(max(60.0, math.ceil(1.5 * turn_radius))),
                math.ceil(turn_radius),
                10000.0,
                True,
                "loiter radius [m] after the mission or without one",
            ),
            Parameter(
                "FS_ROLL_TIMEOUT",
                1.0,
                0.1,
                60.0,
                True,
                "roll-command failsafe timeout [s]",
            ),
            Parameter(
                l1.PERIOD_PARAM,
                l1.DEFAULT_PERIOD,
                1.0,
                60.0,
                True,
                "L1 period [s] of the mission guidance and the ground's track mode",
            ),
            Parameter(
                l1.DAMPING_PARAM,
                l1.DEFAULT_DAMPING,
                0.6,
                1.0,
                True,
                "L1 damping [-] of the mission guidance and the ground's track mode",
            ),
            Parameter(
                "BATT_CAPACITY",
                0.0,
                0.0,
                1e9,
                True,
                "storage capacity [J] for battery_remaining; 0 = unknown",
            ),
            Parameter(
                "AIRSPEED_CRUISE",
                float(aircraft.speed),
                float(aircraft.speed),
                float(aircraft.speed),
                False,
                "airspeed [m/s] (the scenario's, read-only)",
            ),
            Parameter("SIM_SPEEDUP", float(speedup), 0.0, 1e6, False, "0 = lockstep (read-only)"),
            Parameter("SYSID_THISMAV", 1.0, 1.0, 1.0, False, "MAVLink system id (read-only)"),
        ]
        self._index = {p.name: i for i, p in enumerate(self._items)}

    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self):
        return iter(self._items)

    def __getitem__(self, name: str) -> float:
        return self._items[self._index[name]].value

    def index(self, name: str) -> int:
        return self._index.get(name, -1)

    def by_index(self, index: int) -> Parameter | None:
        return self._items[index] if 0 <= index < len(self._items) else None

    def by_name(self, name: str) -> Parameter | None:
        index = self._index.get(name)
        return None if index is None else self._items[index]

    def set(self, name: str, value: float) -> bool:
        """Set a writable parameter within its range; False (and unchanged) otherwise."""
        parameter = self.by_name(name)
        if parameter is None or not parameter.writable:
            return False
        value = float(value)
        if not math.isfinite(value) or not parameter.minimum <= value <= parameter.maximum:
            return False
        parameter.value = value
        return True


# --------------------------------------------------------------------------------------------
# The vehicle
# --------------------------------------------------------------------------------------------


@dataclass
class NavPoint:
    """A mission item the guidance flies to, in the local frame."""

    seq: int
    x: float
    y: float
    loiter: bool  # stay here (MAV_CMD_NAV_LOITER_UNLIM)
    clockwise: bool = True


@dataclass
class StepEvents:
    """What happened to the mission in one step."""

    reached: list[int] = field(default_factory=list)
    current_changed: bool = False
    completed: bool = False


class Vehicle:
    """The aircraft's state, mode, mission and the step that flies it."""

    def __init__(self, scenario: Scenario, speedup: float = 1.0):
        # The formulas the step and its telemetry call from Python, built before the first
        # step rather than on it (a realtime flight must not stall on its first tick).
        build(dynamics.clamp_bank, dynamics.wrap_angle, dynamics.turn_rate)
        build(dynamics.bank_for_turn_rate, dynamics.turn_radius)
        self.scenario = scenario
        self.buildings = as_arrays(scenario.buildings)
        self.params = Parameters(scenario, speedup)
        self.state = dynamics.initial_state(scenario)
        self.armed = False
        self.mode = MODE_MANUAL
        self.roll_command = 0.0
        self.failsafe = False
        self.mission: tuple[MissionItem, ...] = ()
        self.nav: dict[int, NavPoint] = {}
        self.current = 0
        self.leg_start = (self.state.x, self.state.y)
        self.mission_complete = False
        self.loiter_center: tuple[float, float] | None = None
        self.circle_center: tuple[float, float] | None = None  # of LOITER and RTL
        self._sun_start = -1
        self._sun = None
        self._sky = None
        self.winds = WindTimeline(scenario)
        self.command = 0.0  # the bank command of the current record, before the limit
        self.record = self._sample(self.state, 0.0)

    # -- properties ------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        return self.scenario.flight.dt

    @property
    def time(self) -> float:
        """Time of the current record, t_k [s] since departure."""
        return float(self.record["t"])

    @property
    def bank_limit(self) -> float:
        """min(phi_max, LIM_ROLL_CD) [rad]."""
        limit = math.radians(self.params["LIM_ROLL_CD"] / 100.0)
        return min(self.scenario.aircraft.max_bank, limit)

    @property
    def guidance_active(self) -> bool:
        """True when the mission guidance, not a roll command, chooses the bank."""
        return self.mode == MODE_AUTO or (self.mode == MODE_GUIDED and self.failsafe)

    # -- sun and sky at t_k (as dynamics.solar_timeline computes them) ----------------------
    def _sun_and_sky(self, k: int):
        if self._sun is None or not self._sun_start <= k < self._sun_start + _SUN_CHUNK:
            self._sun_start = k
            steps = np.arange(k, k + _SUN_CHUNK)
            self._sun, self._sky = dynamics.sun_and_sky(self.scenario, steps * self.dt)
        i = k - self._sun_start
        return self._sun[i], self._sky[i]

    def _sample(self, state: dynamics.AircraftState, bank: float) -> dict:
        sun, sky = self._sun_and_sky(state.k)
        wind = self.winds.at(state.k)
        return dynamics.sample(self.scenario, state, bank, sun, sky, self.buildings, wind)

    # -- flying ----------------------------------------------------------------------------
    def enter_mode(self, mode: int) -> None:
        """Switch to ``mode``, noting the circle that LOITER (where the aircraft is) or RTL
        (the flight's start, the home position) flies about."""
        self.mode = mode
        if mode == MODE_LOITER:
            self.circle_center = (self.state.x, self.state.y)
        elif mode == MODE_RTL:
            start = self.scenario.flight.start
            self.circle_center = (float(start[0]), float(start[1]))
        else:
            self.circle_center = None

    def command_bank(self) -> float:
        """The bank [rad] this step flies, before the limit."""
        if self.mode in (MODE_LOITER, MODE_RTL) and self.circle_center is not None:
            return self._loiter_bank(self.circle_center, True)
        if self.guidance_active:
            return self.guidance_bank()
        if self.mode == MODE_GUIDED:
            return self.roll_command
        return 0.0

    def step(self) -> StepEvents:
        """Fly one step dT: update the mission progress, choose and clamp the bank, record
        the step (``self.record``: state k with its bank, power and shadow) and advance."""
        events = self.update_progress()
        self.command = self.command_bank()
        bank = float(dynamics.clamp_bank(self.command, self.bank_limit))
        sun, sky = self._sun_and_sky(self.state.k)
        wind = self.winds.at(self.state.k)
        self.record, self.state = dynamics.fly_step(
            self.scenario, self.state, bank, sun, sky, self.buildings, wind
        )
        return events

    def preview(self) -> dict:
        """Re-record the current state with the bank it would fly now, without flying.

        While the clock stands still (disarmed, before the first step), this keeps the
        reported record equal to the one the next step will fly.
        """
        self.command = self.command_bank()
        bank = float(dynamics.clamp_bank(self.command, self.bank_limit))
        self.record = self._sample(self.state, bank)
        return self.record

    # -- mission ---------------------------------------------------------------------------
    def set_mission(self, items: tuple[MissionItem, ...]) -> None:
        """Replace the mission (an accepted upload) and restart it from item 0."""
        self.mission = tuple(items)
        self.nav = {}
        scenario = self.scenario
        for item in self.mission:
            if item.command in NAV_COMMANDS and item.frame in GLOBAL_FRAMES:
                x, y, _ = geodetic_to_local(scenario, item.latitude_deg, item.longitude_deg, 0.0)
                loiter = item.command == mavlink.MAV_CMD_NAV_LOITER_UNLIM
                self.nav[item.seq] = NavPoint(
                    item.seq, float(x), float(y), loiter, clockwise=item.param3 >= 0
                )
        self.set_current(0)

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current item (the leg starts where the aircraft is)."""
        if self.mission and not 0 <= seq < len(self.mission):
            return False
        self.current = seq if self.mission else 0
        self.leg_start = (self.state.x, self.state.y)
        self.mission_complete = not self.mission
        self.loiter_center = None
        return True

    def clear_mission(self) -> None:
        self.mission = ()
        self.nav = {}
        self.set_current(0)

    def _target(self) -> NavPoint | None:
        """The next item to fly to, skipping items the guidance does not fly."""
        while self.current < len(self.mission) and self.current not in self.nav:
            self.current += 1
        if self.current >= len(self.mission):
            return None
        return self.nav[self.current]

    def update_progress(self) -> StepEvents:
        """Advance the current item when the aircraft reaches or passes it."""
        events = StepEvents()
        if not self.armed or self.mission_complete or not self.mission:
            return events
        before = self.current
        for _ in range(len(self.mission) + 1):
            target = self._target()
            if target is None:
                self.mission_complete = True
                self.current = max(len(self.mission) - 1, 0)
                events.completed = True
                break
            if target.loiter or not self._reached(target):
                break
            events.reached.append(target.seq)
            self.leg_start = (target.x, target.y)
            if self.current + 1 >= len(self.mission):
                self.mission_complete = True
                events.completed = True
                break
            self.current += 1
        events.current_changed = self.current != before
        return events

    def _reached(self, target: NavPoint) -> bool:
        x, y = self.state.x, self.state.y
        if math.hypot(target.x - x, target.y - y) <= self.params["WP_RADIUS"]:
            return True
        ax, ay = self.leg_start
        ux, uy = target.x - ax, target.y - ay
        length = math.hypot(ux, uy)
        if length <= 1e-9:
            return True
        along = ((x - ax) * ux + (y - ay) * uy) / length
        return along >= length  # passed the waypoint's perpendicular

    # -- guidance --------------------------------------------------------------------------
    def guidance_bank(self) -> float:
        """Bank [rad] that follows the current leg by the L1 law (or loiters), by eq. 29."""
        speed = self.scenario.aircraft.speed
        x, y, heading = self.state.x, self.state.y, self.state.heading
        target = None if self.mission_complete else self._target()
        if target is None or target.loiter:
            if target is not None:
                center, clockwise = (target.x, target.y), target.clockwise
            else:
                last = self.nav.get(self.current) if self.mission else None
                if last is not None:
                    center = (last.x, last.y)
                else:
                    if self.loiter_center is None:
                        self.loiter_center = (x, y)
                    center = self.loiter_center
                clockwise = True
            return self._loiter_bank(center, clockwise)
        wind = (self.record["wind_north"], self.record["wind_east"])
        v_north = speed * math.cos(heading) + wind[0]
        v_east = speed * math.sin(heading) + wind[1]
        gains = l1.L1Gains(self.params[l1.PERIOD_PARAM], self.params[l1.DAMPING_PARAM])
        target_xy = (target.x, target.y)
        accel = l1.line_acceleration(x, y, v_north, v_east, self.leg_start, target_xy, gains)
        return l1.bank_for_acceleration(accel)

    def _loiter_bank(self, center: tuple[float, float], clockwise: bool) -> float:
        speed = self.scenario.aircraft.speed
        radius = self.params["WP_LOITER_RAD"]
        x, y, heading = self.state.x, self.state.y, self.state.heading
        dx, dy = x - center[0], y - center[1]
        distance = math.hypot(dx, dy)
        bearing = math.atan2(dy, dx)  # from the centre, as a heading
        sign = 1.0 if clockwise else -1.0
        lookahead = LOOKAHEAD_TIME * speed
        # Tangent heading, bent toward the circle by the radial error.
        desired = bearing + sign * (math.pi / 2 + math.atan((distance - radius) / lookahead))
        error = float(dynamics.wrap_angle(desired - heading))
        rate = sign * speed / radius + error / GUIDANCE_TAU
        return float(dynamics.bank_for_turn_rate(rate, speed))
