"""``suav-sitl sitl``: run the SITL vehicle, a MAVLink 2 fixed wing on UDP 127.0.0.1:PORT,
sending to the ``--out`` ground stations (udp 127.0.0.1:14550 by default, as ArduPilot's
SITL does)."""

from __future__ import annotations

import argparse
import os
import signal
import sys

from suav_sitl.commands.common import (
    add_scenario_argument,
    add_wind_arguments,
    scenario_from_args,
)
from suav_sitl.errors import UserError

DEFAULT_PORT = 14555  # the vehicle's own port: 14550 is the ground station's
DEFAULT_OUT = "udp:127.0.0.1:14550"


def add_out_argument(parser: argparse.ArgumentParser) -> None:
    """``--out udp:HOST:PORT``: the MAVLink out of ArduPilot's SITL, sim_vehicle.py and
    MAVProxy. In these two commands ``--out`` is that address, never a file (they write
    files with ``--log`` and ``--tlog``), so it has no ``-o``: a path given by habit is
    refused in one line instead of becoming an address."""
    parser.add_argument(
        "--out",
        action="append",
        default=None,
        metavar="udp:HOST:PORT",
        help="MAVLink out, as in ArduPilot's SITL and MAVProxy: send heartbeat and telemetry "
        "to this ground station unasked, and serve it (repeatable; 'none' for none; HOST is "
        f"a loopback address; not a file, so no -o) (default: {DEFAULT_OUT})",
    )


def parse_out(text: str) -> tuple[str, int]:
    """``udp:HOST:PORT`` (or ``udpout:``, or ``HOST:PORT``) as an address."""
    import ipaddress

    scheme, _, rest = text.partition(":")
    if scheme not in ("udp", "udpout"):
        rest = text
    host, _, port = rest.rpartition(":")
    host = "127.0.0.1" if host == "localhost" else host
    try:
        number = int(port)
        loopback = ipaddress.ip_address(host).is_loopback
    except ValueError:
        number, loopback = 0, False
    if not (0 < number < 65536 and loopback):
        raise UserError(
            f"--out must be udp:HOST:PORT with a loopback HOST (the vehicle binds 127.0.0.1 "
            f"only) and PORT 1..65535, got {text!r}"
        )
    return host, number


def outs_from_args(args: argparse.Namespace) -> list[str]:
    """The ``--out`` values as given (the default when none; [] for 'none')."""
    values = args.out if args.out is not None else [DEFAULT_OUT]
    return [] if values == ["none"] else values


def _speed(text: str) -> str:
    """An argparse ``type`` for ``--speed``: the text, once :func:`parse_speed` accepts it."""
    from suav_sitl.sitl.speed import parse_speed

    try:
        parse_speed(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be realtime, lockstep or a number > 0, got {text!r}"
        ) from None
    return text


def add_speed_argument(parser: argparse.ArgumentParser, default: str) -> None:
    parser.add_argument(
        "--speed",
        type=_speed,
        default=default,
        metavar="realtime|lockstep|N",
        help="wall-clock speed: realtime, N times faster, or lockstep (one step dT per roll "
        "command; as fast as the CPU allows)",
    )


def speed_from_args(args: argparse.Namespace) -> float | None:
    from suav_sitl.sitl.speed import parse_speed

    try:
        return parse_speed(args.speed)
    except ValueError:
        raise UserError(
            f"--speed must be realtime, lockstep or a number > 0, got {args.speed!r}"
        ) from None


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sitl",
        help="run the SITL vehicle (MAVLink 2 over UDP) for a ground station",
        description="Run the simulated solar fixed wing as a MAVLink 2 ArduPlane-like vehicle "
        "(system 1, component 1) on UDP 127.0.0.1:PORT. Like ArduPilot's SITL it sends its "
        "heartbeat and telemetry to udp 127.0.0.1:14550, where QGroundControl and "
        "mavproxy.py --master=udpin:127.0.0.1:14550 listen, and it answers whoever talks to "
        f"it, e.g. mavproxy.py --master=udpout:127.0.0.1:{DEFAULT_PORT}.",
    )
    add_scenario_argument(parser)
    add_wind_arguments(parser)
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="the vehicle's UDP port")
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="the address the vehicle binds; any other than loopback opens it to the network, "
        "so use it with --signing-key",
    )
    add_out_argument(parser)
    parser.add_argument(
        "--out-watch-only",
        action="store_true",
        help="the --out ground stations may watch, not command; the first other ground "
        "station to command holds the controls",
    )
    add_speed_argument(parser, "realtime")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="stop after S seconds (default: run until Ctrl-C)",
    )
    parser.add_argument("--quiet", action="store_true", help="print only errors")
    add_signing_argument(parser)
    parser.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
    parser.set_defaults(func=run)


#: The environment variable that may hold the ``--signing-key`` (kept out of ``ps``).
SIGNING_KEY_ENV = "SUAV_SITL_SIGNING_KEY"


def add_signing_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--signing-key",
        default=os.environ.get(SIGNING_KEY_ENV),
        metavar="KEY",
        help="MAVLink 2 signing: 64 hex digits, or a passphrase (hashed as MAVProxy's "
        "'signing setup' does); unsigned frames are then refused (default: $"
        f"{SIGNING_KEY_ENV}, else no signing)",
    )


def signing_key_from_args(args: argparse.Namespace) -> bytes | None:
    """The 32-byte signing key of ``--signing-key``, or None."""
    from suav_sitl.sitl.link import signing_key

    return None if args.signing_key is None else signing_key(args.signing_key)


def run(args: argparse.Namespace) -> int:
    from suav_sitl.sitl.server import SitlServer
    from suav_sitl.sitl.speed import speed_label

    if not 0 < args.port < 65536:
        raise UserError(f"--port must be 1..65535, got {args.port}")
    scenario = scenario_from_args(args)
    speed = speed_from_args(args)

    def say(text: str) -> None:
        if not args.quiet:
            print(f"sitl: {text}", flush=True)

    outs = tuple(parse_out(text) for text in outs_from_args(args))
    if ("127.0.0.1", args.port) in outs:
        raise UserError(f"--port {args.port} is also an --out port; give the vehicle another")
    server = SitlServer(
        scenario,
        args.port,
        speed,
        host=args.host,
        log=say,
        parent_pid=args.parent_pid,
        outs=outs,
        watch_only=args.out_watch_only,
    )
    key = signing_key_from_args(args)
    if key is not None:
        server.link.sign(key)

    def on_term(signum, frame) -> None:
        server.stop()

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        sending = ", ".join(f"{h}:{p}" for h, p in outs) or "nowhere"
        say(
            f"{scenario.name} on udp {args.host}:{server.port}, speed {speed_label(speed)}, "
            f"sending to {sending}; connect with: "
            f"mavproxy.py --master=udpout:{args.host}:{server.port}"
        )
        server.serve(args.duration)
    finally:
        signal.signal(signal.SIGTERM, previous)
        server.close()
        sys.stdout.flush()
    return 0
