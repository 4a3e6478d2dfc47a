"""``suav-sitl compare frameworks|solvers|front``: the paper's Table 2 and Table 3 with
figures, and the time-energy front."""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from suav_sitl.commands.common import (
    FRONT_METHOD_NAMES,
    METHOD_NAMES,
    METHOD_READINGS,
    add_budget_arguments,
    add_scenario_argument,
    choice_list,
    method_argument,
    objective_argument,
    out_argument,
    scenario_from_args,
)
from suav_sitl.errors import UserError

#: Table 3's rows: every method, IWOA in both readings of its variation (eq. 41), and GSA
#: as printed next to its default (rank masses and the gbest term).
TABLE_3_METHODS = (*METHOD_NAMES, "iwoa:elite", "gsa:paper")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("compare", help="reproduce the paper's Tables 2 and 3")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)

    frameworks = actions.add_parser(
        "frameworks", help="Table 2: proposed, time-optimal and energy-optimal frameworks"
    )
    add_scenario_argument(frameworks)
    method_argument(frameworks, default="iwoa")
    _add_budget(frameworks, "out/frameworks")
    frameworks.set_defaults(func=_frameworks)

    solvers = actions.add_parser("solvers", help="Table 3: solver statistics over many runs")
    add_scenario_argument(solvers)
    solvers.add_argument("--runs", type=int, default=20, help="runs per method")
    solvers.add_argument(
        "--methods",
        type=choice_list("method", METHOD_NAMES, METHOD_READINGS),
        default=",".join(TABLE_3_METHODS),
        metavar="M,M,...",
        help="comma-separated methods, or readings such as iwoa:elite",
    )
    objective_argument(solvers)
    solvers.add_argument(
        "--workers", type=int, default=None, help="processes (default: every core)"
    )
    _add_budget(solvers, "out/solvers")
    solvers.set_defaults(func=_solvers)

    front = actions.add_parser(
        "front", help="the time-energy Pareto front, with Table 2's frameworks on its axes"
    )
    add_scenario_argument(front)
    front.add_argument(
        "--method",
        type=choice_list("front method", FRONT_METHOD_NAMES, any_case=True),
        default="nsga2",
        metavar="|".join(FRONT_METHOD_NAMES),
        help="nsga2 or mowoa, or both as nsga2,mowoa",
    )
    front.add_argument("--runs", type=int, default=1, help="seeds per method")
    _add_budget(front, "out/front")
    front.set_defaults(func=_front)


def _add_budget(parser: argparse.ArgumentParser, out: str) -> None:
    parser.add_argument("--seed", type=int, default=0, help="seed, or first seed")
    add_budget_arguments(parser)
    out_argument(parser, "output folder", out, "DIR")


def _frameworks(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from suav_sitl import compare
    from suav_sitl.planner import check_choice

    scenario = scenario_from_args(args)
    check_choice(args.method, "balanced")
    start = time.perf_counter()
    with tqdm(total=len(compare.FRAMEWORKS), desc="frameworks", disable=None) as bar:
        plans = compare.compare_frameworks(
            scenario, args.method, args.seed, args.pop, args.iters, lambda _: bar.update()
        )
    rows = [compare.framework_row(label, p) for label, p in plans.items()]
    print(compare.format_framework_table(rows))
    written = compare.write_framework_results(scenario, plans, Path(args.out))
    print(f"wall time {time.perf_counter() - start:.1f} s; wrote " + ", ".join(map(str, written)))
    return 0


def _solvers(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from suav_sitl import compare
    from suav_sitl.planner import check_choice

    scenario = scenario_from_args(args)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    if not methods:
        raise UserError("--methods lists no method")
    for method in methods:
        check_choice(method, args.objective)
    if args.runs < 1:
        raise UserError(f"--runs must be at least 1, got {args.runs}")
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers must be at least 1, got {args.workers}")
    workers = args.workers or os.cpu_count() or 1
    start = time.perf_counter()
    with tqdm(total=len(methods) * args.runs, desc="runs", unit="run", disable=None) as bar:
        runs = compare.run_solvers(
            scenario,
            methods,
            args.runs,
            args.objective,
            args.seed,
            args.pop,
            args.iters,
            workers,
            lambda _: bar.update(),
        )
    wall = time.perf_counter() - start
    print(compare.format_solver_table(compare.solver_table(runs)))
    meta = {
        "scenario": scenario.source,
        "objective": args.objective,
        "runs": args.runs,
        "first_seed": args.seed,
        "pop_size": args.pop or scenario.planner.pop_size,
        "max_iter": args.iters or scenario.planner.iterations,
        "workers": workers,
        "wall_time": wall,
    }
    written = compare.write_solver_results(runs, Path(args.out), meta)
    print(f"wall time {wall:.1f} s on {workers} workers; wrote " + ", ".join(map(str, written)))
    return 0


def _front(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from suav_sitl import compare
    from suav_sitl.front import FRONT_METHODS, REFERENCE_POINT

    scenario = scenario_from_args(args)
    methods = [m.strip().lower() for m in args.method.split(",") if m.strip()]
    unknown = [m for m in methods if m not in FRONT_METHODS]
    if not methods or unknown:
        raise UserError(f"unknown front method {args.method!r}; use {' or '.join(FRONT_METHODS)}")
    if args.runs < 1:
        raise UserError(f"--runs must be at least 1, got {args.runs}")
    pop = args.pop or scenario.planner.pop_size
    iters = args.iters or scenario.planner.iterations
    start = time.perf_counter()
    with tqdm(total=len(methods) * args.runs + 3, desc="front", unit="run", disable=None) as bar:
        fronts, runs = compare.run_fronts(
            scenario, methods, args.runs, args.seed, pop, iters, lambda _: bar.update()
        )
        frameworks = compare.compare_frameworks(
            scenario, "iwoa", args.seed, pop, iters, lambda _: bar.update()
        )
    wall = time.perf_counter() - start
    for run in runs:
        print(
            f"{run.method:6s} seed {run.seed:3d}: {run.size:3d} plans, hypervolume "
            f"{run.hypervolume:10.1f} s J, {run.wall_time:6.1f} s"
        )
    p_value = compare.front_wilcoxon(runs)
    if p_value == p_value:  # not NaN: both methods, several runs each
        print(f"Wilcoxon rank-sum p (nsga2 vs mowoa hypervolume): {p_value:.3g}")
    meta = {
        "scenario": scenario.source,
        "pop_size": pop,
        "max_iter": iters,
        "first_seed": args.seed,
        "reference_point": list(REFERENCE_POINT),
        "wall_time": wall,
    }
    out = Path(args.out)
    written = compare.write_front_results(fronts, frameworks, out)
    written += compare.write_front_runs(runs, out, meta)
    print(f"wall time {wall:.1f} s; wrote " + ", ".join(map(str, written)))
    return 0
