"""The paper's experiments: three frameworks (section 6.1, Table 2) and solver statistics
(section 6.2, Table 3), and the time-energy front that replaces Table 2's three weighted
plans, as library functions that return tables and write figures."""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np
from scipy import stats

from suav_sitl.front import Front, plan_front
from suav_sitl.plan import Plan
from suav_sitl.planner import plan
from suav_sitl.scenario import Scenario, parse_scenario

#: The paper's three frameworks: label -> objective.
FRAMEWORKS = {"proposed": "balanced", "time-optimal": "time", "energy-optimal": "energy"}


# ---------------------------------------------------------------------------------------------
# Table 2: three frameworks
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FrameworkRow:
    """One row of Table 2."""

    framework: str
    objective: str
    flight_time: float  # [s]
    energy_total: float  # final E_total [J]
    energy_min: float  # [J]
    shadow_time: float  # [s]
    feasible: bool
    cost: float
    reason: str


def framework_row(label: str, plan_: Plan) -> FrameworkRow:
    return FrameworkRow(
        framework=label,
        objective=plan_.objective,
        flight_time=plan_.flight_time,
        energy_total=plan_.energy_total,
        energy_min=plan_.energy_min,
        shadow_time=plan_.shadow_time,
        feasible=plan_.feasible,
        cost=plan_.cost,
        reason=plan_.infeasible_reason,
    )


def compare_frameworks(
    scenario: Scenario,
    method: str = "iwoa",
    seed: int = 0,
    pop_size: int | None = None,
    max_iter: int | None = None,
    progress: Callable[[str], object] | None = None,
) -> dict[str, Plan]:
    """Plan the proposed, time-optimal and energy-optimal frameworks with the same solver,
    seed and budget (section 6.1). Returns plans keyed by framework label."""
    plans = {}
    for label, objective in FRAMEWORKS.items():
        plans[label] = plan(
            scenario, method, objective, seed=seed, pop_size=pop_size, max_iter=max_iter
        )
        if progress is not None:
            progress(label)
    return plans


def format_framework_table(rows: Sequence[FrameworkRow]) -> str:
    """Table 2 as fixed-width text."""
    header = (
        f"{'framework':16s} {'time [s]':>9s} {'E final [J]':>12s} {'E min [J]':>10s} "
        f"{'shadow [s]':>10s}  feasible"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        feasible = "yes" if r.feasible else f"no ({r.reason})"
        lines.append(
            f"{r.framework:16s} {r.flight_time:9.1f} {r.energy_total:12.1f} {r.energy_min:10.1f} "
            f"{r.shadow_time:10.1f}  {feasible}"
        )
    return "\n".join(lines)


def write_framework_results(scenario: Scenario, plans: dict[str, Plan], out: Path) -> list[Path]:
    """frameworks.json, frameworks.csv, Fig. 7 (top and 3-D views) and Fig. 8 in ``out``."""
    from suav_sitl import plots

    out.mkdir(parents=True, exist_ok=True)
    rows = [framework_row(label, p) for label, p in plans.items()]
    first = next(iter(plans.values()))  # every framework shares method, seed and budget
    meta = {
        "scenario": scenario.source,
        "method": first.method,
        "seed": first.seed,
        "pop_size": first.pop_size,
        "max_iter": first.max_iter,
    }
    json_path = out / "frameworks.json"
    json_path.write_text(
        json.dumps({**meta, "rows": [_jsonable(asdict(r)) for r in rows]}, indent=1)
    )
    csv_path = _write_csv(out / "frameworks.csv", [asdict(r) for r in rows])
    return [
        json_path,
        csv_path,
        plots.plot_top_view(scenario, plans, out / "fig7-top-view.png"),
        plots.plot_3d_view(scenario, plans, out / "fig7-3d-view.png"),
        plots.plot_energy(plans, out / "fig8-energy.png"),
    ]


# ---------------------------------------------------------------------------------------------
# Table 3: solver statistics
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SolverRun:
    """One optimiser run: its final fitness (the penalty it minimised) and its curve."""

    method: str
    seed: int
    fitness: float
    feasible: bool
    wall_time: float  # [s]
    history: tuple[float, ...]


def _solver_run(
    scenario_text: str, source: str, method: str, objective: str, seed: int, pop, iters
) -> SolverRun:
    scenario = parse_scenario(scenario_text, source)
    start = time.perf_counter()
    result = plan(scenario, method, objective, seed=seed, pop_size=pop, max_iter=iters)
    history = tuple(float(v) for v in result.history)
    return SolverRun(
        method, seed, history[-1], result.feasible, time.perf_counter() - start, history
    )


def _single_thread_worker() -> None:
    import numba

    numba.set_num_threads(1)  # one process per core; no oversubscription


def run_solvers(
    scenario: Scenario,
    methods: Sequence[str],
    runs: int = 20,
    objective: str = "balanced",
    seed: int = 0,
    pop_size: int | None = None,
    max_iter: int | None = None,
    workers: int | None = None,
    progress: Callable[[SolverRun], object] | None = None,
) -> list[SolverRun]:
    """Run every method ``runs`` times with seeds seed, seed + 1, ... at the same budget
    (section 6.2), spread over ``workers`` processes (default: every core)."""
    jobs = [
        (scenario.text, scenario.source, m, objective, seed + r, pop_size, max_iter)
        for m in methods
        for r in range(runs)
    ]
    workers = workers or os.cpu_count() or 1
    results = []
    if workers == 1:
        for job in jobs:
            results.append(_solver_run(*job))
            if progress is not None:
                progress(results[-1])
    else:
        context = get_context("spawn")
        with ProcessPoolExecutor(workers, context, initializer=_single_thread_worker) as pool:
            futures = [pool.submit(_solver_run, *job) for job in jobs]
            for future in as_completed(futures):
                results.append(future.result())
                if progress is not None:
                    progress(results[-1])
    order = {m: i for i, m in enumerate(methods)}
    return sorted(results, key=lambda r: (order[r.method], r.seed))


@dataclass(frozen=True)
class SolverRow:
    """One row of Table 3. Statistics are over all runs of the final fitness."""

    method: str
    runs: int
    feasible_runs: int
    best: float
    worst: float
    mean: float
    median: float
    std: float
    p_vs_iwoa: float  # Wilcoxon rank-sum p-value against IWOA's runs; NaN for IWOA itself
    time_per_run: float  # [s]


def solver_table(runs: Sequence[SolverRun], reference: str = "iwoa") -> list[SolverRow]:
    """Table 3 from a list of runs, with a Wilcoxon rank-sum test against ``reference``."""
    by_method: dict[str, list[SolverRun]] = {}
    for r in runs:
        by_method.setdefault(r.method, []).append(r)
    reference_fitness = [r.fitness for r in by_method.get(reference, [])]
    rows = []
    for method, group in by_method.items():
        fitness = np.array([r.fitness for r in group])
        p_value = math.nan
        if method != reference and len(reference_fitness) > 1 and len(fitness) > 1:
            p_value = float(stats.ranksums(fitness, reference_fitness).pvalue)
        rows.append(
            SolverRow(
                method=method,
                runs=len(group),
                feasible_runs=sum(r.feasible for r in group),
                best=float(fitness.min()),
                worst=float(fitness.max()),
                mean=float(fitness.mean()),
                median=float(np.median(fitness)),
                std=float(fitness.std(ddof=1)) if len(fitness) > 1 else 0.0,
                p_vs_iwoa=p_value,
                time_per_run=float(np.mean([r.wall_time for r in group])),
            )
        )
    return rows


def format_solver_table(rows: Sequence[SolverRow]) -> str:
    """Table 3 as fixed-width text."""
    header = (
        f"{'method':10s} {'best':>9s} {'worst':>9s} {'mean':>9s} {'median':>9s} {'std':>8s} "
        f"{'feasible':>9s} {'p vs IWOA':>10s} {'s/run':>6s}"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        p_value = "-" if math.isnan(r.p_vs_iwoa) else f"{r.p_vs_iwoa:.3g}"
        lines.append(
            f"{r.method:10s} {_fmt(r.best):>9s} {_fmt(r.worst):>9s} {_fmt(r.mean):>9s} "
            f"{_fmt(r.median):>9s} {_fmt(r.std, 3):>8s} {r.feasible_runs:>4d}/{r.runs:<4d} "
            f"{p_value:>10s} {r.time_per_run:6.1f}"
        )
    return "\n".join(lines)


def write_solver_results(runs: Sequence[SolverRun], out: Path, meta: dict) -> list[Path]:
    """solvers.json, solvers.csv and Fig. 9 (median fitness, interquartile bands) in ``out``."""
    from suav_sitl import plots

    out.mkdir(parents=True, exist_ok=True)
    rows = solver_table(runs)
    json_path = out / "solvers.json"
    json_path.write_text(
        json.dumps(
            {
                **meta,
                "rows": [_jsonable(asdict(r)) for r in rows],
                "runs": [_jsonable(asdict(r)) for r in runs],
            },
            indent=1,
        )
    )
    csv_path = _write_csv(out / "solvers.csv", [asdict(r) for r in rows])
    return [json_path, csv_path, plots.plot_fitness_curves(runs, out / "fig9-fitness.png")]


# ---------------------------------------------------------------------------------------------
# The time-energy front
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FrontRun:
    """One front run: its hypervolume [s J] against ``suav_sitl.front.REFERENCE_POINT``."""

    method: str
    seed: int
    hypervolume: float
    size: int  # plans on the front
    wall_time: float  # [s]


def run_fronts(
    scenario: Scenario,
    methods: Sequence[str],
    runs: int = 1,
    seed: int = 0,
    pop_size: int = 100,
    max_iter: int = 100,
    progress: Callable[[FrontRun], object] | None = None,
) -> tuple[dict[str, Front], list[FrontRun]]:
    """Fronts of every method with seeds seed, seed + 1, ..., one after another.

    Returns the front of the first seed per method and every run's hypervolume.
    """
    first: dict[str, Front] = {}
    results = []
    for method in methods:
        for r in range(runs):
            start = time.perf_counter()
            front = plan_front(scenario, method, pop_size, max_iter, seed + r)
            run = FrontRun(
                method, seed + r, front.hypervolume(), len(front), time.perf_counter() - start
            )
            results.append(run)
            first.setdefault(method, front)
            if progress is not None:
                progress(run)
    return first, results


def front_wilcoxon(runs: Sequence[FrontRun], a: str = "nsga2", b: str = "mowoa") -> float:
    """Wilcoxon rank-sum p-value between the hypervolumes of two methods; NaN if either has
    fewer than two runs."""
    x = [r.hypervolume for r in runs if r.method == a]
    y = [r.hypervolume for r in runs if r.method == b]
    return float(stats.ranksums(x, y).pvalue) if len(x) > 1 and len(y) > 1 else math.nan


def front_rows(front: Front) -> list[dict]:
    """One row per front plan: flight_time [s], energy_final [J], energy_min [J], then the
    reaction parameters rho, sigma, theta [rad] of every building."""
    rows = []
    for plan_ in front.plans:
        row = {
            "flight_time": plan_.flight_time,
            "energy_final": plan_.energy_total,
            "energy_min": plan_.energy_min,
        }
        for name, (rho, sigma, theta) in zip(plan_.building_names, plan_.params, strict=True):
            row.update({f"{name}_rho": rho, f"{name}_sigma": sigma, f"{name}_theta": theta})
        rows.append(row)
    return rows


def write_front_results(
    fronts: dict[str, Front], frameworks: dict[str, Plan], out: Path
) -> list[Path]:
    """front.png (every front with the frameworks) in ``out``; for each front, front.csv and
    every plan as plans/NNN.json, in ``out`` for one method, in ``out/METHOD`` for several."""
    from suav_sitl import plots

    out.mkdir(parents=True, exist_ok=True)
    written = [plots.plot_front(fronts, frameworks, out / "front.png")]
    for method, front in fronts.items():
        folder = out if len(fronts) == 1 else out / method
        folder.mkdir(parents=True, exist_ok=True)
        if len(front):
            written.append(_write_csv(folder / "front.csv", front_rows(front)))
        for index, plan_ in enumerate(front.plans):
            plan_.save(folder / "plans" / f"{index:03d}.json")
    return written


def write_front_runs(runs: Sequence[FrontRun], out: Path, meta: dict) -> list[Path]:
    """hypervolume.csv (one row per run) and front.json (the runs, the Wilcoxon p)."""
    out.mkdir(parents=True, exist_ok=True)
    json_path = out / "front.json"
    record = {**meta, "p_nsga2_vs_mowoa": front_wilcoxon(runs)}
    record["runs"] = [asdict(r) for r in runs]
    json_path.write_text(json.dumps(_jsonable(record), indent=1))
    return [_write_csv(out / "hypervolume.csv", [asdict(r) for r in runs]), json_path]


def _fmt(value: float, digits: int = 2) -> str:
    if not math.isfinite(value):
        return "inf"
    return f"{value:.{digits}f}" if abs(value) < 1e5 else f"{value:.3g}"


def _jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value


def _write_csv(path: Path, rows: list[dict]) -> Path:
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path
