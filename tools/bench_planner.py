"""Benchmark: one paper-scale plan (N = 100, T_max = 100, default scenario, dT = 0.1 s).

Reports the wall time of the plan, the rollout evaluations per second, and the speed-up of the
batched numba rollout over the plain one-candidate reference rollout, measured in the same
run; and, apart from these warm numbers, what the first call costs in a fresh process: with
an empty numba cache (cold: compilation) and again in a second process that finds the cache
the first one wrote. The CPU time per candidate-step of a single-threaded rollout, the
measure that the machine's load moves least, is taken in fresh processes, round by round;
with ``--before TREE`` (another source tree of the project, e.g. a checkout of the commit
before a change) the two trees alternate, so both see the same machine. Writes
tools/results/bench_planner.md.

    python tools/bench_planner.py [--before TREE] [--rounds 3] [--no-write]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from results_page import commit_of, write_page

from suav_sitl import rifds
from suav_sitl.planner import decision_bounds, plan
from suav_sitl.scenario import default_scenario

TOOLS = Path(__file__).resolve().parent
RESULTS = TOOLS / "results" / "bench_planner.md"
REPEATS = 20  # timed batched rollouts of one population
PLAN_REPEATS = 3  # timed plans per method
CPU_REPEATS = 15  # timed single-threaded rollouts of one population per process


def paper_population(scenario) -> np.ndarray:
    """The benchmark's population: 100 candidates drawn uniformly within the bounds, seed 0."""
    bounds = np.array(decision_bounds(scenario))
    draws = np.random.default_rng(0).random((100, len(bounds)))
    return bounds[:, 0] + draws * np.ptp(bounds, axis=1)


#: Run in a fresh process with one numba thread, in the tree under test: the CPU time
#: (``time.process_time``) per candidate-step of the batched rollout of
#: :func:`paper_population`, after a call that loads the compiled code; prints the best and
#: the median of ``argv[2]`` calls [ns]. ``argv[1]`` is this folder, for the population.
CPU_PER_STEP = r"""
import statistics, sys, time
sys.path.insert(0, sys.argv[1])
from bench_planner import paper_population
from suav_sitl import rifds
from suav_sitl.scenario import default_scenario
scenario = default_scenario()
population = paper_population(scenario)
constants = rifds.rollout_constants(scenario)
steps = int(rifds.batched_rollout(constants, population).n_steps.sum())
seconds = []
for _ in range(int(sys.argv[2])):
    start = time.process_time()
    rifds.batched_rollout(constants, population)
    seconds.append(time.process_time() - start)
print(min(seconds) / steps * 1e9, statistics.median(seconds) / steps * 1e9)
"""


def cpu_per_step(tree: Path) -> tuple[float, float]:
    """(best, median) CPU ns per candidate-step of a single-threaded rollout, with the
    package of source tree ``tree`` (see :data:`CPU_PER_STEP`)."""
    env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-c", CPU_PER_STEP, str(TOOLS), str(CPU_REPEATS)],
        cwd=tree,
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    best, median = out.stdout.split()
    return float(best), float(median)


def cpu_rows(trees: dict[str, Path], rounds: int) -> list[str]:
    """Table rows: each tree's CPU per candidate-step, one round after another, the trees
    alternating within a round."""
    results: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
    for _ in range(rounds):
        for name, tree in trees.items():
            results[name].append(cpu_per_step(tree))
    rows = []
    for name, values in results.items():
        rounds_text = ", ".join(f"{best:.0f} ({median:.0f})" for best, median in values)
        rows.append(
            f"| CPU per candidate-step, one thread, {name}: best (median) of {CPU_REPEATS}, "
            f"{rounds} rounds | {rounds_text} ns |"
        )
    return rows


#: Run in a fresh process: the import, then the first batched and reference rollouts (the
#: compiled code a plan calls), each timed; prints the three times [s], then how many vector
#: divisions and square roots (on ymm or zmm registers, AVX2 or AVX-512) and how many
#: instructions that name ``NRT_incref`` or ``NRT_decref`` (a call, or the load of the address
#: numba calls through; 0 when the kernel keeps no reference counts) the kernel's code holds,
#: if this process compiled it (-1 if it loaded it from the cache, which keeps no assembly).
FIRST_CALLS = r"""
import time
start = time.perf_counter()
import numpy as np
from suav_sitl import rifds
from suav_sitl.planner import decision_bounds
from suav_sitl.scenario import default_scenario
imported = time.perf_counter()
scenario = default_scenario()
bounds = np.array(decision_bounds(scenario))
constants = rifds.rollout_constants(scenario)
rifds.batched_rollout(constants, bounds[:, :1].T)
batched = time.perf_counter()
rifds.reference_rollout(scenario, bounds[:, 0], constants.timeline)
reference = time.perf_counter()
import re
from suav_sitl.rifds import rollout
kernel = rollout._fly_one
asm = kernel.inspect_asm(kernel.signatures[0]) if kernel.signatures else None
divisions = len(re.findall(r"vdivpd\b[^\n]*%[yz]mm", asm)) if asm else -1
roots = len(re.findall(r"vsqrtpd\b[^\n]*%[yz]mm", asm)) if asm else -1
# Instruction lines only: not the labels, directives and comments of a definition.
naming_nrt = r"^[ \t]+[^.#\s][^\n]*\bNRT_(?:incref|decref)\b"
counts = len(re.findall(naming_nrt, asm, re.MULTILINE)) if asm else -1
print(imported - start, batched - imported, reference - batched, divisions, roots, counts)
"""


def first_calls(cache_dir: str) -> tuple[float, float, float, int, int, int]:
    """(import, first batched rollout, first reference rollout) [s] in a fresh process whose
    numba cache is ``cache_dir``, and the kernel's vector divisions and roots and its
    references to the reference-count functions (see :data:`FIRST_CALLS`)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    out = subprocess.run(
        [sys.executable, "-c", FIRST_CALLS], env=env, check=True, capture_output=True, text=True
    )
    imported, batched, reference, *counts = out.stdout.split()
    return float(imported), float(batched), float(reference), *(int(n) for n in counts)


def compile_rows() -> list[str]:
    """Table rows: the first calls of a process with an empty cache and of a second process
    that loads what the first one cached."""
    with tempfile.TemporaryDirectory() as cache_dir:
        cold = first_calls(cache_dir)
        cached = first_calls(cache_dir)
    rows = []
    for label, (imported, batched, reference, *_) in (
        ("first process, empty cache (compiles)", cold),
        ("second process, cache from the first", cached),
    ):
        rows.append(
            f"| {label}: import, first batched rollout, first reference rollout | "
            f"{imported:.2f} s, {batched:.2f} s, {reference:.2f} s |"
        )
    # Whether LLVM vectorised the flow's loop over buildings (flow.prepared_terms_into): a
    # change elsewhere in the kernel can undo it without changing a number.
    rows.append(
        "| the kernel's vector divisions and square roots (`vdivpd`, `vsqrtpd` on ymm or zmm) | "
        f"{cold[3]}, {cold[4]} |"
    )
    # Whether the kernel still runs without reference counts (rollout._fly_one, _nrt=False).
    rows.append(
        "| the kernel's references to `NRT_incref` and `NRT_decref` (0: it keeps no reference "
        "counts) | "
        f"{cold[5]} |"
    )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--before", type=Path, default=None, help="another source tree to time alongside"
    )
    parser.add_argument("--rounds", type=int, default=3, help="rounds of the CPU measure")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    here = TOOLS.parent
    trees = {f"this tree ({commit_of(here)})": here}
    if args.before is not None:
        before = args.before.resolve()
        trees = {f"before ({commit_of(before)})": before, f"after ({commit_of(here)})": here}
    per_step = cpu_rows(trees, args.rounds)
    compiled = compile_rows()
    scenario = default_scenario()
    population = paper_population(scenario)
    constants = rifds.rollout_constants(scenario)
    rifds.batched_rollout(constants, population[:2])  # compile (or load the cache)
    rifds.reference_rollout(scenario, population[0], constants.timeline)  # and this one's

    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        batch = rifds.batched_rollout(constants, population)
        times.append(time.perf_counter() - start)
    batched, batched_median = min(times), statistics.median(times)
    steps = int(batch.n_steps.sum())

    start = time.perf_counter()
    reference_count = 10
    for params in population[:reference_count]:
        rifds.reference_rollout(scenario, params, constants.timeline)
    reference = (time.perf_counter() - start) / reference_count * len(population)

    plans = {}
    for method in ("iwoa", "de"):
        seconds = []
        for _ in range(PLAN_REPEATS):
            start = time.perf_counter()
            result = plan(scenario, method=method, seed=0)
            seconds.append(time.perf_counter() - start)
        plans[method] = (min(seconds), statistics.median(seconds), result)

    lines = [
        "# Planner benchmark",
        "",
        "`python tools/bench_planner.py` on the default scenario "
        f"({len(scenario.buildings)} buildings, dT = {scenario.flight.dt} s); "
        f"{os.cpu_count()} cores, numba {numba.__version__} with "
        f"{numba.config.NUMBA_NUM_THREADS} threads, Python {platform.python_version()}; "
        f"load average {os.getloadavg()[0]:.2f} when it finished (other work slows it). "
        "The rollouts and plans are warm (compiled code loaded); the last two rows are the "
        "first calls of a fresh process.",
        "",
        "| measure | value |",
        "|---|---|",
        f"| batched rollout, 100 candidates, best (median) of {REPEATS} | {batched * 1e3:.1f} ms "
        f"({batched_median * 1e3:.1f} ms; {steps} steps, {steps / batched / 1e6:.2f} M steps/s) |",
        f"| reference rollout, 100 candidates (extrapolated from {reference_count}) | "
        f"{reference:.1f} s |",
        f"| speed-up of the batched rollout | {reference / batched:.0f}x |",
        f"| evaluations per second (batched) | {len(population) / batched:.0f} |",
        *per_step,
        *compiled,
    ]
    for method, (best, median, result) in plans.items():
        lines.append(
            f"| one paper-scale plan, {method} (N 100, T 100, {result.extra['nfev']} evaluations),"
            f" best (median) of {PLAN_REPEATS} | {best:.2f} s ({median:.2f} s) wall |"
        )
    lines += ["", "Target: at most 10 s per plan on this 2-core machine; goal 1 s (issue 14).", ""]
    if not args.no_write:
        write_page(RESULTS, lines)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
