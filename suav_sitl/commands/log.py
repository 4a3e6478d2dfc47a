"""``suav-sitl log info|check|export``: summarise a flight log, check it against the physics,
or export its MAVLink as a ground station's tlog."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from suav_sitl.commands.common import CHECK_NAMES
from suav_sitl.errors import UserError

if TYPE_CHECKING:
    from suav_sitl.record.reader import FlightLog


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("log", help="summarise or check an MCAP flight log")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    info = actions.add_parser("info", help="print a summary of a flight log")
    info.add_argument("log", metavar="FILE.mcap", help="a flight log")
    info.set_defaults(func=_info)
    check = actions.add_parser(
        "check",
        help="run the replay checks on a flight log (exit status 1 if one fails, or if the "
        "run that wrote it was aborted)",
        description="Checks: " + ", ".join(CHECK_NAMES) + ". See suav_sitl.record.replay_checks.",
    )
    check.add_argument("log", metavar="FILE.mcap", help="a flight log")
    check.add_argument(
        "--only",
        action="append",
        choices=CHECK_NAMES,
        metavar="CHECK",
        help="run only this check (repeatable); one of "
        + ", ".join(CHECK_NAMES)
        + " (default: all)",
    )
    check.set_defaults(func=_check)
    export = actions.add_parser(
        "export",
        help="write the log's MAVLink frames as a tlog (MAVProxy, MAVExplorer, QGC)",
        description="Write the /mavlink channel as a tlog: each frame after an 8-byte "
        "big-endian time stamp in microseconds since the epoch, here the flight's "
        "departure in UTC plus its time from departure.",
    )
    export.add_argument("log", metavar="FILE.mcap", help="a flight log")
    export.add_argument(
        "-o",
        "--out",
        "--tlog",
        dest="out",
        required=True,
        metavar="OUT.tlog",
        help="the tlog to write (--tlog is the same option)",
    )
    export.set_defaults(func=_export)


def _info(args: argparse.Namespace) -> int:
    from suav_sitl.record import read_log

    print(describe(read_log(args.log)))
    return 0


def _check(args: argparse.Namespace) -> int:
    from suav_sitl.record import read_log
    from suav_sitl.record.replay_checks import run_checks

    log = read_log(args.log)
    if log.truncated:
        print(f"{args.log}: incomplete file ({log.problem}); checking the steps it holds")
    if log.aborted:  # however the steps it holds check, the run did not complete
        print(f"{args.log}: the run was aborted; checking the steps it holds")
    results = run_checks(log, args.only)
    width = max(len(r.name) for r in results)
    for result in results:
        print(f"{result.status:4s}  {result.name:{width}s}  {result.detail}")
    failed = [r.name for r in results if r.passed is False]
    print(f"{len(results) - len(failed)} of {len(results)} checks passed or do not apply")
    return 1 if failed else 0


def _export(args: argparse.Namespace) -> int:
    from suav_sitl.record import read_log
    from suav_sitl.record.tlog import export_tlog

    frames = export_tlog(read_log(args.log), args.out)
    print(f"wrote {args.out}: {frames} MAVLink frames")
    return 0


def _size(path: Path) -> str:
    size = path.stat().st_size
    return f"{size / 1024:.0f} KiB" if size < 1024**2 else f"{size / 1024**2:.1f} MiB"


def _departure_utc(log: FlightLog) -> str:
    """The departure in UTC, and whether the log's times are stamped there (older logs'
    start at 1970)."""
    try:
        utc = log.departure_utc.isoformat(timespec="milliseconds").replace("+00:00", "Z")
    except (UserError, OverflowError):
        return "? UTC"
    return utc if log.log_time_origin else f"{utc} (log times from 1970, an older log)"


def _state(log: FlightLog) -> str:
    """How the run ended, and whether the file is whole."""
    cut = f"INCOMPLETE: {log.problem}"
    if log.aborted:
        return f"aborted: {log.abort_reason}" + ("" if log.complete else f"; {cut}")
    return "complete" if log.complete else cut


def describe(log: FlightLog) -> str:
    """A one-screen summary of a log: origin, plan, flight, MAVLink and channels."""
    import numpy as np

    recording = log.metadata.get("recording", {})
    scenario = log.metadata.get("scenario", {})
    state = _state(log)
    lines = [
        f"{log.path}  {_size(log.path)}  {state}",
        f"recording  source {recording.get('source', '?')}  "
        f"format {recording.get('format', '?')} v{recording.get('version', '?')}  "
        f"departure {recording.get('departure', '?')} ({recording.get('clock', '?')} clock) "
        f"= {_departure_utc(log)}",
        f"scenario   {scenario.get('name', '?')} ({scenario.get('source', '?')})",
    ]
    info = log.plan_info
    if info:
        feasible = "feasible" if info.get("feasible") else "infeasible"
        seed = info.get("seed") or "none"
        lines.append(
            f"plan       {info.get('method')}/{info.get('objective')}  seed {seed}  {feasible}  "
            f"cost {float(info.get('cost', 'nan')):.4g}  "
            f"{float(info.get('flight_time', 'nan')):.1f} s  "
            f"E_total {float(info.get('energy_total', 'nan')):.1f} J"
        )
    if log.step_count:
        s = log.samples
        dt = np.diff(s["t"])
        shadow_time = float(np.sum(dt[s["shadow"][:-1]])) if len(dt) else 0.0
        lines.append(
            f"flight     {log.step_count} steps  t {s['t'][0]:.1f} -> {s['t'][-1]:.1f} s  "
            f"E_total {s['energy'][0]:.1f} -> {s['energy'][-1]:.1f} J "
            f"(min {np.min(s['energy']):.1f})  in shadow {shadow_time:.1f} s  "
            f"max |bank| {math.degrees(np.max(np.abs(s['bank']))):.1f} deg"
        )
    else:
        lines.append("flight     no vehicle steps")
    mavlink = log.mavlink
    if mavlink and len(mavlink.get("t", ())):
        names, counts = np.unique(mavlink["name"].astype(str), return_counts=True)
        up = int(np.count_nonzero(mavlink["direction"] == "uplink"))
        top = ", ".join(
            f"{n} {c}" for c, n in sorted(zip(counts, names, strict=True), reverse=True)[:6]
        )
        lines.append(
            f"mavlink    {len(mavlink['t'])} frames ({up} up, {len(mavlink['t']) - up} down): "
            f"{top}{', ...' if len(names) > 6 else ''}"
        )
    else:
        lines.append("mavlink    no frames")
    lines += ["", f"{'topic':20s} {'schema':26s} {'messages':>8s}  {'t first':>8s} {'t last':>8s}"]
    for topic, channel in log.channels.items():
        t = channel["t"]
        first, last = (f"{t[0]:8.2f}", f"{t[-1]:8.2f}") if len(t) else ("-", "-")
        lines.append(
            f"{topic:20s} {log.schemas.get(topic, ''):26s} {len(t):8d}  {first:>8s} {last:>8s}"
        )
    versions = log.metadata.get("versions", {})
    if versions:
        lines += [
            "",
            "versions   "
            + "  ".join(
                f"{k} {versions[k]}" for k in ("suav-sitl", "python", "mcap") if k in versions
            ),
        ]
    return "\n".join(lines)
