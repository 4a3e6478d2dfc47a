"""Benchmark of the flight stack: vehicle steps, lockstep flights, sped-up realtime, uploads.

Measures, on the default scenario (dT = 0.1 s) and a 60 s weaving plan:

- the vehicle's step alone (dynamics, no MAVLink), in steps per second;
- the telemetry set of one step (19 messages) packed, and parsed back;
- lockstep flights over UDP: the SITL in a thread of this process, and the SITL as a child
  process (as ``plan-and-fly`` runs it), in steps per second;
- realtime at N x: the steps the vehicle flew per second of wall time, and the telemetry rate;
- the mission upload of the plan, direct and through a relay that drops 30 % of datagrams;
- the wall time of ``suav-sitl plan-and-fly --plan`` and of ``suav-sitl plan-and-fly``
  (which plans first), from the shell.

Writes tools/results/bench_sitl.md.

    python tools/bench_sitl.py
"""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from results_page import write_page

from suav_sitl.scenario import default_scenario
from suav_sitl.sitl.ground import GroundLink
from suav_sitl.sitl.link import LinkError, UdpLink, free_udp_port
from suav_sitl.sitl.mav import MODE_GUIDED
from suav_sitl.sitl.mission import mission_from_plan
from suav_sitl.sitl.testing import (
    LossyProxy,
    plan_from_banks,
    process_cpu_seconds,
    running_sitl,
    weaving_banks,
)
from suav_sitl.sitl.vehicle import Vehicle

RESULTS = Path(__file__).parent / "results" / "bench_sitl.md"
LOCKSTEP_RUNS = 5  # lockstep flights on a fresh child each: best and median


def vehicle_steps(scenario, n: int = 3000) -> float:
    vehicle = Vehicle(scenario)
    vehicle.mode, vehicle.armed, vehicle.roll_command = MODE_GUIDED, True, 0.2
    start = time.perf_counter()
    for _ in range(n):
        vehicle.step()
    return n / (time.perf_counter() - start)


def telemetry_costs(scenario) -> tuple[int, float, float]:
    with running_sitl(scenario) as server:
        messages = server.telemetry_messages()
        link = UdpLink.client(server.port, 255, 190)
        n = 300
        start = time.perf_counter()
        for _ in range(n):
            frames = [link.pack(m) for m in server.telemetry_messages()]
        pack = (time.perf_counter() - start) / n
        start = time.perf_counter()
        for _ in range(n):
            for frame in frames:
                link._parse(frame)
        parse = (time.perf_counter() - start) / n
        link.close()
    return len(messages), pack, parse


def lockstep_in_thread(scenario, plan) -> tuple[float, float]:
    with running_sitl(scenario, speed=None) as sitl, GroundLink(sitl.port) as ground:
        ground.connect(5.0)
        result = ground.fly(plan, speed=None)
    return len(plan.t) / result.wall_time, result.max_deviation


def lockstep_child(
    plan, folder: Path, outs: tuple[str, ...] = ()
) -> tuple[float, float, float, float]:
    """(steps per wall second, deviation [m], CPU [ms] per step of both processes, frames
    per step the ground link received) of a lockstep flight on a fresh SITL child started
    with the extra arguments ``outs`` (``("--out", "none")``: no other ground station;
    none: the default out, a ground station's port, gets the telemetry too, as in
    ``plan-and-fly``, which starts its child with that out, watch-only)."""
    scenario_file = folder / "scenario.toml"
    scenario_file.write_text(plan.scenario_text)
    port = free_udp_port()
    command = [sys.executable, "-m", "suav_sitl.sitl", "--scenario", str(scenario_file)]
    child = subprocess.Popen(
        [*command, "--port", str(port), "--speed", "lockstep", "--quiet", *outs]
    )
    try:
        with GroundLink(port) as ground:
            ground.connect(30.0)
            cpu = process_cpu_seconds() + process_cpu_seconds(child.pid)
            frames = ground.link.counters.messages_in
            result = ground.fly(plan, speed=None)
            cpu = process_cpu_seconds() + process_cpu_seconds(child.pid) - cpu
            frames = ground.link.counters.messages_in - frames
    finally:
        child.terminate()
        child.wait(5)
    n = len(plan.t)
    return n / result.wall_time, result.max_deviation, cpu / n * 1e3, frames / n


#: The SITL child's extra arguments in the lockstep rows, and how the rows name them.
LOCKSTEP_VARIANTS = (
    (("--out", "none"), "`--out none` (no ground station but the one that flies)"),
    ((), "also streaming to the default `--out udp:127.0.0.1:14550`, as `plan-and-fly` does"),
)


def lockstep_rows(plan, folder: Path, outs: tuple[str, ...], described: str) -> list[tuple]:
    """The table's rows of :data:`LOCKSTEP_RUNS` lockstep flights on fresh children."""
    runs = [lockstep_child(plan, folder, outs) for _ in range(LOCKSTEP_RUNS)]
    rates = [run[0] for run in runs]
    return [
        (
            f"lockstep flight, SITL child {described} ({len(plan.t)} steps), {LOCKSTEP_RUNS} runs",
            f"best {max(rates):,.0f} steps/s, median {statistics.median(rates):,.0f} "
            f"steps/s; deviation {runs[0][1]:.1e} m",
        ),
        (
            "the same: CPU time per step, ground link and SITL child together (median); "
            "MAVLink frames the ground link received per step",
            f"{statistics.median(run[2] for run in runs):.3f} ms; "
            f"{statistics.median(run[3] for run in runs):.1f} frames",
        ),
    ]


def realtime(scenario, plan, speed: float) -> tuple[float, float, float]:
    """(vehicle steps per wall second, ATTITUDE per wall second, largest deviation)."""
    arrivals = []

    class Count:
        def on_mavlink(self, event):
            if event.name == "ATTITUDE" and event.direction == "rx":
                arrivals.append(event.wall_time)

    with running_sitl(scenario, speed=speed) as sitl, GroundLink(sitl.port) as ground:
        ground.connect(5.0)
        ground.add_observer(Count())
        steps_before = sitl.steps
        result = ground.fly(plan, speed=speed, upload=False)
        steps = sitl.steps - steps_before
    arrivals = np.array(arrivals)
    window = arrivals[(arrivals > arrivals[0] + 0.5) & (arrivals < arrivals[-1] - 0.5)]
    rate = (len(window) - 1) / (window[-1] - window[0]) if len(window) > 2 else float("nan")
    return steps / result.wall_time, rate, result.max_deviation


def uploads(scenario, plan) -> tuple[int, float, float, int]:
    items = mission_from_plan(plan).wire_items()
    with running_sitl(scenario) as sitl:
        with GroundLink(sitl.port) as ground:
            ground.connect(5.0)
            start = time.perf_counter()
            ground.upload_mission(items)
            direct = time.perf_counter() - start
        with LossyProxy(sitl.port, drop=0.3, seed=3) as proxy, GroundLink(proxy.port) as ground:
            ground.connect(5.0)
            start = time.perf_counter()
            try:
                resent = ground.upload_mission(items)
            except LinkError:
                resent = -1  # failed
            lossy = time.perf_counter() - start
    return len(items), direct, lossy, resent


def cli_wall(args: list[str], folder: Path) -> float:
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "suav_sitl", *args], cwd=folder, check=True, capture_output=True
    )
    return time.perf_counter() - start


def main() -> None:
    scenario = default_scenario()
    plan = plan_from_banks(scenario, weaving_banks(scenario, 60.0, seed=0))
    rows = []
    rows.append(("vehicle step alone (dynamics only)", f"{vehicle_steps(scenario):,.0f} steps/s"))
    count, pack, parse = telemetry_costs(scenario)
    rows.append((f"telemetry set of one step ({count} messages): pack", f"{pack * 1e3:.2f} ms"))
    rows.append((f"telemetry set of one step ({count} messages): parse", f"{parse * 1e3:.2f} ms"))
    rate, deviation = lockstep_in_thread(scenario, plan)
    rows.append(
        (
            f"lockstep flight, SITL in a thread ({len(plan.t)} steps)",
            f"{rate:,.0f} steps/s; deviation {deviation:.1e} m",
        )
    )
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        for outs, described in LOCKSTEP_VARIANTS:
            rows += lockstep_rows(plan, folder, outs, described)
        for speed in (1.0, 10.0, 50.0, 100.0):
            seconds = min(4.0 * speed, 200.0)
            flight = plan_from_banks(scenario, weaving_banks(scenario, seconds, seed=1))
            steps, telemetry, deviation = realtime(scenario, flight, speed)
            nominal = speed / scenario.flight.dt
            rows.append(
                (
                    f"realtime {speed:g}x ({flight.flight_time:.0f} s of flight)",
                    f"{steps:,.0f} steps/s of {nominal:,.0f} asked; telemetry "
                    f"{telemetry:.2f} Hz; deviation {deviation:.2f} m",
                )
            )
        n, direct, lossy, resent = uploads(scenario, plan)
        rows.append((f"mission upload, {n} items", f"{direct * 1e3:.1f} ms"))
        rows.append(
            (
                f"mission upload, {n} items, 30 % datagrams dropped both ways",
                f"{lossy:.2f} s ({resent} resent)"
                if resent >= 0
                else f"failed after {lossy:.1f} s",
            )
        )
        plan_file = plan.save(folder / "plan.json")
        rows.append(
            (
                "`suav-sitl plan-and-fly --plan` (601 steps, lockstep), wall",
                f"{cli_wall(['plan-and-fly', '--plan', str(plan_file)], folder):.1f} s",
            )
        )
        rows.append(
            (
                "`suav-sitl plan-and-fly` (plans first, default budget), wall",
                f"{cli_wall(['plan-and-fly'], folder):.1f} s",
            )
        )
    lines = [
        "# Flight-stack benchmark",
        "",
        "`python tools/bench_sitl.py` on the default scenario (dT = "
        f"{scenario.flight.dt} s), a 60 s weaving bank sequence; {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, pymavlink over UDP on 127.0.0.1; load average "
        f"{os.getloadavg()[0]:.1f} at the end (the machine is shared, so times vary).",
        "",
        "| measure | value |",
        "|---|---|",
        *(f"| {name} | {value} |" for name, value in rows),
        "",
        "Notes:",
        "- Lockstep runs one MAVLink round trip per step: a SET_ATTITUDE_TARGET out, and back "
        "in one datagram what the ground link asked for at every step (the exact TUNNEL "
        "records and GLOBAL_POSITION_INT); the rest of the telemetry comes at 10 Hz of wall "
        "time meanwhile. The CPU time per step does not grow with the machine's load as the "
        "wall time does.",
        "- In a thread the vehicle and the ground link share one interpreter (and its GIL); "
        "as a child process they run on two cores.",
        "- Realtime telemetry is 10 Hz of wall time whatever the speed-up. Roll commands leave "
        "up to 20 ms (at most 10 steps) early and the vehicle holds each until its step, so "
        "realtime flights match the plan until the ground link cannot keep that lead.",
        "- The command-line times include starting Python, importing what the command needs "
        "(numba, scipy, pandas, pymavlink: about a second) and the SITL child's boot, which "
        "`plan-and-fly` overlaps with its planning, or with preparing the flight.",
    ]
    write_page(RESULTS, lines)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
