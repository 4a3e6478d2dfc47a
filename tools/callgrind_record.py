"""Instructions the flight recorder executes per step, counted by callgrind.

    python tools/callgrind_record.py [--before TREE] [--out tools/results/callgrind_record.md]

A lockstep flight of the example plan is flown once and its ground link's hook calls (every
MAVLink frame and telemetry record, as ``plan-and-fly --log``'s observer receives them) are
kept. Then, in a fresh process per source tree, under ``valgrind --tool=callgrind`` with the
instrumentation off until the calls are replayed, they are replayed into that tree's
observer and recorder, and the recorder's compression thread is waited for: the count is
the observer, the recorder, the encoding, zstd and the CRC, per step. Instruction counts do
not depend on the machine's load, so small before/after differences show where wall and
CPU times drown in noise. Time-driven behaviour (the observer's delivery interval, the
recorder's flush interval) is switched off, so that valgrind's slowness does not change
the batches. ``--before TREE`` counts another source tree beside this one.
"""

from __future__ import annotations

import argparse
import os
import pickle
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from results_page import commit_of, write_page

ROOT = Path(__file__).resolve().parents[1]


class _Capture:
    """Keeps the ground link's hook calls, in order."""

    def __init__(self):
        self.calls: list[tuple[str, tuple]] = []

    def on_flight_start(self, plan, info):
        self.calls.append(("on_flight_start", (None, info)))  # the plan is made again

    def on_mavlink(self, event):
        text = event.message.text if event.name == "STATUSTEXT" else ""
        message = argparse.Namespace(text=text)  # all the observer reads of the message
        self.calls.append(("on_mavlink", (event._replace(message=message),)))

    def on_telemetry(self, state):
        self.calls.append(("on_telemetry", (state,)))


def capture(path: Path) -> int:
    """Fly the example plan in lockstep; pickle its hook calls to ``path``; the steps it
    records."""
    from suav_sitl.commands import fly
    from suav_sitl.record.sample_flight import example_plan
    from suav_sitl.sitl.ground import GroundLink
    from suav_sitl.sitl.link import free_udp_port

    plan = example_plan()
    observer = _Capture()
    scenario_file = path.with_suffix(".toml")
    scenario_file.write_text(plan.scenario_text, encoding="utf-8")
    port = free_udp_port()
    child = fly.start_child(scenario_file, port, "lockstep")
    ground = GroundLink(port, observers=[observer])
    try:
        fly._connect(ground, child)
        ground.fly(plan, None, upload=False)
    finally:
        ground.close()
        fly.stop_child(child)
    path.write_bytes(pickle.dumps(observer.calls))
    names = [name for name, _ in observer.calls]
    return names[names.index("on_flight_start") :].count("on_telemetry")  # steps recorded


def _replay_here(calls_path: Path, handshake: bool) -> int:
    """The worker: replay the calls into a fresh observer and recorder, twice (the first to
    warm up); with ``handshake``, say READY before the second and DONE after it, each time
    waiting for a line on stdin (while callgrind's instrumentation is switched)."""
    from suav_sitl.commands import fly
    from suav_sitl.record import DOWNLINK, UPLINK, FlightRecorder
    from suav_sitl.record.sample_flight import example_plan

    fly.DELIVER_INTERVAL = float("inf")
    plan = example_plan()
    calls = pickle.loads(calls_path.read_bytes())
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(2):
            recorder = FlightRecorder(
                Path(tmp) / f"{run}.mcap", plan.scenario, plan=plan, flush_interval=float("inf")
            )
            observer = fly._RecorderObserver(recorder, plan, UPLINK, DOWNLINK)
            hooks = [
                (getattr(observer, name), (plan, args[1]) if name == "on_flight_start" else args)
                for name, args in calls
            ]
            measured = handshake and run == 1
            if measured:
                print("READY", flush=True)
                sys.stdin.readline()
            for hook, args in hooks:
                hook(*args)
            observer.on_flight_end(None)
            recorder.flush()  # the last chunk too: its zstd, CRC and indexes are counted
            if measured:
                print("DONE", flush=True)
                sys.stdin.readline()
            observer.close()
    return 0


def count(tree: Path, calls_path: Path, out: Path) -> int:
    """Instructions of the replay in source tree ``tree``, under callgrind (its output to
    ``out``)."""
    environment = os.environ | {"PYTHONPATH": str(tree)}
    worker = [__file__, "--replay", str(calls_path)]
    # A native run first: numba's caches of that tree are then warm for valgrind's.
    subprocess.run([sys.executable, *worker], env=environment, check=True, timeout=600)
    command = ["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}"]
    process = subprocess.Popen(
        [*command, sys.executable, *worker, "--handshake"],
        env=environment,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    for line, switch in (("READY", "on"), ("DONE", "off")):
        if process.stdout.readline().strip() != line:
            process.kill()
            raise SystemExit(f"callgrind_record: the replay in {tree} stopped before {line}")
        subprocess.run(
            ["callgrind_control", "-i", switch, str(process.pid)], check=True, capture_output=True
        )
        process.stdin.write("\n")
        process.stdin.flush()
    process.wait(timeout=600)
    totals = [line for line in out.read_text().splitlines() if line.startswith("totals:")]
    return int(totals[0].split()[1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, default=None, help="another source tree")
    parser.add_argument("--out", default=str(ROOT / "tools" / "results" / "callgrind_record.md"))
    parser.add_argument("--replay", type=Path, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--handshake", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.replay is not None:
        return _replay_here(args.replay, args.handshake)
    for tool in ("valgrind", "callgrind_control"):
        if shutil.which(tool) is None:
            raise SystemExit(f"callgrind_record: {tool} is not installed")
    trees = {f"this tree ({commit_of(ROOT)})": ROOT}
    if args.before is not None:
        trees = {f"before ({commit_of(args.before.resolve())})": args.before.resolve(), **trees}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        calls_path = folder / "calls.pickle"
        steps = capture(calls_path)
        counts = {
            label: count(tree, calls_path, folder / f"callgrind.{k}")
            for k, (label, tree) in enumerate(trees.items())
        }
    lines = [
        "# Instructions of the flight recorder",
        "",
        f"On {platform.machine()}, Python {platform.python_version()}, numpy "
        f"{np.__version__}, {platform.system()}; {time.strftime('%Y-%m-%d')}.",
        "",
        f"`python tools/callgrind_record.py{' --before TREE' if args.before else ''}`: the hook "
        f"calls of a lockstep flight of the example plan ({steps} steps) replayed into "
        "`plan-and-fly --log`'s observer and recorder under callgrind (see the script), zstd "
        "and the CRC in their thread included.",
        "",
        "| tree | instructions | per step |",
        "|---|---:|---:|",
        *(f"| {label} | {n:,} | {n / steps:,.0f} |" for label, n in counts.items()),
    ]
    write_page(Path(args.out), lines)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
