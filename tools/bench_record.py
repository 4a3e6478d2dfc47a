"""Benchmark of the flight recorder: its cost in a lockstep flight, and the size of its logs.

    python tools/bench_record.py [--runs 7] [--no-hour] [--before TREE]
                                 [--out tools/results/bench_record.md]

1. Recorder calls: the records and MAVLink frames of a lockstep flight are replayed into a
   fresh FlightRecorder; the cost per call in microseconds (best of three, chunking and zstd
   included).
2. End to end: the example plan flown in lockstep on a SITL child, as ``plan-and-fly``
   flies it: with no observer on the ground link at all; with the one ``plan-and-fly``
   always has (it watches for Ctrl-C), which is ``plan-and-fly`` without ``--log``, the
   baseline; and with that one and an observer that does nothing, or the recorder. The
   flight's wall time and CPU time, best and median of interleaved runs.
3. A one-hour flight at 10 Hz (36 000 steps), flown in lockstep on the SITL over MAVLink with
   the recorder attached as ``plan-and-fly --log`` attaches it; the log's size, and the time
   to read and check it. The aircraft meanders away from the
   city, so the telemetry changes at every step as in a real flight.

With ``--before TREE`` (another source tree of the project, e.g. a checkout of the commit
before a change), the end-to-end flights are also flown by each tree in turn, a fresh
process per tree and round, so that both see the same machine.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from results_page import commit_of, write_page

from suav_sitl import dynamics
from suav_sitl.plan import Plan
from suav_sitl.record import read_log
from suav_sitl.record.replay_checks import run_checks
from suav_sitl.record.sample_flight import EXAMPLE_PLAN, example_plan
from suav_sitl.record.writer import FlightRecorder
from suav_sitl.scenario import default_scenario
from suav_sitl.sitl.testing import process_cpu_seconds

ROOT = Path(__file__).resolve().parents[1]


class NoOpObserver:
    """Takes every hook of the ground link and does nothing: the cost of the plumbing."""

    def on_flight_start(self, plan, info):
        pass

    def on_mavlink(self, event):
        pass

    def on_telemetry(self, state):
        pass


def fly_lockstep(
    plan: Plan, folder: Path, variant: str, log: Path | None = None
) -> tuple[float, float, float]:
    """Fly ``plan`` in lockstep on a fresh SITL child; the flight's wall time [s] and the CPU
    time [s] the ground link (this process) and the child spent in it. The ground link's is
    to the microsecond; the child's, read from ``/proc``, to the kernel's clock tick (10 ms).

    ``variant``: ``"none"`` (a ground link without observers), ``"plain"`` (with the one
    that ``plan-and-fly`` always has, which watches for Ctrl-C: ``plan-and-fly`` without
    ``--log``), and with that one and ``"noop"`` (an observer that does nothing), ``"log"``
    (the recorder, attached as ``plan-and-fly --log`` attaches it) or ``"background"`` (the
    same with ``open_recorder(..., background=True)``).
    """
    from suav_sitl.commands import fly
    from suav_sitl.sitl.ground import GroundLink
    from suav_sitl.sitl.link import free_udp_port

    scenario_file = folder / "scenario.toml"
    scenario_file.write_text(plan.scenario_text, encoding="utf-8")
    recording = observer = None
    if variant == "log":
        recording = observer = fly._recorder(argparse.Namespace(log=str(log)), plan, plan.scenario)
    elif variant == "background":
        from suav_sitl.record import DOWNLINK, UPLINK, open_recorder

        recorder = open_recorder(
            log, plan.scenario, source="sitl", plan=plan, seed=plan.seed, background=True
        )
        recording = observer = fly._RecorderObserver(recorder, plan, UPLINK, DOWNLINK)
    elif variant == "noop":
        observer = NoOpObserver()
    # plan-and-fly's own observer, which only looks for a signal (none is handled here).
    observers = [] if variant == "none" else [fly.StopSignals()]
    port = free_udp_port()
    child = fly.start_child(scenario_file, port, "lockstep")
    ground = None
    try:
        ground = GroundLink(port, observers=observers + ([observer] if observer else []))
        fly._connect(ground, child)
        ground_before, child_before = process_cpu_seconds(), process_cpu_seconds(child.pid)
        result = ground.fly(plan, None, upload=False)
        ground_cpu = process_cpu_seconds() - ground_before
        child_cpu = process_cpu_seconds(child.pid) - child_before
    finally:
        if ground is not None:
            ground.close()
        fly.stop_child(child)
        if recording is not None:
            recording.close()
    return result.wall_time, ground_cpu, child_cpu


TREE_VARIANTS = ("none", "plain", "log")


def tree_round(tree: Path) -> dict[str, list[float]]:
    """One round of lockstep flights, each of :data:`TREE_VARIANTS` once, flown by the
    project in source tree ``tree`` in a fresh process: variant -> [wall, ground link CPU,
    child CPU] [s] (see :func:`fly_lockstep`)."""
    environment = os.environ | {"PYTHONPATH": str(tree)}
    done = subprocess.run(
        [sys.executable, __file__, "--tree-round"],
        env=environment,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    return json.loads(done.stdout.splitlines()[-1])


def _tree_round_here() -> int:
    """The ``--tree-round`` worker: fly each variant once, after a flight of each to warm
    the process (numba's and the recorder's first calls)."""
    plan = example_plan()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for variant in TREE_VARIANTS:
            fly_lockstep(plan, folder, variant, folder / "warm.mcap")
        flights = {}
        for variant in TREE_VARIANTS:
            gc.collect()  # what the flight before left is not this one's to collect
            time.sleep(0.2)  # nor its child's exit
            flights[variant] = fly_lockstep(plan, folder, variant, folder / "e2e.mcap")
    print(json.dumps(flights))
    return 0


def tree_rows(trees: dict[str, Path], rounds: int, steps: int) -> list[str]:
    """The before-and-after table: the trees' flights, alternating, ``rounds`` each."""
    flights = {label: {v: [] for v in TREE_VARIANTS} for label in trees}
    for _ in range(rounds):
        for label, tree in trees.items():
            for variant, flight in tree_round(tree).items():
                flights[label][variant].append(flight)
    rows = [
        "| tree | ground link with | wall best [s] | vs plain | wall median [s] | vs plain "
        "| ground link CPU per step [ms] | adds to the flight's CPU |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for label, by_variant in flights.items():
        plain = by_variant["plain"]
        best0 = min(w for w, _, _ in plain)
        median0 = statistics.median(w for w, _, _ in plain)
        cpu0 = statistics.median(g for _, g, _ in plain)
        flight_cpu = cpu0 + statistics.median(c for runs in by_variant.values() for *_, c in runs)
        for variant, runs in by_variant.items():
            best = min(w for w, _, _ in runs)
            median = statistics.median(w for w, _, _ in runs)
            cpu = statistics.median(g for _, g, _ in runs)
            rows.append(
                f"| {label} | {variant} | {best:.3f} | {(best / best0 - 1) * 100:+.1f} % | "
                f"{median:.3f} | {(median / median0 - 1) * 100:+.1f} % | "
                f"{cpu / steps * 1e3:.3f} | {(cpu - cpu0) / flight_cpu * 100:+.1f} % |"
            )
    return rows


def whole_command(folder: Path, log: bool) -> float:
    """Wall time [s] of the command a user runs, ``suav-sitl plan-and-fly`` on the default
    scenario (planning, SITL start, lockstep flight, shutdown), with or without ``--log``."""
    command = [sys.executable, "-m", "suav_sitl", "plan-and-fly"]
    if log:
        command += ["--log", str(folder / "command.mcap")]
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, cwd=folder, timeout=300)
    return time.perf_counter() - start


def recorder_calls(log_path: Path, folder: Path) -> dict:
    """Replay a lockstep log's steps and frames into a new recorder; cost per call [us]."""
    from suav_sitl.commands.fly import DELIVER_STEPS

    log = read_log(log_path)
    samples = log.samples
    records = [{k: samples[k][i] for k in samples} for i in range(log.step_count)]
    mav = log.mavlink
    frames = list(
        zip(mav["t"], mav["data"], mav["direction"], mav["name"], mav["msg_id"], strict=True)
    )
    rows = [
        (t, data, direction, name, int(msg_id), None, None)
        for t, data, direction, name, msg_id in frames
    ]
    batch = max(round(DELIVER_STEPS * len(frames) / len(records)), 1)  # frames per delivery
    step_us = frame_us = batched_us = math.inf
    for _ in range(3):
        with FlightRecorder(folder / "calls.mcap", log.scenario) as recorder:
            start = time.perf_counter()
            for t, data, direction, name, msg_id in frames:
                recorder.record_mavlink(t, data, direction, name=name, msg_id=int(msg_id))
            recorder.drain()
            middle = time.perf_counter()
        with FlightRecorder(folder / "calls.mcap", log.scenario) as recorder:
            start_steps = time.perf_counter()
            for k, record in enumerate(records, start=1):
                recorder.record_step(record, record["bank_command"])
                if k % DELIVER_STEPS == 0:  # as plan-and-fly --log delivers them
                    recorder.drain()
            recorder.drain()
            steps_time = time.perf_counter() - start_steps
        with FlightRecorder(folder / "calls.mcap", log.scenario) as recorder:
            start_batched = time.perf_counter()
            for k in range(0, len(rows), batch):
                recorder.record_frames(rows[k : k + batch])
                recorder.drain()
            batched = time.perf_counter() - start_batched
        frame_us = min(frame_us, (middle - start) / max(len(frames), 1) * 1e6)
        batched_us = min(batched_us, batched / max(len(frames), 1) * 1e6)
        step_us = min(step_us, steps_time / len(records) * 1e6)
    return {
        "step_us": step_us,
        "frame_us": frame_us,
        "batched_us": batched_us,
        "batch": batch,
        "deliver_steps": DELIVER_STEPS,
        "frames_per_step": len(frames) / len(records),
        "steps": len(records),
    }


def meander_plan(hours: float = 1.0) -> Plan:
    """A plan of ``hours`` at 10 Hz: turn away from the city, then meander south-west."""
    scenario = default_scenario()
    dt = scenario.flight.dt
    n = int(round(hours * 3600 / dt))
    t = np.arange(n) * dt
    banks = np.radians(15.0) * np.sin(2 * np.pi * t / 60.0)
    turn = math.radians(10.0)  # a gentle half turn to the left, away from the city
    banks[: int(math.pi / (dynamics.turn_rate(turn, scenario.aircraft.speed) * dt))] = -turn
    samples = dynamics.fly_banks(scenario, banks)
    K = len(scenario.buildings)
    return Plan(
        samples=samples,
        params=np.ones((K, 3)),
        building_names=tuple(b.name for b in scenario.buildings),
        history=np.zeros(1),
        cost=float(samples["t"][-1]),
        feasible=bool(np.min(samples["energy"]) >= 0),
        infeasible_reason="",
        scenario_text=scenario.text,
        scenario_source=scenario.source,
        method="bench",
        objective="meander",
        seed=None,
        pop_size=0,
        max_iter=0,
        extra={"note": "benchmark flight, not planned"},
    )


def hour_flight(folder: Path) -> dict:
    """Fly the one-hour meander in lockstep on the SITL with the recorder attached."""
    path = folder / "hour.mcap"
    wall, *_cpu = fly_lockstep(meander_plan(), folder, "log", path)
    start = time.perf_counter()
    log = read_log(path)
    read_s = time.perf_counter() - start
    start = time.perf_counter()
    checks = run_checks(log)
    check_s = time.perf_counter() - start
    return {
        "steps": log.step_count,
        "frames": len(log.mavlink["t"]),
        "size": path.stat().st_size,
        "flight_s": wall,
        "read_s": read_s,
        "check_s": check_s,
        "checks": ", ".join(f"{c.name} {c.status}" for c in checks),
        "sim_hours": float(log.samples["t"][-1]) / 3600,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="end-to-end runs of each kind")
    parser.add_argument("--no-hour", action="store_true", help="skip the one-hour flight")
    parser.add_argument(
        "--commands",
        type=int,
        default=3,
        help="runs of the whole plan-and-fly command of each kind",
    )
    parser.add_argument(
        "--before", type=Path, default=None, help="another source tree to fly alongside"
    )
    parser.add_argument("--tree-round", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", default=str(ROOT / "tools" / "results" / "bench_record.md"))
    args = parser.parse_args(argv)
    if args.tree_round:
        return _tree_round_here()

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        plan = example_plan()
        steps = len(plan.samples["t"])
        fly_lockstep(plan, folder, "plain")  # warm the caches (numba, bytecode)
        times: dict[str, list[float]] = {
            v: [] for v in ("none", "plain", "noop", "log", "background")
        }
        cpus: dict[str, list[float]] = {variant: [] for variant in times}
        child_cpus: list[float] = []
        for _ in range(args.runs):
            for variant in times:
                wall, cpu, child_cpu = fly_lockstep(plan, folder, variant, folder / "e2e.mcap")
                times[variant].append(wall)
                cpus[variant].append(cpu)
                child_cpus.append(child_cpu)
        e2e_size = (folder / "e2e.mcap").stat().st_size
        calls = recorder_calls(folder / "e2e.mcap", folder)
        command_times: dict[bool, list[float]] = {False: [], True: []}
        for _ in range(args.commands):
            for log in command_times:
                command_times[log].append(whole_command(folder, log))
        hour = None if args.no_hour else hour_flight(folder)
    before_after = []
    if args.before is not None:
        before = args.before.resolve()
        trees = {f"before ({commit_of(before)})": before, f"after ({commit_of(ROOT)})": ROOT}
        before_after = tree_rows(trees, args.runs, steps)

    median = {variant: statistics.median(values) for variant, values in times.items()}
    best = {variant: min(values) for variant, values in times.items()}
    plain_s = median["plain"]
    step_ms = best["plain"] / steps * 1e3
    per_step_us = calls["step_us"] + calls["frames_per_step"] * calls["batched_us"]
    labels = {
        "none": "no observer at all",
        "plain": "`plan-and-fly`'s own observer (`plan-and-fly` without `--log`)",
        "noop": "that and an observer that does nothing",
        "log": "that and the recorder (`plan-and-fly --log`), in process",
        "background": "that and the recorder in a writer process (`background=True`)",
    }
    lines = [
        "# Flight recorder benchmark",
        "",
        f"`python tools/bench_record.py --runs {args.runs}"
        + (" --no-hour" if args.no_hour else "")
        + (f" --before <{commit_of(args.before)}>" if args.before is not None else "")
        + f"` on {platform.machine()}, Python {platform.python_version()}, "
        f"{platform.system()}, {os.cpu_count()} cores; {time.strftime('%Y-%m-%d')}.",
        "",
        "## Cost of recording in a lockstep flight",
        "",
        f"The example plan ({EXAMPLE_PLAN['method']} {EXAMPLE_PLAN['objective']}, seed "
        f"{EXAMPLE_PLAN['seed']}), {steps} steps, flown in lockstep on a fresh SITL child over "
        f"MAVLink/UDP as `plan-and-fly` flies it; the flight's wall time over "
        f"{args.runs} runs of each variant, the variants interleaved. Other work on the "
        "machine only ever adds time, so the best run is the cleaner measure of the cost; "
        "the median is given too.",
        "",
        "| ground link with | best [s] | vs `plan-and-fly` | median [s] | vs `plan-and-fly` |",
        "|---|---:|---:|---:|---:|",
    ]
    for variant, label in labels.items():
        lines.append(
            f"| {label} | {best[variant]:.3f} | {(best[variant] / best['plain'] - 1) * 100:+.1f} %"
            f" | {median[variant]:.3f} | {(median[variant] / plain_s - 1) * 100:+.1f} % |"
        )
    cpu = {variant: statistics.median(values) for variant, values in cpus.items()}
    child = statistics.median(child_cpus)  # the recorder does not change the child's work
    flight_cpu = cpu["plain"] + child

    def cpu_share(variant: str) -> float:
        """What ``variant`` adds to the ground link's CPU, as a share of the flight's CPU
        (both processes) of ``plan-and-fly`` without ``--log`` [%]."""
        return (cpu[variant] - cpu["plain"]) / flight_cpu * 100

    lines += [
        "",
        "The CPU time the ground link spent in the flight, which the machine's load inflates "
        "less than wall time but still does, through the caches and memory the processes "
        "share (median; the background recorder's writer process is not counted), and what "
        "it adds to the CPU time of the whole flight, whose other "
        f"process, the SITL child, spends {child / steps * 1e3:.3f} ms per step (median):",
        "",
        "| ground link with | ground link CPU per step [ms] | adds to the flight's CPU |",
        "|---|---:|---:|",
        *(
            f"| {label} | {cpu[v] / steps * 1e3:.3f} | {cpu_share(v):+.1f} % |"
            for v, label in labels.items()
        ),
    ]
    lines += [
        "",
        f"Budget: recording may add at most 10 % to a lockstep flight. Here the recorder adds "
        f"{(median['log'] / plain_s - 1) * 100:+.1f} % of wall time (median), "
        f"{cpu_share('log'):+.1f} % of CPU time, of which "
        f"{cpu_share('noop'):+.1f} % is the ground link's hooks for one more observer "
        "(one that does nothing); "
        + (
            "within budget."
            if cpu_share("log") <= 10 and median["log"] / plain_s - 1 <= 0.10
            else "over budget. The flight sends about "
            f"{calls['frames_per_step']:.0f} MAVLink frames per step, and each one costs the "
            "hooks and the recorder a few microseconds of Python."
        ),
        "",
        "Runs [s]: "
        + "; ".join(f"{v}: {', '.join(f'{x:.3f}' for x in times[v])}" for v in times)
        + ".",
        *(
            [
                "",
                "The whole command a user runs, `suav-sitl plan-and-fly` on the default "
                f"scenario (planning included), best of {args.commands} interleaved runs: "
                f"{min(command_times[False]):.2f} s without `--log`, "
                f"{min(command_times[True]):.2f} s with it "
                f"({(min(command_times[True]) / min(command_times[False]) - 1) * 100:+.1f} %).",
            ]
            if args.commands > 0
            else []
        ),
        "",
        "The recorder's own calls, replaying that flight's log into a new recorder "
        "(best of 3; encoding, chunking and zstd included):",
        "",
        "| call | cost [us] | calls per step |",
        "|---|---:|---:|",
        f"| `record_step` (8 messages), drained every {calls['deliver_steps']} steps | "
        f"{calls['step_us']:.1f} | 1 |",
        f"| `record_mavlink` (one frame), and a drain after the flight's frames | "
        f"{calls['frame_us']:.2f} | "
        f"{calls['frames_per_step']:.1f} |",
        f"| `record_frames` of {calls['batch']} frames and a drain, as `plan-and-fly --log` "
        f"records them, per frame | {calls['batched_us']:.2f} | {calls['frames_per_step']:.1f} |",
        f"| **per step** | **{per_step_us:.0f}** | "
        f"{per_step_us / (step_ms * 1e3) * 100:.1f} % of a {step_ms:.2f} ms lockstep step |",
        "",
        f"Log of this flight: {e2e_size / 1024:.0f} KiB for {steps} steps "
        f"({e2e_size / steps:.0f} B per step, MAVLink included).",
    ]
    if before_after:
        lines += [
            "",
            "## Before and after",
            "",
            f"The same flights ({' / '.join(TREE_VARIANTS)}: no observer at all, "
            "`plan-and-fly` without `--log`, and with it), flown by each tree in turn, a fresh "
            f"process per tree and round, {args.runs} rounds; CPU as above, against `plain`.",
            "",
            *before_after,
        ]
    if hour is not None:
        lines += [
            "",
            "## A one-hour flight at 10 Hz",
            "",
            f"{hour['steps']} steps ({hour['sim_hours']:.2f} h of simulated flight) and "
            f"{hour['frames']} MAVLink frames, flown in lockstep on the SITL with the recorder "
            f"attached as `plan-and-fly --log` attaches it, in {hour['flight_s']:.0f} s.",
            "",
            "| | |",
            "|---|---:|",
            f"| log size | **{hour['size'] / 1024**2:.1f} MiB** (budget 100 MB) |",
            f"| per step | {hour['size'] / hour['steps']:.0f} B |",
            f"| `read_log` | {hour['read_s']:.1f} s |",
            f"| replay checks | {hour['check_s']:.1f} s |",
            "",
            f"Checks: {hour['checks']}.",
        ]
    out = Path(args.out)
    write_page(out, lines)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
