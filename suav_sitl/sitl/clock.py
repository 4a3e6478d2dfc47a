"""When the SITL vehicle flies its steps: lockstep, or N times the wall clock.

``speed``:

- a number N > 0: the aircraft flies one step every dT / N seconds of wall-clock time
  (``realtime`` is N = 1) while armed. A roll command whose ``time_boot_ms`` is a step time
  up to :data:`SCHEDULE_HORIZON_MS` ahead of the vehicle's waits for that step (the ground
  link sends its commands a little early, so jitter does not shift them by a step); any
  other stamp (a ground station's own clock) takes effect at once. The roll-command
  failsafe engages after FS_ROLL_TIMEOUT seconds of simulated time (but never less than
  :data:`FAILSAFE_MIN_WALL` of wall time) without a SET_ATTITUDE_TARGET in GUIDED;
- ``None`` (lockstep): each SET_ATTITUDE_TARGET from a peer whose ``time_boot_ms`` is larger
  than that of the peer's previous one flies exactly one step (:meth:`Clock.tick`). A repeat
  (same or older ``time_boot_ms``) flies nothing, so a ground link can retry a lost step
  without flying it twice. With no such tick for FS_ROLL_TIMEOUT seconds of wall time while
  armed, the vehicle runs on the wall clock at 1x (in GUIDED with its failsafe guidance;
  before the first tick of a flight in GUIDED it waits :data:`FIRST_TICK_GRACE` times longer)
  until ticks resume.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable

from suav_sitl.scenario import Scenario
from suav_sitl.sitl.mav import MODE_GUIDED, mavlink
from suav_sitl.sitl.peers import Peers
from suav_sitl.sitl.speed import parse_speed, speed_label
from suav_sitl.sitl.vehicle import StepEvents, Vehicle

FAILSAFE_MIN_WALL = 0.25  # [s] wall-clock floor of the roll-command timeout when sped up
SCHEDULE_HORIZON_MS = 2000  # roll commands stamped up to this far ahead wait for their step
#: Lockstep in GUIDED: before the flight's first tick, the watchdog waits this many
#: FS_ROLL_TIMEOUTs (the ground station may still be retrying the arming over a lossy link).
FIRST_TICK_GRACE = 10.0
MAX_CATCH_UP = 200  # steps flown at most per loop turn before the clock is re-anchored

__all__ = ["Clock", "next_tick", "parse_speed", "speed_label"]


def next_tick(due: float, period: float, now: float) -> float:
    """The next time of a fixed-rate timer (no drift; skips ticks it is too late for)."""
    due += period
    return due if due > now else now + period


class Clock:
    """Flies the vehicle's steps on time, holds early roll commands, runs the failsafes.

    ``on_step`` receives the events of each step flown. ``now`` is the ``time.monotonic()``
    of the start. ``free_running``: the steps follow the wall clock (always, unless in
    lockstep; in lockstep while its watchdog has taken over).
    """

    def __init__(
        self,
        scenario: Scenario,
        vehicle: Vehicle,
        speed: float | None,
        peers: Peers,
        on_step: Callable[[StepEvents], None],
        now: float,
    ):
        self.scenario = scenario
        self.vehicle = vehicle
        self.speed = speed
        self.lockstep = speed is None
        self.peers = peers
        self.on_step = on_step
        self.anchor = now  # wall time of step 0 on the free-running clock
        self.free_running = not self.lockstep
        self.last_roll_wall = now
        self.last_roll_sim = 0.0
        self._ticks: dict[tuple[int, int], int] = {}
        self._ticked = False  # a tick has flown a step since arming
        self._scheduled: list[tuple[int, int, float]] = []  # (stamp, order, roll)
        self._schedule_seq = 0
        self.steps = 0

    # -- the free-running clock ------------------------------------------------------------
    def step_wall(self) -> float:
        """Wall-clock seconds per step on the free-running clock."""
        return self.scenario.flight.dt / (1.0 if self.lockstep else self.speed)

    def next_step_at(self) -> float:
        """The wall time the next step is due on the free-running clock, else infinity."""
        if self.vehicle.armed and self.free_running:
            return self.anchor + self.vehicle.state.k * self.step_wall()
        return math.inf

    def run(self, now: float) -> None:
        """The clock's turn of the loop: failsafe or watchdog, then the steps now due."""
        if not self.vehicle.armed:
            return
        if self.lockstep:
            self._lockstep_watchdog(now)
        else:
            self._realtime_failsafe(now)
        if self.free_running:
            self._fly_due_steps(now)

    def _fly_due_steps(self, now: float) -> None:
        step_wall = self.step_wall()
        due = int(math.floor((now - self.anchor) / step_wall)) + 1
        flown = 0
        while self.vehicle.state.k < due and flown < MAX_CATCH_UP:
            self.step()
            flown += 1
        if self.vehicle.state.k < due:  # cannot keep up: drop the lag instead of bursting
            self.anchor = now - (self.vehicle.state.k - 1) * step_wall

    def reanchor(self, now: float) -> None:
        """Put the free-running clock so that the next step is due now."""
        self.anchor = now - self.vehicle.state.k * self.step_wall()

    # -- roll commands and steps -----------------------------------------------------------
    def roll(self, roll: float, stamp: int) -> None:
        """Take a roll command now, or at the step of its stamp when that is a little ahead."""
        vehicle = self.vehicle
        ahead = stamp - round(vehicle.state.k * self.scenario.flight.dt * 1000.0)
        if not self.lockstep and vehicle.armed and 0 < ahead <= SCHEDULE_HORIZON_MS:
            heapq.heappush(self._scheduled, (stamp, self._schedule_seq, roll))
            self._schedule_seq += 1
            return
        vehicle.roll_command = roll
        if not vehicle.armed:
            vehicle.preview()

    def clear_schedule(self) -> None:
        """Forget the roll commands waiting for their step."""
        self._scheduled.clear()

    def step(self) -> None:
        """Fly one step, with the roll commands due by then."""
        due_ms = round(self.vehicle.state.k * self.scenario.flight.dt * 1000.0)
        while self._scheduled and self._scheduled[0][0] <= due_ms:
            self.vehicle.roll_command = heapq.heappop(self._scheduled)[2]
        events = self.vehicle.step()
        self.steps += 1
        self.on_step(events)

    def tick(self, source: tuple[int, int], stamp: int) -> bool:
        """Lockstep: fly one step if ``stamp`` is newer than ``source``'s last; True if flown."""
        last = self._ticks.get(source)
        if self.vehicle.armed and (last is None or stamp > last):
            self._ticks[source] = stamp
            self._ticked = True
            self.step()
            return True
        return False

    # -- failsafes -------------------------------------------------------------------------
    def heard_roll(self, now: float) -> None:
        """Restart the roll-command timeout (a command came, or the mode changed)."""
        self.last_roll_wall = now
        self.last_roll_sim = self.vehicle.time

    def start(self, now: float) -> None:
        """Start the clock at arming: timeouts from now, the next step due now, and the
        lockstep tick memory forgotten (a flight's ticks start again from 0, and a stamp far
        ahead from an earlier flight, or from an impostor, cannot hold back the next one)."""
        self._ticks.clear()
        self._ticked = False
        self.heard_roll(now)
        self.free_running = not self.lockstep
        self.reanchor(now)

    def _realtime_failsafe(self, now: float) -> None:
        vehicle = self.vehicle
        if vehicle.mode != MODE_GUIDED or vehicle.failsafe:
            return
        timeout = vehicle.params["FS_ROLL_TIMEOUT"]
        silent_sim = vehicle.time - self.last_roll_sim
        silent_wall = now - self.last_roll_wall
        if silent_sim > timeout and silent_wall > FAILSAFE_MIN_WALL:
            vehicle.failsafe = True
            self.peers.statustext(
                mavlink.MAV_SEVERITY_WARNING,
                f"failsafe: no roll commands for {timeout:g} s, flying the mission",
            )

    def _lockstep_watchdog(self, now: float) -> None:
        vehicle = self.vehicle
        if self.free_running:
            return
        timeout = vehicle.params["FS_ROLL_TIMEOUT"]
        if not self._ticked and vehicle.mode == MODE_GUIDED:
            timeout *= FIRST_TICK_GRACE
        if now - self.last_roll_wall > timeout:
            self.free_running = True
            self.reanchor(now)
            if vehicle.mode == MODE_GUIDED:
                vehicle.failsafe = True
                text = f"failsafe: no roll commands for {timeout:g} s, flying the mission"
            else:
                text = f"lockstep: no clock ticks for {timeout:g} s, running in real time"
            self.peers.statustext(mavlink.MAV_SEVERITY_WARNING, text)
