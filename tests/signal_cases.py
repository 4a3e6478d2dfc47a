"""Rounds of SIGTERM and SIGKILL at random moments of ``plan-and-fly --log``.

Shared by ``tests/test_signals.py`` (a few seeded rounds) and ``tools/signal_rounds.py``
(100). Each round starts ``suav-sitl plan-and-fly --plan FIXTURE --log F.mcap`` (one in
three plans first instead, with a small budget), sends one signal after a random delay and
then checks: the command ends within :data:`PARENT_TIMEOUT`, its SITL child within
:data:`CHILD_TIMEOUT` after it (no orphan, no stuck process), the log (when one was begun)
reads, and says its run was aborted when SIGTERM interrupted it, and no ``suav-sitl-*``
temporary folder is left behind.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

FIXTURE_PLAN = Path(__file__).parent / "fixtures" / "default-seed1-plan.json"
PARENT_TIMEOUT = 20.0  # [s] for plan-and-fly to end after SIGTERM
CHILD_TIMEOUT = 10.0  # [s] for its SITL child to end after plan-and-fly did


@dataclass
class Counts:
    rounds: int = 0
    sigterm: int = 0
    sigkill: int = 0
    logs_read: int = 0
    no_log: int = 0
    completed: int = 0  # the flight ended before the signal
    aborted: int = 0  # logs that say their run was aborted
    problems: list[str] = field(default_factory=list)


def _children(parent: int) -> list[int]:
    """The SITL processes started by ``parent`` (``--parent-pid parent`` on their command)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if b"suav_sitl.sitl" in argv and str(parent).encode() in argv and state != "Z":
            found.append(int(entry.name))
    return found


def _wait_gone(pids: list[int], timeout: float) -> list[int]:
    deadline = time.monotonic() + timeout
    while pids and time.monotonic() < deadline:
        time.sleep(0.05)
        pids = [p for p in pids if p in _children_or_self(p)]
    return pids


def _children_or_self(pid: int) -> list[int]:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return []
    return [] if state == "Z" else [pid]


#: The two ways a round runs ``plan-and-fly``: planning first (small budget), or flying
#: the fixture plan.
PLANNING = ("--pop", "5", "--iters", "2")
FLYING = ("--plan", str(FIXTURE_PLAN))
#: Seconds an uninterrupted run of each way takes on this machine, measured on first use.
_DURATIONS: dict[tuple[str, ...], float] = {}


def run_duration(way: tuple[str, ...], folder: Path, python: str = sys.executable) -> float:
    """Seconds [s] an uninterrupted ``plan-and-fly --log`` of ``way`` takes here (measured
    once per process, in ``folder``, after a first run that warms the caches): the signal
    of a round falls at a random fraction of it, so that most rounds are interrupted on a
    fast machine and a slow one alike."""
    if way not in _DURATIONS:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "tmp").mkdir(exist_ok=True)
        command = [python, "-m", "suav_sitl", "plan-and-fly", "--log", "timed.mcap", *way]
        env = {**os.environ, "TMPDIR": str(folder / "tmp")}
        for _ in range(2):
            start = time.monotonic()
            subprocess.run(
                command, cwd=folder, env=env, check=True, capture_output=True, timeout=300
            )
            _DURATIONS[way] = time.monotonic() - start
    return _DURATIONS[way]


def one_round(rng: random.Random, folder: Path, counts: Counts, python: str = sys.executable):
    """One kill round in ``folder`` (made here); adds to ``counts``. The signal comes
    after a random fraction (0.02 to 1.1) of an uninterrupted run's :func:`run_duration`."""
    from suav_sitl.record.reader import read_log

    way = PLANNING if rng.random() < 1 / 3 else FLYING
    duration = run_duration(way, folder.parent / "timed", python)
    folder.mkdir(parents=True)
    tmp = folder / "tmp"
    tmp.mkdir()
    log = folder / "flight.mcap"
    command = [python, "-m", "suav_sitl", "plan-and-fly", "--log", str(log), *way]
    env = {**os.environ, "TMPDIR": str(tmp)}
    parent = subprocess.Popen(
        command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=folder
    )
    delay = rng.uniform(0.02, 1.1) * duration
    kind = rng.choice((signal.SIGTERM, signal.SIGKILL))
    deadline = time.monotonic() + delay
    children: set[int] = set()
    while time.monotonic() < deadline and parent.poll() is None:
        children.update(_children(parent.pid))
        time.sleep(0.05)
    counts.rounds += 1
    what = f"round {counts.rounds}: {signal.Signals(kind).name} after {delay:.1f} s"
    if parent.poll() is not None:
        counts.completed += 1
    else:
        children.update(_children(parent.pid))
        counts.sigterm += kind == signal.SIGTERM
        counts.sigkill += kind == signal.SIGKILL
        parent.send_signal(kind)
    try:
        parent.wait(PARENT_TIMEOUT)
    except subprocess.TimeoutExpired:
        counts.problems.append(f"{what}: plan-and-fly still running after {PARENT_TIMEOUT:g} s")
        parent.kill()
        parent.wait()
    children.update(_children(parent.pid))
    left = _wait_gone(sorted(children), CHILD_TIMEOUT)
    for pid in left:
        counts.problems.append(f"{what}: SITL child {pid} still running (orphaned or stuck)")
        os.kill(pid, signal.SIGKILL)
    if log.exists():
        try:
            flown = read_log(log)
            counts.logs_read += 1
        except Exception as error:  # noqa: BLE001 - an unreadable log is the failure counted
            counts.problems.append(f"{what}: the log does not read: {error}")
        else:
            counts.aborted += flown.aborted
            # Exit status 143: the signal interrupted the run, whose log must not read as
            # a completed flight.
            if parent.returncode == 128 + signal.SIGTERM and flown.status == "completed":
                counts.problems.append(f"{what}: an interrupted run's log reads as completed")
    else:
        counts.no_log += 1
    leftovers = [p.name for p in tmp.iterdir() if p.name.startswith("suav-sitl-")]
    if leftovers:
        counts.problems.append(f"{what}: left {leftovers} in the temporary folder")
