"""``python -m suav_sitl.sitl [--scenario FILE] [--port P] [--speed S]``: the SITL vehicle alone.

The same command as ``suav-sitl sitl``, without loading the other sub-commands (faster to
start; ``plan-and-fly`` starts its child this way).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys

from suav_sitl.commands import sitl
from suav_sitl.errors import UserError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m suav_sitl.sitl")
    commands = parser.add_subparsers(dest="command", required=True)
    sitl.register(commands)
    args = parser.parse_args(["sitl", *(sys.argv[1:] if argv is None else argv)])
    if args.parent_pid is not None:
        # plan-and-fly's child: Ctrl-C reaches the whole process group, and the parent
        # stops its child with SIGTERM, whose handler only sets a flag. A KeyboardInterrupt
        # here could land inside code that holds a lock.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        return int(args.func(args) or 0)
    except UserError as error:
        print(f"suav-sitl: error: {error}", file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt:
        return 130


def exit_now(code: int) -> None:
    """Flush the standard streams and end the process with ``code``, skipping the
    interpreter's teardown: with numba and LLVM loaded it takes about 0.2 s, which
    ``plan-and-fly`` would wait for after every flight. By then :func:`main` has closed all
    that the vehicle holds (its sockets; it writes no files)."""
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            with contextlib.suppress(OSError, ValueError):  # closed or broken: nothing to save
                stream.flush()
    os._exit(code)


if __name__ == "__main__":
    exit_now(main())
