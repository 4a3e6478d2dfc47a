"""The ground link's flight loop: fly a plan in GUIDED with a guidance mode, collect the steps.

Each roll command k comes from the guidance mode (:mod:`suav_sitl.guidance`: ``track``,
``reactive`` or ``open-loop``) at the aircraft's state k, until the mode is done (arrival or
its step cap); the last command is 0, as the plan's last record has it. A closed-loop flight
may so run more or fewer steps than the plan.

- lockstep (``speed=None``): roll command k carries ``time_boot_ms`` = t_k and flies exactly
  step k; the link waits for that step's telemetry before it sends the next one, and repeats
  a command whose telemetry does not come (the vehicle flies a repeat only once). Record k-1
  (state k-1, its bank, power and wind, exact) gives state k =
  :func:`suav_sitl.dynamics.advance` (state k-1, record k-1) exactly, so the mode sees the
  true state. For the flight the link asks the vehicle (SET_MESSAGE_INTERVAL) for only
  what makes an exact record at every step (:data:`LOCKSTEP_EVERY_STEP`); the rest of the
  telemetry comes at the usual 10 Hz of wall time (:data:`LOCKSTEP_OTHERS`) meanwhile, and
  the vehicle's defaults are restored after the flight.
- realtime (``speed=N``, 1 for real time): command k, stamped with t_k, leaves a little
  before the vehicle flies step k on its own clock (every dT / N seconds of wall time); the
  vehicle holds it until step k. The mode sees an estimate of state k: the latest record
  advanced exactly one step, then propagated (:func:`suav_sitl.dynamics.step_pose`) over
  the commands sent since, in that record's wind.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from suav_sitl import dynamics
from suav_sitl.guidance import L1Gains, make_guidance
from suav_sitl.sitl.flight_result import FlightResult, compare
from suav_sitl.sitl.ground_commands import set_intervals
from suav_sitl.sitl.ground_telemetry import TelemetryState
from suav_sitl.sitl.link import LinkError
from suav_sitl.sitl.mav import mavlink, quaternion_roll, roll_quaternion
from suav_sitl.sitl.mission import Mission, mission_from_plan
from suav_sitl.sitl.telemetry import TELEMETRY_IDS, TELEMETRY_PERIOD

if TYPE_CHECKING:
    from suav_sitl.guidance import Guidance
    from suav_sitl.scenario import Scenario
    from suav_sitl.sitl.ground import GroundLink

# Lockstep: how long to wait for a step's telemetry before repeating its command, and how
# often. A repeat flies nothing and brings the step's telemetry again (the parts add up), so
# repeats are cheap; they come well inside the vehicle's FS_ROLL_TIMEOUT (1 s), so that a
# lossy link (30 % each way) never goes quiet long enough for the vehicle's watchdog to fly
# steps on the wall clock. 3 s in all, as before.
STEP_TIMEOUT = 0.1  # [s]
STEP_RETRIES = 30
PREVIEW_OFFSET = 1e-3  # [rad] lockstep: the pre-arming roll differs from step 0's by this
REALTIME_LEAD = 0.02  # [s] of wall time: realtime roll commands leave this much early ...
REALTIME_LEAD_STEPS = 10  # ... but at most this many steps (the vehicle holds them till due)
#: Lockstep: the telemetry each step needs (its exact TUNNEL records and GLOBAL_POSITION_INT,
#: see :data:`suav_sitl.sitl.ground_telemetry.EXACT_SET`) ...
LOCKSTEP_EVERY_STEP = frozenset(
    {mavlink.MAVLINK_MSG_ID_TUNNEL, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT}
)
#: ... and the rest of the telemetry set, asked for at 10 Hz of wall time [us] meanwhile.
LOCKSTEP_OTHERS = dict.fromkeys(
    sorted(TELEMETRY_IDS - LOCKSTEP_EVERY_STEP), round(TELEMETRY_PERIOD * 1e6)
)


class _Pilot:
    """The guidance mode and what the ground knows: the state of the next step, its wind."""

    def __init__(self, plan, guidance: str, gains: L1Gains | None):
        self.scenario = plan.scenario
        reference = wire_path(plan, self.scenario) if guidance == "track" else None
        self.mode: Guidance = make_guidance(guidance, plan, self.scenario, gains, reference)
        self.state = dynamics.initial_state(self.scenario)
        self.wind: tuple[float, float] | None = None
        self.sent: list[float] = []  # the commands of steps 0, 1, ...

    def start_at(self, record: TelemetryState) -> None:
        """Start from the vehicle's state as its record tells it (a second flight starts
        where the first one ended)."""
        values = record.values
        self.state = dynamics.AircraftState(
            0, values["x"], values["y"], values["heading"], values["energy"]
        )

    def command(self, k: int) -> tuple[float, bool]:
        """(bank [rad] of step k, whether it is the last: 0 once the mode is done)."""
        if self.mode.done(self.state, k):
            bank, last = 0.0, True
        else:
            bank, last = self.mode.bank(self.state, k, self.wind), False
            bank = float(dynamics.clamp_bank(bank, self.scenario.aircraft.max_bank))
        self.sent.append(bank)
        return bank, last

    def observe(self, record: TelemetryState, m: int, k: int) -> None:
        """Know state k from record m (m < k) and the commands sent for steps m+1 .. k-1."""
        values = record.values
        state = dynamics.AircraftState(
            m, values["x"], values["y"], values["heading"], values["energy"]
        )
        state = dynamics.advance(self.scenario, state, values)
        wind = (values["wind_north"], values["wind_east"])
        speed, dt = self.scenario.aircraft.speed, self.scenario.flight.dt
        x, y, heading = state.x, state.y, state.heading
        for bank in self.sent[m + 1 : k]:
            x, y, heading = dynamics.step_pose(x, y, heading, bank, speed, dt, *wind)
        self.state = dynamics.AircraftState(k, x, y, heading, state.energy)
        self.wind = wind

    def propagate(self, k: int) -> None:
        """Know state k without a record yet: the sent commands in the steady wind."""
        steady = self.scenario.wind
        speed, dt = self.scenario.aircraft.speed, self.scenario.flight.dt
        state = self.state
        x, y, heading = state.x, state.y, state.heading
        for bank in self.sent[state.k : k]:
            x, y, heading = dynamics.step_pose(
                x, y, heading, bank, speed, dt, steady.north, steady.east
            )
        self.state = dynamics.AircraftState(k, x, y, heading, state.energy)


def wire_roll(bank: float) -> float:
    """The roll [rad] the vehicle reads from a roll command of ``bank``: its quaternion
    travels as float32."""
    return quaternion_roll(np.float32(roll_quaternion(bank)))


def wire_path(plan, scenario: Scenario) -> dict[str, np.ndarray]:
    """The path the plan's banks fly on the vehicle, as they arrive (:func:`wire_roll`), in
    the plan's steady wind: what ``track`` corrects against, so that in the plan's air its
    correction is exactly zero and the flight is the plan's bank sequence."""
    steady = replace(scenario.wind, turbulence="none", gust=None)
    banks = [wire_roll(bank) for bank in plan.bank[:-1]]
    return dynamics.fly_banks(scenario.with_changes(wind=steady), np.asarray(banks))


@dataclass
class FlightPreparation:
    """What a flight of ``plan`` needs before it reaches the vehicle: the mission to upload
    (None: no upload) and the pilot, its guidance built (and the compiled code it calls
    loaded, about a second in a fresh process). Made by :func:`prepare`, for one flight."""

    plan: object
    guidance: str
    mission: Mission | None
    pilot: _Pilot


def prepare(
    plan, guidance: str = "track", gains: L1Gains | None = None, upload: bool = True
) -> FlightPreparation:
    """Prepare a flight of ``plan`` (see :func:`fly`), e.g. while the vehicle boots."""
    mission = mission_from_plan(plan) if upload else None
    return FlightPreparation(plan, guidance, mission, _Pilot(plan, guidance, gains))


def fly(
    link: GroundLink,
    plan,
    speed: float | None = None,
    upload: bool = True,
    guidance: str = "track",
    gains: L1Gains | None = None,
    prepared: FlightPreparation | None = None,
) -> FlightResult:
    """Fly ``plan`` with ``guidance`` (lockstep when ``speed`` is None, else N times real
    time); ``gains`` are the ``track`` mode's L1 gains (default: the vehicle's defaults).
    ``prepared``: the flight's :func:`prepare` (its mission, guidance and gains stand in for
    ``upload``, ``guidance`` and ``gains``), made before and used once."""
    if prepared is None:
        prepared = prepare(plan, guidance, gains, upload)
    elif prepared.plan is not plan or prepared.guidance != guidance or prepared.pilot.sent:
        raise ValueError("a flight preparation serves one flight of its own plan and guidance")
    if prepared.mission is not None:
        link.upload_mission(prepared.mission.wire_items())
    pilot = prepared.pilot
    dt = float(plan.scenario.flight.dt)
    link.dt = dt
    collector = link.collector
    if speed is None:
        set_intervals(link, LOCKSTEP_OTHERS)
    link.set_mode("GUIDED")
    # The first roll goes before arming, so step 0 already flies its bank; in lockstep its
    # answer tells the vehicle's current step n0.
    first, _ = pilot.command(0)
    pilot.sent.clear()
    # In lockstep the vehicle's record of step 0 is stamped t_0 before and after it flies;
    # a preview roll that differs tells the two apart (the tick flies step 0 with ``first``).
    preview = first if speed is not None else first + PREVIEW_OFFSET
    n0 = _current_step(link, preview, dt, lockstep=speed is None)
    pilot.start_at(collector.states[-1])

    def stamp(k: int) -> int:
        return round((n0 + k) * dt * 1000.0)

    # From here on, records from step n0 count as new ones: observers see each step of
    # the flight once, even the first, whose time the pre-flight records share.
    collector.last_ms = stamp(0) - 1
    first_state = len(collector.states)
    info = {
        "speed": speed,
        "steps": len(plan.t),
        "dt": dt,
        "first_step": n0,
        "guidance": guidance,
    }
    link.notify("on_flight_start", plan, info)
    link.arm()
    start = time.monotonic()
    if speed is None:
        repeats = _fly_lockstep(link, pilot, stamp)
    else:
        repeats = 0
        _fly_realtime(link, pilot, stamp, n0, dt / speed, start)
    wall = time.monotonic() - start
    link.disarm()
    if speed is None:
        set_intervals(link, dict.fromkeys(LOCKSTEP_OTHERS, 0))
    last = stamp(len(pilot.sent) - 1)
    flown = [
        _shifted(s, n0 * dt)
        for s in collector.states[first_state:]
        if stamp(0) <= round(s.t * 1000.0) <= last
    ]
    result = compare(
        plan,
        flown,
        speed=speed,
        wall_time=wall,
        steps_sent=len(pilot.sent),
        repeats=repeats,
        info=info,
        guidance=guidance,
    )
    link.notify("on_flight_end", result)
    return result


def _fly_lockstep(link: GroundLink, pilot: _Pilot, stamp) -> int:
    """Fly step by step, each command from the record before it; returns the repeats."""
    collector = link.collector
    repeats, k = 0, 0
    while True:
        bank, last = pilot.command(k)
        repeats += _lockstep_step(link, bank, stamp(k), k)
        if last:
            return repeats
        pilot.observe(collector.states[-1], k, k + 1)
        k += 1


def _current_step(link: GroundLink, bank: float, dt: float, lockstep: bool) -> int:
    """Send the first roll command and learn the vehicle's current step index."""
    collector = link.collector
    timeout = STEP_TIMEOUT if lockstep else 4 * STEP_TIMEOUT

    def taken(done: int) -> bool:
        # A record made after the vehicle took this roll (when it tells its command).
        if collector.completions <= done:
            return False
        last = collector.states[-1]
        return not last.exact or abs(last.bank_command - bank) <= 1e-5

    for _ in range(STEP_RETRIES + 1):
        done = collector.completions
        link.send_roll(bank, 0)
        if link.wait_for(lambda m, done=done: taken(done), timeout):
            return int(round(collector.states[-1].t / dt))
    raise LinkError("no telemetry came back from the vehicle")


def _lockstep_step(link: GroundLink, bank: float, stamp: int, k: int) -> int:
    """Fly one lockstep step; returns how many times the command had to be repeated."""
    collector = link.collector
    command = wire_roll(bank)
    for attempt in range(STEP_RETRIES + 1):
        done = collector.completions
        link.send_roll(bank, stamp)

        def answered(_message, done=done) -> bool:
            # The step's own record: exact, and flown with this command (not a record of
            # the same time from before the step, the preview of step 0 on a lossy link).
            if collector.completions <= done or collector.last_ms != stamp:
                return False
            last = collector.states[-1]
            return last.exact and abs(last.bank_command - command) <= 1e-5

        if link.wait_for(answered, STEP_TIMEOUT) is not None:
            return attempt
    raise LinkError(f"the vehicle stopped answering at step {k}")


def _fly_realtime(
    link: GroundLink, pilot: _Pilot, stamp, n0: int, step_wall: float, start: float
) -> None:
    """Send each roll command a little before its step, from the latest record propagated
    to that step, then wait for the last step."""
    lead = min(max(1, math.ceil(REALTIME_LEAD / step_wall)), REALTIME_LEAD_STEPS)
    states = link.collector.states
    dt_ms = stamp(1) - stamp(0)
    k = 0
    while True:
        due = start + (k - lead) * step_wall
        while (remaining := due - time.monotonic()) > 0:
            link.pump(min(remaining, 0.05))
        m = _latest_step(states, stamp(0), dt_ms, k)
        if m is None:
            pilot.propagate(k)
        else:
            pilot.observe(states[-1], m, k)
        bank, last = pilot.command(k)
        link.send_roll(bank, stamp(k))
        if last:
            break
        k += 1
    deadline = time.monotonic() + 2.0 + 2 * step_wall
    while time.monotonic() < deadline:
        if states and round(states[-1].t * 1000.0) >= stamp(k):
            break
        link.pump(0.02)


def _latest_step(states: list[TelemetryState], first_ms: int, dt_ms: int, k: int) -> int | None:
    """The flight step m < k of the latest record, or None before the flight's first."""
    if not states:
        return None
    m = round((round(states[-1].t * 1000.0) - first_ms) / dt_ms)
    return min(m, k - 1) if m >= 0 and k > 0 else None


def _shifted(state: TelemetryState, t0: float) -> TelemetryState:
    """The state with its time counted from the flight's first step."""
    return state if t0 == 0 else replace(state, values={**state.values, "t": state.t - t0})
