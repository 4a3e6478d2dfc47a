"""Benchmark: what a wind costs the planner and a lockstep flight (issue target: at most 20 %).

Three airs on the default scenario (dT = 0.1 s): still air, a steady 5 m/s wind from 45 deg,
and the same wind with moderate Dryden turbulence (seed 1). For each, interleaved A/B/C in
every round so that the machine's load falls on all alike:

- the planner's time per population: one ``rifds.batched_rollout`` of 100 candidates (the
  method of ``tools/bench_planner.py``; the planner sees the steady wind, the turbulence is
  the flight's);
- the vehicle's step alone (``Vehicle.step``, dynamics and wind, no MAVLink);
- a lockstep flight of a 60 s weaving plan over UDP, SITL in a thread (the method of
  ``tools/bench_sitl.py``).

Reports best and median of each, and the load average. Writes tools/results/bench_wind.md.

    python tools/bench_wind.py [--rounds N] [--no-write]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
from results_page import write_page

from suav_sitl import rifds
from suav_sitl.planner import decision_bounds
from suav_sitl.scenario import Wind, default_scenario
from suav_sitl.sitl.ground import GroundLink
from suav_sitl.sitl.mav import MODE_GUIDED
from suav_sitl.sitl.testing import plan_from_banks, running_sitl, weaving_banks
from suav_sitl.sitl.vehicle import Vehicle
from suav_sitl.wind import WindTimeline

RESULTS = Path(__file__).parent / "results" / "bench_wind.md"
TARGET = 0.20  # a wind adds at most 20 %
STEADY = Wind(speed=5.0, direction=math.radians(45.0))
AIRS = {
    "still air": None,
    "steady 5 m/s": STEADY,
    "5 m/s + moderate turbulence": dataclasses.replace(STEADY, turbulence="moderate", seed=1),
}


def scenarios() -> dict:
    base = default_scenario()
    return {
        name: base if wind is None else dataclasses.replace(base, wind=wind)
        for name, wind in AIRS.items()
    }


def rollout_steps(scenario) -> int:
    """Candidate-steps of the population's rollout (a wind changes the flight times)."""
    return int(rifds.batched_rollout(*_population(scenario)).n_steps.sum())


def _population(scenario):
    bounds = np.array(decision_bounds(scenario))
    rng = np.random.default_rng(0)
    population = bounds[:, 0] + rng.random((100, len(bounds))) * np.ptp(bounds, axis=1)
    return rifds.rollout_constants(scenario), population


def rollout_timer(scenario) -> Callable[[], float]:
    """Seconds of one batched rollout of a fixed population of 100."""
    constants, population = _population(scenario)
    rifds.batched_rollout(constants, population[:2])  # compile (or load the cache)

    def timed() -> float:
        start = time.perf_counter()
        rifds.batched_rollout(constants, population)
        return time.perf_counter() - start

    return timed


def vehicle_timer(scenario, n: int = 3000) -> Callable[[], float]:
    """Seconds per vehicle step, over ``n`` steps."""

    def timed() -> float:
        vehicle = Vehicle(scenario)
        vehicle.mode, vehicle.armed, vehicle.roll_command = MODE_GUIDED, True, 0.2
        start = time.perf_counter()
        for _ in range(n):
            vehicle.step()
        return (time.perf_counter() - start) / n

    return timed


def wind_timer(scenario, n: int = 3000) -> Callable[[], float]:
    """Seconds per ``WindTimeline.at`` (the wind of one step, what a wind adds to a step)."""

    def timed() -> float:
        winds = WindTimeline(scenario)
        start = time.perf_counter()
        for k in range(n):
            winds.at(k)
        return (time.perf_counter() - start) / n

    return timed


def lockstep_timer(scenario, plan) -> Callable[[], float]:
    """Wall seconds of one lockstep flight of ``plan`` in ``scenario``'s air."""

    def timed() -> float:
        with running_sitl(scenario, speed=None) as sitl, GroundLink(sitl.port) as ground:
            ground.connect(5.0)
            return ground.fly(plan, speed=None).wall_time

    return timed


def interleaved(timers: dict[str, Callable[[], float]], rounds: int) -> dict[str, list[float]]:
    """Each timer once per round, in a rotating order (A B C, B C A, ...)."""
    names = list(timers)
    times: dict[str, list[float]] = {name: [] for name in names}
    for r in range(rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            times[name].append(timers[name]())
    return times


def table(title: str, unit: str, scale: float, times: dict[str, list[float]]) -> list[str]:
    base = min(times["still air"])
    lines = [f"| {title} | best [{unit}] | median [{unit}] | best vs still air |"]
    lines.append("|---|---|---|---|")
    for name, values in times.items():
        best, median = min(values), statistics.median(values)
        ratio = best / base - 1.0
        verdict = "" if ratio <= TARGET else " (over the target)"
        lines.append(
            f"| {name} | {best * scale:.3f} | {median * scale:.3f} | {ratio:+.1%}{verdict} |"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15, help="rounds of the fast measures")
    parser.add_argument("--flights", type=int, default=9, help="rounds of lockstep flights")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    airs = scenarios()
    load_before = os.getloadavg()
    rollouts = interleaved({n: rollout_timer(s) for n, s in airs.items()}, 4 * args.rounds)
    counts = {n: rollout_steps(s) for n, s in airs.items()}
    per_step = {n: [v / counts[n] for v in values] for n, values in rollouts.items()}
    steps = interleaved({n: vehicle_timer(s) for n, s in airs.items()}, args.rounds)
    winds = interleaved({n: wind_timer(s) for n, s in airs.items()}, args.rounds)
    plan = plan_from_banks(airs["still air"], weaving_banks(airs["still air"], 60.0, seed=0))
    flights = interleaved({n: lockstep_timer(s, plan) for n, s in airs.items()}, args.flights)
    load_after = os.getloadavg()
    lines = [
        "# Wind benchmark",
        "",
        "`python tools/bench_wind.py`: the default scenario (dT = 0.1 s) in still air, a "
        "steady 5 m/s wind from 45 deg, and that wind with moderate Dryden turbulence; the "
        "three measured in turn in every round (interleaved), best and median. "
        f"{os.cpu_count()} cores, numba {numba.__version__} with "
        f"{numba.config.NUMBA_NUM_THREADS} threads, Python {platform.python_version()}; "
        f"load average (1 min) {load_before[0]:.2f} before, {load_after[0]:.2f} after "
        "(the machine is shared: the medians carry the load, the best times less so).",
        "",
        f"Target: a wind adds at most {TARGET:.0%} to the planner's time per population and "
        "to a lockstep flight.",
        "",
        f"## Planner: one batched rollout of a population of 100 ({4 * args.rounds} rounds)",
        "",
        *table("air", "ms", 1e3, rollouts),
        "",
        "The wind changes the candidates' flight times, so the same population flies "
        + ", ".join(f"{counts[n]:,} steps ({n})" for n in counts)
        + "; per candidate-step:",
        "",
        *table("air", "ns", 1e9, per_step),
        "",
        f"## Vehicle step alone, dynamics and wind ({args.rounds} rounds of 3000 steps)",
        "",
        *table("air", "us", 1e6, steps),
        "",
        "Of which the step's wind, ``WindTimeline.at`` (Dryden samples drawn in chunks):",
        "",
        "| air | best [us] | median [us] |",
        "|---|---|---|",
        *(
            f"| {n} | {min(v) * 1e6:.2f} | {statistics.median(v) * 1e6:.2f} |"
            for n, v in winds.items()
        ),
        "",
        f"## Lockstep flight over UDP, SITL in a thread ({len(plan.t)} steps, "
        f"{args.flights} rounds)",
        "",
        *table("air", "s", 1.0, flights),
        "",
    ]
    text = "\n".join(lines)
    if not args.no_write:
        write_page(RESULTS, lines)
    print(text)


if __name__ == "__main__":
    main()
