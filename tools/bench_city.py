"""Benchmark: planning cost against the number of buildings K (the real-cities issue).

A synthetic grid city of K turned towers 155-180 m tall (all of them obstacles at the 150 m
flight height) over the default scenario's square (see :func:`synthetic_city`), planned
with the scale settings a real city uses: ``influence_ratio = 1000`` (the flow
leaves out buildings whose Gamma - 1 is over 1000 times the nearest one's) and
``decision_corridor = 60`` m. K = 10 is the embedded default scenario with the paper's full
sums. Reports, per K: the decision variables, one batched rollout of 100 candidates (best
and median of 5) and one paper-scale plan (N = 100, T_max = 100, IWOA). Writes
tools/results/bench_city.md.

    python tools/bench_city.py [--no-write] [--sizes 10,50,100,300]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np
from results_page import write_page

from suav_sitl import rifds
from suav_sitl.planner import decision_bounds, full_reaction, plan
from suav_sitl.scenario import Building, Scenario, default_scenario

RESULTS = Path(__file__).parent / "results" / "bench_city.md"
CUBOID = (3.0, 3.0, 3.0)


def synthetic_city(K: int, seed: int = 0) -> Scenario:
    """The default scenario with a grid city of K turned towers instead of its city block.

    The towers stand on a square grid turned 45 deg, so that its streets run from start to
    goal, over the square from (-100, -100) to (850, 850) m; each is jittered, turned at
    random and 155-180 m tall (an obstacle at the 150 m flight height), with half-sides of
    6 m to a fifth of the grid's spacing. Grid nodes near the start and the goal stay empty.
    """
    base = default_scenario()
    if len(base.buildings) == K:
        return base
    rng = np.random.default_rng(seed)
    start, goal = np.asarray(base.flight.start), np.asarray(base.flight.goal)
    low, high = -100.0, 850.0
    spacing = (high - low) / math.sqrt(K)
    diagonal = np.array([[1.0, 1.0], [-1.0, 1.0]]) / math.sqrt(2.0)
    centre = np.array([(low + high) / 2] * 2)
    reach = (high - low) * math.sqrt(2.0) / 2
    steps = np.arange(-reach, reach + spacing, spacing)
    nodes = [centre + diagonal @ np.array([u, v]) for u in steps for v in steps]
    nodes = [n for n in nodes if np.all((low <= n) & (n <= high))]
    nodes = [n for n in nodes if min(np.linalg.norm(n - start), np.linalg.norm(n - goal)) > 60.0]
    chosen = rng.choice(len(nodes), size=min(K, len(nodes)), replace=False)
    towers = []
    for index in sorted(chosen):
        x, y = nodes[index] + rng.uniform(-0.1, 0.1, 2) * spacing
        height = rng.uniform(155.0, 180.0)
        a, b = rng.uniform(6.0, max(6.5, spacing / 5), 2)
        yaw = rng.uniform(-math.pi, math.pi)
        towers.append(
            Building(
                f"T{len(towers)}", "cuboid", (x, y, height / 2), (a, b, height / 2), CUBOID, yaw
            )
        )
    planner = replace(base.planner, influence_ratio=1000.0, decision_corridor=60.0)
    return base.with_changes(buildings=tuple(towers), planner=planner)


def time_population(scenario: Scenario, repeats: int = 5) -> tuple[float, float, int]:
    bounds = np.array(decision_bounds(scenario))
    rng = np.random.default_rng(0)
    decisions = bounds[:, 0] + rng.random((100, len(bounds))) * np.ptp(bounds, axis=1)
    population = full_reaction(scenario, decisions)
    constants = rifds.rollout_constants(scenario)
    rifds.batched_rollout(constants, population[:2])  # compile (or load the cache)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        batch = rifds.batched_rollout(constants, population)
        times.append(time.perf_counter() - start)
    return min(times), statistics.median(times), int(batch.n_steps.sum())


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--sizes", default="10,50,100,300")
    args = parser.parse_args()
    rows = []
    for K in (int(v) for v in args.sizes.split(",")):
        scenario = synthetic_city(K)
        best, median, steps = time_population(scenario)
        start = time.perf_counter()
        result = plan(scenario, method="iwoa", seed=0, pop_size=100, max_iter=100)
        seconds = time.perf_counter() - start
        decisions = len(result.extra["decision_buildings"])
        rows.append(
            f"| {K} | {decisions} | {best * 1e3:.1f} ms ({median * 1e3:.1f} ms) | "
            f"{steps / best / 1e6:.2f} M | {seconds:.1f} s | {'yes' if result.feasible else 'no'} |"
        )
        print(rows[-1], flush=True)
    lines = [
        "# Planning cost against the number of buildings",
        "",
        "`python tools/bench_city.py`; synthetic cities of K turned towers (K = 10 is the "
        "embedded default scenario with the paper's full sums), `influence_ratio = 1000`, "
        "`decision_corridor = 60` m. "
        f"{os.cpu_count()} cores, numba {numba.__version__} with "
        f"{numba.config.NUMBA_NUM_THREADS} threads; load average {os.getloadavg()[0]:.2f} "
        "when it finished.",
        "",
        "| K | decision buildings | 100 candidates, best (median) of 5 | steps/s | "
        "one plan, N 100, T 100 | feasible |",
        "|---:|---:|---:|---:|---:|---|",
        *rows,
        "",
        "Goal: time grows at most linearly with K; a 300-building plan at N = 100, "
        "T_max = 100 in at most 10 s.",
        "",
    ]
    if not args.no_write:
        write_page(RESULTS, lines)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
