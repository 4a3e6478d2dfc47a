"""``suav-sitl view FILE.mcap``: replay a flight log in rerun with the default blueprint."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from suav_sitl.commands.common import out_argument
from suav_sitl.errors import UserError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "view",
        help="replay a flight log in rerun",
        description="Convert a flight log to rerun with the default blueprint (3-D scene, "
        "energy, power, bank, shadow, MAVLink). Without an option, opens a viewer window.",
    )
    parser.add_argument("log", metavar="FILE.mcap", help="a flight log")
    out_argument(
        parser, "write an .rrd file, works headless (default: none)", None, "OUT.rrd", old="--save"
    )
    parser.add_argument("--spawn", action="store_true", help="open a rerun viewer window")
    parser.add_argument("--web", action="store_true", help="serve a web viewer until Ctrl-C")
    parser.add_argument(
        "--web-port", type=int, default=9090, metavar="PORT", help="the web viewer's port"
    )
    parser.add_argument(
        "--screenshot",
        metavar="OUT.png",
        help="render the default blueprint headless and save a PNG (needs a Vulkan driver) "
        "(default: none)",
    )
    parser.add_argument(
        "--at",
        type=float,
        default=None,
        metavar="SECONDS",
        help="time of the screenshot, s after departure (default: the end of the flight)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from suav_sitl.record import read_log, rerun_view

    log = read_log(args.log)
    spawn = args.spawn or not (args.out or args.web or args.screenshot)
    if spawn and not _has_display():
        raise UserError(
            "no display for a viewer window; use -o OUT.rrd, --web or --screenshot OUT.png"
        )
    if log.truncated:
        print(f"{args.log}: incomplete file ({log.problem}); showing what it holds")
    if log.aborted:
        print(f"{args.log}: the run was aborted ({log.abort_reason}); showing what it holds")
    if args.out:
        path = rerun_view.save_rrd(log, args.out)
        print(f"wrote {path}")
    if args.screenshot:
        with tempfile.TemporaryDirectory() as folder:
            rrd = Path(args.out) if args.out else rerun_view.save_rrd(log, Path(folder) / "v.rrd")
            at = args.at if args.at is not None else _end_time(log)
            try:
                png = rerun_view.screenshot(rrd, args.screenshot, at=at)
            except RuntimeError as error:
                raise UserError(f"cannot render a screenshot: {_first_line(error)}") from None
        print(f"wrote {png}")
    if spawn:
        rerun_view.spawn(log)
    if args.web:
        url, server = rerun_view.serve_web(log, port=args.web_port)
        print(f"serving the web viewer at {url} (Ctrl-C to stop)", flush=True)
        try:
            server.wait()
        finally:
            rerun_view.stop_web_server(server)
        if server.returncode not in (0, -15):
            raise UserError(f"the rerun web viewer stopped (exit status {server.returncode})")
    return 0


def _has_display() -> bool:
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _end_time(log) -> float:
    return float(log.samples["t"][-1]) if log.step_count else 0.0


def _first_line(error: Exception) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__
