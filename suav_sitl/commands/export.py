"""``suav-sitl export``: write a plan's mission for a ground station."""

from __future__ import annotations

import argparse
from pathlib import Path

from suav_sitl.commands.common import MISSION_ENDS, MISSION_FORMATS, MISSION_TOLERANCE, out_argument


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "export",
        help="write a plan's mission as QGC WPL 110 (.waypoints) or a QGroundControl .plan",
        description="Decimate a plan's path into waypoints (MAV_CMD_NAV_WAYPOINT, "
        "GLOBAL_RELATIVE_ALT, line 0 home) whose cross-track error stays within the "
        "tolerance, and write them for a ground station.",
    )
    parser.add_argument("plan", metavar="PLAN.json", help="a plan file from `suav-sitl plan`")
    parser.add_argument(
        "--format", choices=MISSION_FORMATS, default="waypoints", help="file format"
    )
    out_argument(
        parser,
        "the mission file to write (default: next to PLAN, with the format's suffix)",
        None,
        "FILE",
        old="--output",
    )
    parser.add_argument(
        "--takeoff",
        action="store_true",
        help="start with a NAV_TAKEOFF at home to the flight height (default: no takeoff item)",
    )
    parser.add_argument(
        "--end",
        choices=MISSION_ENDS,
        default=None,
        help="end with NAV_LOITER_UNLIM or NAV_LAND at the goal, or NAV_RETURN_TO_LAUNCH "
        "(default: the path's last waypoint)",
    )
    parser.add_argument(
        "--tolerance",
        type=float,
        default=MISSION_TOLERANCE,
        metavar="M",
        help="largest cross-track error [m]",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from suav_sitl.plan import Plan
    from suav_sitl.sitl.mission import SUFFIXES, export_plan

    plan = Plan.load(args.plan)
    output = Path(args.out) if args.out else Path(args.plan).with_suffix(SUFFIXES[args.format])
    mission = export_plan(
        plan, output, args.format, args.tolerance, takeoff=args.takeoff, end=args.end
    )
    extra = "".join(
        [", a takeoff" if mission.takeoff else "", f", end {mission.end}" if mission.end else ""]
    )
    print(
        f"wrote {output}: home{extra} and {len(mission.waypoints)} waypoints; largest cross-track "
        f"error {mission.cross_track_max:.2f} m (bound {mission.tolerance:g} m)"
    )
    return 0
