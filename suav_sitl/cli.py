"""The ``suav-sitl`` command: parses arguments, calls the library and prints.

Each sub-command lives in ``suav_sitl/commands/<name>.py`` with a ``register(subparsers)``
function that imports nothing heavy: the libraries a command needs are imported when it runs,
so ``--help`` answers at once. Errors a user can cause (every one a
:class:`~suav_sitl.errors.UserError`, such as ``ScenarioError``, ``SpecError`` and a command
line the parser refuses) become one line on stderr and a non-zero exit status, never a
traceback.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import sys
from typing import NoReturn

from suav_sitl.commands.common import Parser
from suav_sitl.errors import UserError

#: Command name -> the module in ``suav_sitl.commands`` that registers it.
COMMANDS = {
    "scenario": "scenario",
    "plan": "plan",
    "plan-and-fly": "fly",
    "sitl": "sitl",
    "export": "export",
    "log": "log",
    "view": "view",
    "compare": "compare",
    "sweep": "sweep",
    "city": "city",
}


#: Command -> the action it runs when the next word names none (``sweep SPEC.toml`` is
#: ``sweep run SPEC.toml``).
DEFAULT_ACTIONS = {"sweep": ("run", ("run", "report"))}


def with_default_action(argv: list[str]) -> list[str]:
    """``argv`` with a command's default action put in where it names none."""
    for i, word in enumerate(argv):
        if word.startswith("-"):
            continue
        if word not in DEFAULT_ACTIONS:
            return argv
        default, actions = DEFAULT_ACTIONS[word]
        rest = argv[i + 1 :]
        if not rest or rest[0] in actions or rest[0] in ("-h", "--help"):
            return argv
        return [*argv[: i + 1], default, *rest]
    return argv


class VersionAction(argparse.Action):
    """``--version``: prints ``suav-sitl X.Y.Z`` and exits (the version is read only then)."""

    def __init__(self, option_strings, dest, **kwargs):
        kwargs.update(nargs=0, default=argparse.SUPPRESS)
        super().__init__(option_strings, dest, help="print the version and exit", **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        from suav_sitl import __version__

        print(f"suav-sitl {__version__}")
        parser.exit()


def _requested_command(argv: list[str]) -> str | None:
    """The command named on the command line, if any (the first word not an option)."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser. With ``argv`` naming a command, only that command's module is
    imported."""
    parser = Parser(
        prog="suav-sitl",
        description="Plan, fly and replay energy-aware paths of solar-powered UAVs over cities.",
        epilog="A command that reads a scenario takes --scenario FILE|NAME; one that writes a "
        "file or folder takes -o/--out, except sitl and plan-and-fly: there --out "
        "udp:HOST:PORT is the MAVLink out, as in ArduPilot's SITL and MAVProxy, and their "
        "files are --log and --tlog. `suav-sitl COMMAND --help` shows each option's default.",
    )
    parser.add_argument("--version", action=VersionAction)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    requested = _requested_command(sys.argv[1:] if argv is None else argv)
    modules = dict.fromkeys([COMMANDS[requested]] if requested else COMMANDS.values())
    for name in modules:
        importlib.import_module(f"suav_sitl.commands.{name}").register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = with_default_action(sys.argv[1:] if argv is None else list(argv))
    try:
        args = build_parser(argv).parse_args(argv)
        return int(args.func(args) or 0)
    except UserError as error:
        print(f"suav-sitl: error: {error}", file=sys.stderr)
        return error.exit_code
    except BrokenPipeError:  # e.g. piped into `head`
        return 0
    except KeyboardInterrupt:
        print("suav-sitl: interrupted", file=sys.stderr)
        return 130


def entry() -> NoReturn:
    """The ``suav-sitl`` program: :func:`main`, then the exit, without the interpreter's
    last garbage collections over every object the command left (``gc.freeze``): with
    numba, scipy and pandas loaded they take 0.2-0.7 s after each command. Whatever holds
    a resource (a log, a socket, a child process) has been closed by the command itself,
    and the objects that are not collected are only memory, which the process returns."""
    code = main()
    gc.freeze()
    raise SystemExit(code)


if __name__ == "__main__":
    entry()
