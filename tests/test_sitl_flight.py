"""Flying plans on the SITL over MAVLink: lockstep equality, hooks, rates, failsafe, CLI."""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from suav_sitl.cli import main
from suav_sitl.sitl import ground_flight
from suav_sitl.sitl.ground import FlightObserver, GroundLink
from suav_sitl.sitl.link import HOST
from suav_sitl.sitl.testing import plan_from_banks, running_sitl, weaving_banks


@pytest.fixture(scope="module")
def plan(scenario):
    """50 s of weaving flight that crosses building shadows."""
    plan = plan_from_banks(scenario, weaving_banks(scenario, 50.0, seed=0))
    assert plan.shadow_time > 0 and not plan.shadow.all()
    return plan


class Recorder(FlightObserver):
    def __init__(self):
        self.events, self.states, self.started, self.ended = [], [], [], []
        self.start_wall = []

    def on_mavlink(self, event):
        self.events.append(event)

    def on_telemetry(self, state):
        self.states.append(state)

    def on_flight_start(self, plan, info):
        self.started.append(info)
        self.flight_index = len(self.states)
        self.start_wall.append(time.time())

    def on_flight_end(self, result):
        self.ended.append(result)


def test_lockstep_flight_equals_the_plan(scenario, plan):
    observer = Recorder()
    with running_sitl(scenario, speed=None) as sitl, GroundLink(sitl.port) as ground:
        ground.add_observer(observer)
        ground.connect(timeout=5.0)
        ground.idle(0.3)  # pre-flight telemetry (bank 0) comes first, at the first step's time
        result = ground.fly(plan, speed=None)
        assert sitl.steps == len(plan.t)  # one step per command, none flown twice
    flown = result.samples()
    assert len(flown["t"]) == len(plan.t)
    np.testing.assert_allclose(flown["t"], plan.t, rtol=0, atol=1e-12)
    distance = np.hypot(flown["x"] - plan.x, flown["y"] - plan.y)
    assert result.max_deviation == pytest.approx(float(np.max(distance)))
    assert result.max_deviation <= 0.5
    assert abs(flown["energy"][-1] - plan.energy_total) <= 0.005 * abs(plan.energy_total)
    assert result.energy_error <= 0.005
    # In fact the vehicle reproduces the plan to rounding, shadows included.
    assert result.max_deviation < 1e-3
    np.testing.assert_array_equal(flown["shadow"], plan.shadow)
    np.testing.assert_array_equal(flown["shadow_caster"], plan.shadow_caster)
    assert result.flown.shadow_time == pytest.approx(plan.shadow_time)
    assert result.flown.flight_time == pytest.approx(plan.flight_time)
    assert result.flown.energy_min == pytest.approx(plan.energy_min, rel=1e-6)
    assert all(s.exact for s in result.states)
    # The hooks saw the whole flight.
    assert observer.started and observer.started[0]["steps"] == len(plan.t)
    assert observer.ended == [result]
    names = {(e.direction, e.name) for e in observer.events}
    for pair in [("tx", "SET_ATTITUDE_TARGET"), ("tx", "MISSION_ITEM_INT"), ("rx", "ATTITUDE")]:
        assert pair in names
    rx_attitude = [e for e in observer.events if e.name == "ATTITUDE" and e.direction == "rx"]
    assert all(e.raw[0] == 0xFD for e in observer.events)  # MAVLink 2 frames
    assert not math.isnan(rx_attitude[-1].sim_time)
    # ... each step of the flight exactly once, the first one included, as it was flown.
    during = observer.states[observer.flight_index :]
    assert [s.t for s in during] == pytest.approx(list(plan.t), abs=1e-12)
    assert plan.bank[0] != 0
    np.testing.assert_allclose([s.bank for s in during], plan.bank, atol=1e-6)
    assert "mission complete, loitering" in ground.statustexts


def test_a_failing_observer_is_dropped_and_the_flight_goes_on(scenario):
    short = plan_from_banks(scenario, weaving_banks(scenario, 3.0, seed=1))

    class Broken:
        def on_telemetry(self, state):
            raise RuntimeError("boom")

    with (
        running_sitl(scenario, speed=None) as sitl,
        GroundLink(sitl.port) as ground,
        warnings.catch_warnings(record=True) as caught,
    ):
        warnings.simplefilter("always")
        ground.add_observer(Broken())
        ground.connect(timeout=5.0)
        result = ground.fly(short, speed=None)
        assert any("boom" in str(w.message) for w in caught)
        assert ground.observers == []
        assert len(result.states) == len(short.t)
        # A second flight on the same vehicle continues its clock and still matches. It
        # starts where the first ended, off the plan's path: open-loop replays the banks
        # there (track would find the path already flown, and end).
        again = ground_flight.fly(ground, short, None, upload=False, guidance="open-loop")
        assert len(again.states) == len(short.t)
        assert again.states[0].t == 0.0


def test_a_flight_prepared_before_flies_as_one_prepared_on_the_way(scenario):
    """``ground_flight.prepare`` (plan-and-fly makes it while its child boots): the same
    mission uploaded and the same flight, bit for bit; one preparation serves one flight."""
    short = plan_from_banks(scenario, weaving_banks(scenario, 4.0, seed=2))
    results, missions = [], []
    for prepared in (None, ground_flight.prepare(short, "track")):
        with running_sitl(scenario, speed=None) as sitl, GroundLink(sitl.port) as ground:
            ground.connect(timeout=5.0)
            results.append(ground.fly(short, speed=None, prepared=prepared))
            missions.append(ground.download_mission())
            if prepared is not None:
                with pytest.raises(ValueError, match="one flight"):
                    ground.fly(short, speed=None, prepared=prepared)
    assert missions[0] == missions[1] and len(missions[0]) > 2
    first, second = (r.samples() for r in results)
    assert first.keys() == second.keys()
    for name in first:
        np.testing.assert_array_equal(first[name], second[name], err_msg=name)
    with pytest.raises(ValueError, match="one flight"):
        other = plan_from_banks(scenario, weaving_banks(scenario, 4.0, seed=3))
        ground_flight.fly(None, other, prepared=ground_flight.prepare(short, "track"))


def test_realtime_telemetry_arrives_at_ten_hertz(scenario):
    """At 1x, count ATTITUDE over a 2 s window of wall-clock time: >= 95 % of 10 Hz."""
    short = plan_from_banks(scenario, weaving_banks(scenario, 3.5, seed=2))
    observer = Recorder()
    with running_sitl(scenario, speed=1.0) as sitl, GroundLink(sitl.port) as ground:
        ground.add_observer(observer)
        ground.connect(timeout=5.0)
        result = ground.fly(short, speed=1.0, upload=False)
    arrivals = np.array(
        [e.wall_time for e in observer.events if e.name == "ATTITUDE" and e.direction == "rx"]
    )
    begin = observer.start_wall[0] + 0.5  # inside the flight, which lasts 3.5 s
    in_window = np.count_nonzero((arrivals >= begin) & (arrivals < begin + 2.0))
    assert in_window >= 0.95 * 10 * 2.0
    times = [s.t for s in result.states]
    assert times == sorted(set(times)) and times[0] >= 0.0 and times[-1] <= short.flight_time


def _until(ground, condition, timeout: float) -> bool:
    """Pump the link until ``condition()`` holds (the vehicle runs in another thread)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        ground.pump(0.01)
    return True


def _wait_text(ground, needle: str, timeout: float) -> str | None:
    message = ground.wait_for(lambda m: m.get_type() == "STATUSTEXT" and needle in m.text, timeout)
    return None if message is None else message.text


def test_failsafe_when_roll_commands_stop_and_recovery(scenario):
    with running_sitl(scenario, speed=10.0) as sitl, GroundLink(sitl.port) as ground:
        ground.connect(timeout=5.0)
        ground.set_mode("GUIDED")
        ground.arm()
        for k in range(30):  # 3 s of simulated time at a constant 0.3 rad
            ground.send_roll(0.3, 100 * k)
            ground.pump(0.01)
        assert _until(ground, lambda: sitl.vehicle.record["bank"] == pytest.approx(0.3), 1.0)
        text = _wait_text(ground, "failsafe", 5.0)
        assert text is not None and "no roll commands" in text
        assert sitl.vehicle.failsafe
        ground.idle(0.3)
        # Without a mission the failsafe guidance loiters: a different, limited bank.
        bank = sitl.vehicle.record["bank"]
        assert abs(bank - 0.3) > 0.05 and abs(bank) <= scenario.aircraft.max_bank
        ground.send_roll(-0.2, 10_000)
        assert _wait_text(ground, "resumed", 2.0) is not None
        assert not sitl.vehicle.failsafe
        assert _until(ground, lambda: sitl.vehicle.record["bank"] == pytest.approx(-0.2), 1.0)


def test_lockstep_falls_back_to_the_wall_clock_when_ticks_stop(scenario):
    with running_sitl(scenario, speed=None) as sitl, GroundLink(sitl.port) as ground:
        ground.connect(timeout=5.0)
        ground.set_mode("GUIDED")
        ground.arm()
        for k in range(5):
            ground.send_roll(0.1, 100 * k + 1)
            ground.pump(0.02)
        assert _until(ground, lambda: sitl.vehicle.state.k >= 5, 2.0)
        assert sitl.vehicle.state.k == 5
        assert _wait_text(ground, "failsafe", 4.0) is not None
        ground.idle(0.6)
        assert sitl.vehicle.state.k > 8  # flying on its own clock now
        ground.send_roll(0.1, 10_000)
        assert _wait_text(ground, "resumed", 2.0) is not None
        ground.idle(0.1)  # that tick flies its step
        k = sitl.vehicle.state.k
        ground.idle(0.3)
        assert sitl.vehicle.state.k == k  # stopped again: one step per tick


# --------------------------------------------------------------------------------------------
# The command line
# --------------------------------------------------------------------------------------------


def _alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return "\nState:\tZ" not in status


def _cli(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "suav_sitl", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def _child_pid(process: subprocess.Popen) -> int:
    line = process.stdout.readline()
    assert line.startswith("sitl: pid "), line
    return int(line.split()[2])


def test_plan_and_fly_from_a_plan_file_with_a_log(plan, tmp_path):
    from suav_sitl.record import read_log
    from suav_sitl.record.replay_checks import run_checks

    plan_file = plan.save(tmp_path / "plan.json")
    log = tmp_path / "flight.mcap"
    process = _cli("plan-and-fly", "--plan", str(plan_file), "--log", str(log), cwd=tmp_path)
    child = _child_pid(process)
    out, err = process.communicate(timeout=60)
    assert process.returncode == 0, err
    assert not _alive(child)
    for label in ("flight time", "final energy", "min energy", "time in shadow", "deviation"):
        assert label in out
    deviation = float(next(line for line in out.splitlines() if "deviation" in line).split()[3])
    assert deviation <= 0.5
    flight = read_log(log)
    assert len(flight.samples["t"]) == len(plan.t)
    # What the flight stack answers for (the test plan itself cuts through a building).
    checks = ["bank_within_limit", "shadow_flag", "energy_integral", "replay"]
    results = run_checks(flight, checks)
    assert all(r.passed for r in results), [r.detail for r in results]


def test_ctrl_c_stops_plan_and_fly_and_its_child(plan, tmp_path):
    plan_file = plan.save(tmp_path / "plan.json")
    process = _cli("plan-and-fly", "--plan", str(plan_file), "--speed", "realtime", cwd=tmp_path)
    child = _child_pid(process)
    assert _alive(child)
    time.sleep(1.0)  # the child is up, the link connecting or flying (the flight lasts 50 s)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=20)
    # 130, or death by SIGINT, which a shell also reports as 130: CPython 3.11 exits that way
    # when the Ctrl-C lands inside an exec() of a source string (scipy and numba do this while
    # importing lazily), even though the command caught the KeyboardInterrupt.
    assert process.returncode in (130, -signal.SIGINT)
    assert err.strip().splitlines()[-1] == "suav-sitl: interrupted"
    deadline = time.monotonic() + 5
    while _alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(child)


def test_the_child_dies_with_a_killed_parent(plan, tmp_path):
    plan_file = plan.save(tmp_path / "plan.json")
    process = _cli("plan-and-fly", "--plan", str(plan_file), "--speed", "realtime", cwd=tmp_path)
    child = _child_pid(process)
    time.sleep(0.5)
    os.kill(process.pid, signal.SIGKILL)
    process.communicate(timeout=10)
    deadline = time.monotonic() + 5
    while _alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(child)


def test_plan_and_fly_on_a_busy_port(plan, tmp_path, capsys):
    plan_file = plan.save(tmp_path / "plan.json")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as holder:
        holder.bind((HOST, 0))
        port = str(holder.getsockname()[1])
        assert main(["plan-and-fly", "--plan", str(plan_file), "--port", port]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and port in err[0]
    assert main(["plan-and-fly", "--plan", str(plan_file), "--speed", "fast"]) == 2
