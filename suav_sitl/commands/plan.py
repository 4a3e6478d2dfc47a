"""``suav-sitl plan``: plan a path on a scenario and write the plan, its figures and a summary."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from suav_sitl.commands.common import (
    MISSION_FORMATS,
    add_budget_arguments,
    add_scenario_argument,
    add_wind_arguments,
    method_argument,
    objective_argument,
    out_argument,
    scenario_from_args,
)
from suav_sitl.errors import InfeasiblePlanError, UserError

if TYPE_CHECKING:
    from suav_sitl.plan import Plan
    from suav_sitl.scenario import Scenario


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "plan",
        help="plan a RIFDS path with an optimiser",
        description="Plan a RIFDS path; writes plan.json, a top view and an energy plot.",
    )
    add_planning_arguments(parser)
    out_argument(parser, "output folder", "out/plan", "DIR")
    parser.add_argument(
        "--export",
        choices=MISSION_FORMATS,
        default=None,
        help="also write the mission for a ground station, OUT/mission.waypoints (QGC WPL "
        "110) or OUT/mission.plan (QGroundControl) (default: none)",
    )
    parser.add_argument(
        "--log", default=None, metavar="FILE.mcap", help="record the plan to MCAP (default: none)"
    )
    parser.set_defaults(func=run)


def add_planning_arguments(parser: argparse.ArgumentParser) -> None:
    """The options shared by every command that plans (``plan`` and ``plan-and-fly``)."""
    add_scenario_argument(parser)
    method_argument(parser)
    objective_argument(parser)
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    add_budget_arguments(parser)
    add_constraint_arguments(parser)
    add_wind_arguments(parser)


def add_constraint_arguments(parser: argparse.ArgumentParser) -> None:
    """``--min-final-energy J`` and ``--max-time S``: constraint-based plans (they set the
    objective, and `plan_from_args` passes them on)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--min-final-energy",
        type=float,
        default=None,
        metavar="J",
        help="the fastest plan that arrives with at least J joules (objective: time) "
        "(default: no constraint)",
    )
    group.add_argument(
        "--max-time",
        type=float,
        default=None,
        metavar="S",
        help="the plan with the most final energy that arrives within S seconds "
        "(objective: energy) (default: no constraint)",
    )


def _constraint_options(args: argparse.Namespace) -> dict:
    return {
        "min_final_energy": getattr(args, "min_final_energy", None),
        "max_time": getattr(args, "max_time", None),
    }


def check_constraint(plan_: Plan) -> None:
    """Raise :class:`InfeasiblePlanError` (exit 1) if a constraint-based plan misses it,
    with the best value found."""
    record = plan_.extra.get("constraint")
    if not record or record["met"]:
        return
    if plan_.infeasible_reason != "the constraint is not met":
        best = plan_.infeasible_reason
    elif record["min_final_energy"] is not None:
        best = f"the best found arrives with {record['energy_final']:.1f} J"
    else:
        best = f"the fastest found takes {record['flight_time']:.1f} s"
    raise InfeasiblePlanError(f"no plan meets {record['description']}: {best}")


def check_budget(args: argparse.Namespace, scenario: Scenario) -> None:
    """``--pop`` and ``--iters`` within the bounds a scenario's own budget has, and the plan
    they ask for within the memory bound (:mod:`suav_sitl.limits`); else a one-line
    :class:`UserError`."""
    from suav_sitl import limits
    from suav_sitl.optim._common import MIN_POP_SIZE

    pop = scenario.planner.pop_size if args.pop is None else args.pop
    iterations = scenario.planner.iterations if args.iters is None else args.iters
    if args.pop is not None and not MIN_POP_SIZE <= args.pop <= limits.MAX_POP_SIZE:
        raise UserError(f"--pop must be {MIN_POP_SIZE}..{limits.MAX_POP_SIZE:,}, got {args.pop}")
    if args.iters is not None and not 0 <= args.iters <= limits.MAX_ITERATIONS:
        raise UserError(f"--iters must be 0..{limits.MAX_ITERATIONS:,}, got {args.iters}")
    steps = scenario.flight.max_steps(scenario.aircraft.speed)
    need = limits.plan_memory(steps, pop, len(scenario.buildings), iterations)
    if need > limits.MAX_PLAN_MEMORY:
        raise UserError(
            f"--pop {pop} x --iters {iterations} would need about {need / 1024**3:.1f} GiB "
            f"(at most {limits.MAX_PLAN_MEMORY / 1024**3:g} GiB)"
        )


def plan_from_args(args: argparse.Namespace, scenario: Scenario) -> Plan:
    """Plan with the command-line options, showing a progress bar over iterations.

    A constraint-based plan that misses its constraint raises :class:`InfeasiblePlanError`.
    """
    from tqdm import tqdm

    from suav_sitl.planner import check_choice, plan

    method = args.method or scenario.planner.method
    check_choice(method, args.objective)
    check_budget(args, scenario)
    total = args.iters or scenario.planner.iterations
    with tqdm(
        total=total, desc=f"{method} {args.objective}", unit="it", leave=False, disable=None
    ) as bar:

        def progress(iteration: int, best: float) -> None:
            bar.update(iteration - bar.n)
            bar.set_postfix_str(f"best {best:.4g}")

        plan_ = plan(
            scenario,
            method=method,
            objective=args.objective,
            seed=args.seed,
            pop_size=args.pop,
            max_iter=args.iters,
            progress=progress,
            **_constraint_options(args),
        )
    check_constraint(plan_)
    return plan_


def summary_lines(plan_: Plan) -> list[str]:
    """A few lines describing a plan: method, cost, time, energy, shadow and feasibility."""
    status = "yes" if plan_.feasible else f"no ({plan_.infeasible_reason})"
    cost = "infeasible" if not math.isfinite(plan_.cost) else f"{plan_.cost:.3f}"
    return [
        f"method {plan_.method}, objective {plan_.objective}, seed {plan_.seed}, "
        f"N {plan_.pop_size}, T {plan_.max_iter}",
        f"cost J        {cost}",
        f"flight time   {plan_.flight_time:.1f} s",
        f"final energy  {plan_.energy_total:.1f} J   (minimum {plan_.energy_min:.1f} J)",
        f"in shadow     {plan_.shadow_time:.1f} s",
        f"feasible      {status}",
    ] + _constraint_lines(plan_)


def _constraint_lines(plan_: Plan) -> list[str]:
    record = plan_.extra.get("constraint")
    return [f"constraint    {record['description']} (met)"] if record else []


def write_plan_outputs(plan_: Plan, scenario: Scenario, out: Path) -> list[Path]:
    """plan.json, top-view.png and energy.png in ``out``."""
    from suav_sitl import plots

    label = f"{plan_.method} {plan_.objective}"
    return [
        plan_.save(out / "plan.json"),
        plots.plot_top_view(scenario, {label: plan_}, out / "top-view.png"),
        plots.plot_energy({label: plan_}, out / "energy.png"),
    ]


def run(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    plan_ = plan_from_args(args, scenario)
    out = Path(args.out)
    written = write_plan_outputs(plan_, scenario, out)
    if args.export:
        from suav_sitl.sitl.mission import export_plan

        suffix = ".waypoints" if args.export == "waypoints" else ".plan"
        mission_path = out / f"mission{suffix}"
        export_plan(plan_, mission_path, args.export)
        written.append(mission_path)
    if args.log:
        from suav_sitl.record import record_plan

        written.append(Path(record_plan(plan_, args.log)))
    print("\n".join(summary_lines(plan_)))
    print("wrote " + ", ".join(str(path) for path in written))
    if not math.isfinite(plan_.cost):
        raise InfeasiblePlanError(f"no feasible path: {plan_.infeasible_reason}")
    return 0
