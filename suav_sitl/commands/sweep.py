"""``suav-sitl sweep run|report``: run a grid of plans from a sweep spec, or summarise a
finished one.

suav-sitl sweep run SPEC.toml [-o DIR] [--workers N | --scheduler tcp://HOST:8786]
suav-sitl sweep report DIR [--no-plots]

``suav-sitl sweep SPEC.toml`` (no action named) is ``sweep run SPEC.toml``.
"""

from __future__ import annotations

import argparse
import signal
from pathlib import Path

from suav_sitl.commands.common import out_argument
from suav_sitl.errors import UserError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="run a sweep of plans (scenarios x overrides x methods x seeds) or report on one",
        description=(
            "Run every cell of a sweep spec on a local process pool or a Dask cluster, saving "
            "each finished cell at once; run again to resume (`sweep run SPEC.toml`, or "
            "`sweep SPEC.toml`). `sweep report DIR` prints tables and writes PNG plots of a "
            "sweep folder."
        ),
        epilog="examples: suav-sitl sweep run examples/sweep-when-to-fly.toml -o out/when; "
        "suav-sitl sweep report out/when",
    )
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    run_parser = actions.add_parser(
        "run",
        help="run (or resume) the sweep of a spec; `sweep SPEC.toml` is the same",
        description="Run every cell of a sweep spec, saving each finished cell at once; run "
        "again to resume.",
    )
    run_parser.add_argument("spec", metavar="SPEC.toml", help="sweep spec")
    out_argument(run_parser, "results folder (default: out/sweep-NAME)", None, "DIR")
    run_parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: one per CPU)",
    )
    run_parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on this Dask scheduler, e.g. tcp://HOST:8786, instead of locally "
        "(default: a local process pool)",
    )
    run_parser.set_defaults(func=run)
    report = actions.add_parser(
        "report",
        help="print a finished sweep's tables and write its plots",
        description="Print the tables of a sweep folder and write PNG plots in DIR/report/.",
    )
    report.add_argument("folder", nargs="?", metavar="DIR", help="the sweep's results folder")
    report.add_argument("--no-plots", action="store_true", help="print the tables only")
    report.set_defaults(func=run_report)


def default_folder(name: str, parent: Path = Path("out")) -> Path:
    """``parent/sweep-NAME``; a name that would lead outside ``parent`` is refused (the spec
    reader allows only one plain path segment, this guards the join itself)."""
    folder = parent / f"sweep-{name}"
    if folder.resolve().parent != parent.resolve():
        raise UserError(f"sweep name {name!r} would write outside {parent}/")
    return folder


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    from suav_sitl.sweep import SweepInterrupted, load_spec, run_sweep

    spec = load_spec(args.spec)
    out = Path(args.out) if args.out else default_folder(spec.name)
    if args.scheduler:
        where = f"the Dask cluster at {args.scheduler}"
    elif args.workers:
        where = f"{args.workers} local worker{'s' if args.workers > 1 else ''}"
    else:
        where = "one local worker per CPU"
    print(f"sweep {spec.name}: {spec.n_cells} cells on {where}, results in {out}")
    previous = signal.signal(signal.SIGTERM, _interrupt)  # `kill` saves like Ctrl-C does
    try:
        summary = run_sweep(spec, out, workers=args.workers, scheduler=args.scheduler)
    except SweepInterrupted as interrupted:
        print("\n".join(interrupted.summary.lines()))
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    print("\n".join(summary.lines()))
    return 1 if summary.failed else 0


def run_report(args: argparse.Namespace) -> int:
    if args.folder is None:
        raise UserError("sweep report needs the sweep's folder: suav-sitl sweep report DIR")
    from suav_sitl.sweep.report import sweep_report

    report = sweep_report(args.folder, plots=not args.no_plots)
    print(report.text)
    return 0
