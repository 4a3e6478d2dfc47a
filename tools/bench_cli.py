"""Benchmark: how fast the command line answers (issue 14: at most 0.5 s each).

Times the whole process, ``python -m suav_sitl ...``, for ``--help``, ``plan --help`` and
``scenario check`` of the default scenario file: ``--repeats`` runs of each after one warm-up
(the page cache), best and median. With ``--before TREE``, the same commands run from another
source tree of the project (e.g. a checkout of the commit before the change) in the same
session, alternating run by run, so both see the same machine and load. Writes
tools/results/bench_cli.md.

    python tools/bench_cli.py [--repeats 10] [--before TREE [--before-label TEXT]] [--no-write]

A tree of the commit before, without touching the repository's worktrees:
``mkdir /tmp/base && git archive BASE | tar -x -C /tmp/base``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results_page import commit_of, write_page

HERE = Path(__file__).resolve().parent.parent
RESULTS = HERE / "tools" / "results" / "bench_cli.md"
DEFAULT_FILE = "suav_sitl/scenarios/default.toml"
FIXTURE_PLAN = "tests/fixtures/default-seed1-plan.json"
TARGET = 0.5  # [s] for a command that only answers
WHOLE_JOB_TARGET = 3.0  # [s] for plan-and-fly on the default scenario
#: label -> (arguments, target [s] or None); OUT is replaced by a path in a temporary folder.
COMMANDS = {
    "suav-sitl --help": (["--help"], TARGET),
    "suav-sitl plan --help": (["plan", "--help"], TARGET),
    f"suav-sitl scenario check {DEFAULT_FILE}": (
        ["scenario", "check", str(HERE / DEFAULT_FILE)],
        TARGET,
    ),
}
#: With ``--whole-jobs``: the commands that plan and fly, warm (numba's cache filled).
WHOLE_JOBS = {
    "suav-sitl plan -o OUT": (["plan", "-o", "OUT"], None),
    f"suav-sitl plan-and-fly --plan {FIXTURE_PLAN}": (
        ["plan-and-fly", "--plan", str(HERE / FIXTURE_PLAN)],
        None,
    ),
    "suav-sitl plan-and-fly": (["plan-and-fly"], WHOLE_JOB_TARGET),
}


def run_once(tree: Path, argv: list[str]) -> float:
    """Wall time [s] of one ``python -m suav_sitl argv`` run in ``tree`` (``-m`` puts the
    working folder first on the path), with ``tree`` on PYTHONPATH too."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    with tempfile.TemporaryDirectory(prefix="bench-cli-") as folder:
        argv = [str(Path(folder) / "out") if arg == "OUT" else arg for arg in argv]
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "suav_sitl", *argv],
            cwd=tree,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            check=True,
        )
        return time.perf_counter() - start


def measure(
    trees: dict[str, Path], commands: dict, repeats: int
) -> dict[tuple[str, str], list[float]]:
    """Seconds of every (tree, command), the trees and commands alternating run by run."""
    seconds: dict[tuple[str, str], list[float]] = {
        (name, label): [] for name in trees for label in commands
    }
    for tree in trees.values():
        for argv, _ in commands.values():
            run_once(tree, argv)  # warm-up
    for _ in range(repeats):
        for label, (argv, _) in commands.items():
            for name, tree in trees.items():
                seconds[(name, label)].append(run_once(tree, argv))
    return seconds


def table(
    trees: dict[str, Path], commands: dict, seconds: dict[tuple[str, str], list[float]]
) -> list[str]:
    lines = [
        "| command | tree | best [s] | median [s] | target [s] | met (median) |",
        "|---|---|---:|---:|---:|---|",
    ]
    for label, (_, target) in commands.items():
        for name in trees:
            values = seconds[(name, label)]
            median = statistics.median(values)
            met = "" if target is None else "yes" if median <= target else "no"
            goal = "" if target is None else f"{target:g}"
            lines.append(
                f"| `{label}` | {name} | {min(values):.3f} | {median:.3f} | {goal} | {met} |"
            )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10, help="runs of each command")
    parser.add_argument(
        "--before", type=Path, default=None, help="another source tree to time alongside"
    )
    parser.add_argument(
        "--before-label",
        default=None,
        help="what the --before tree is, when it is not a git checkout (e.g. an archive)",
    )
    parser.add_argument(
        "--whole-jobs",
        action="store_true",
        help="also time plan, plan-and-fly --plan and plan-and-fly (tens of seconds a round)",
    )
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    commands = {**COMMANDS, **(WHOLE_JOBS if args.whole_jobs else {})}
    trees = {"after": HERE}
    if args.before is not None:
        trees = {"before": args.before.resolve(), "after": HERE}
    load_before = os.getloadavg()
    seconds = measure(trees, commands, args.repeats)
    load_after = os.getloadavg()
    rows = table(trees, commands, seconds)
    print("\n".join(rows))
    if args.no_write:
        return 0
    labels = {name: commit_of(tree, subject=True) for name, tree in trees.items()}
    if args.before_label:
        labels["before"] = args.before_label
    described = "; ".join(f"{name}: {label}" for name, label in labels.items())
    text = [
        "# How fast the command line answers (issue 14)",
        "",
        f"Whole process, `python -m suav_sitl ...`, {args.repeats} runs of each command after "
        "one warm-up, the trees alternating run by run in one session. Targets: at most "
        f"{TARGET} s for a command that only answers, {WHOLE_JOB_TARGET:g} s for "
        "`plan-and-fly`. Produced by `python tools/bench_cli.py --before TREE` "
        "(`--whole-jobs` for the commands that plan and fly).",
        "",
        *rows,
        "",
        f"Trees: {described} (after: with its uncommitted changes, if any).",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} logical CPUs, shared with other work "
        f"while measured: load average {load_before[0]:.2f} at the start, {load_after[0]:.2f} "
        f"at the end (1-minute). Python {platform.python_version()}; measured "
        f"{dt.date.today().isoformat()}.",
        "",
    ]
    write_page(RESULTS, text)
    print(f"wrote {RESULTS.relative_to(HERE)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
