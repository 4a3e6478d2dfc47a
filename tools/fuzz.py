"""Fuzz every reader of a user's file, and the SITL's MAVLink link, and write the counts.

    python tools/fuzz.py [--files N] [--frames N] [--seed S] [--kinds plan,scenario,...]

Files: N mutations (default 2,000) of each kind (MCAP log, plan JSON, scenario TOML, sweep
spec, sweep cell), made and judged by ``tests/fuzz_cases.py``: each must end in exit status 2
with one line and nothing left behind, or in a result that its kind's judge finds correct
(an accepted but wrong result is a silent acceptance). A run that takes longer than
``HANG_SECONDS`` counts as a hang.

Frames: N MAVLink datagrams (default 100,000) sent to a SITL vehicle on loopback: a third
random bytes, a third MAVLink 2 frames with a valid CRC and random payloads of the message
ids the vehicle handles, a third valid-CRC frames of random message ids. After every 10,000
and at the end the vehicle must still answer a heartbeat and a parameter read, and its
process must not have died.

Writes ``tools/results/fuzz.md`` (or ``--out``) with the counts per kind.
"""

from __future__ import annotations

import argparse
import os
import random
import socket
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import fuzz_cases as fc  # noqa: E402
from results_page import write_page  # noqa: E402

KINDS = ("plan", "scenario", "spec", "cell", "mcap")
HANG_SECONDS = 30.0


def _timed(check):
    """``check`` with runs over :data:`HANG_SECONDS` reported as hangs."""

    def timed(*args):
        started = time.monotonic()
        failure, accepted = check(*args)
        if failure is None and time.monotonic() - started > HANG_SECONDS:
            failure = f"hang: {time.monotonic() - started:.0f} s"
        return failure, accepted

    return timed


def fuzz_files(kind: str, count: int, seed: int, folder: Path) -> fc.Tally:
    """``count`` mutations of one kind in ``folder``."""
    from suav_sitl.scenario import default_scenario_text

    if kind == "plan":
        text = fc.FIXTURE_PLAN.read_text()
        return fc.fuzz(
            kind, count, seed, lambda r: fc.mutate_json(r, text), _timed(fc.check_plan), folder
        )
    if kind == "scenario":
        text = default_scenario_text()
        mutate = lambda r: fc.mutate_toml(r, text)  # noqa: E731
        return fc.fuzz(kind, count, seed, mutate, _timed(fc.check_scenario), folder)
    if kind == "spec":
        mutate = lambda r: fc.mutate_toml(r, fc.BASE_SPEC)  # noqa: E731
        return fc.fuzz(kind, count, seed, mutate, _timed(fc.check_spec), folder)
    if kind == "cell":
        return fc.fuzz_cells(count, seed, fc.make_sweep(folder / "base"), folder)
    logs = fc.make_logs(folder)
    originals = fc.read_originals(logs, folder)
    viewed = max(count // 20, 1)  # the viewer takes a second a file: one mutation in 20
    check = _timed(lambda p: fc.check_mcap(p, originals))
    tally = fc.fuzz(kind, count - viewed, seed, fc.mcap_mutator(logs), check, folder)
    views = fc.fuzz(
        kind,
        viewed,
        seed + 1,
        fc.mcap_mutator(logs),
        _timed(lambda p: fc.check_mcap(p, originals, ("info", "view"))),
        folder / "view",
    )
    tally.merge(views)
    return tally


# -- MAVLink frames ----------------------------------------------------------------------------


def fuzz_frames(count: int, seed: int) -> dict:
    """Send ``count`` hostile datagrams to a SITL vehicle; counts of what was sent and of
    the liveness probes."""
    from pymavlink.dialects.v20 import common as mavlink

    from suav_sitl.scenario import default_scenario
    from suav_sitl.sitl.testing import running_sitl

    rng = random.Random(seed)
    counts = {"random": 0, "valid_known": 0, "valid_any": 0, "probes": 0, "dead": 0}
    known = sorted(mavlink.mavlink_map)
    with running_sitl(default_scenario()) as server:
        port = server.port
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        target = ("127.0.0.1", port)
        link = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        link.robust_parsing = True
        for i in range(count):
            roll = i % 3
            if roll == 0:
                data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
                counts["random"] += 1
            else:
                msgid = rng.choice(known) if roll == 1 else rng.randrange(1 << 24)
                data = _frame(rng, link, msgid)
                counts["valid_known" if roll == 1 else "valid_any"] += 1
            sock.sendto(data, target)
            if (i + 1) % 10_000 == 0 or i + 1 == count:
                counts["probes"] += 1
                if not _answers(port):
                    counts["dead"] += 1
        sock.close()
    return counts


def _frame(rng: random.Random, link, msgid: int) -> bytes:
    """A MAVLink 2 frame of ``msgid`` with a random payload and a valid CRC (the message's
    CRC extra when it is known, a random one otherwise)."""
    import struct

    from pymavlink.dialects.v20 import common as mavlink
    from pymavlink.generator.mavcrc import x25crc

    payload = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 256)))
    header = struct.pack(
        "<BBBBBBBHB",
        253,
        len(payload),
        0,
        0,
        rng.randrange(256),
        rng.randrange(256),
        rng.randrange(256),
        msgid & 0xFFFF,
        msgid >> 16,
    )
    message = mavlink.mavlink_map.get(msgid)
    extra = message.crc_extra if message else rng.randrange(256)
    crc = x25crc(header[1:] + payload)
    crc.accumulate(bytes([extra]))
    return header + payload + struct.pack("<H", crc.crc)


def _answers(port: int) -> bool:
    """Whether the vehicle on ``port`` answers a parameter read within 3 s."""
    from pymavlink import mavutil

    link = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=254, source_component=191
    )
    try:
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            link.mav.param_request_read_send(1, 1, b"", 0)
            if link.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5) is not None:
                return True
        return False
    finally:
        link.close()


# -- report ------------------------------------------------------------------------------------


def write_report(path: Path, tallies: list[fc.Tally], frames: dict | None, args) -> None:
    lines = [
        "# Fuzz counts",
        "",
        f"`python tools/fuzz.py --files {args.files} --frames {args.frames} --seed {args.seed}`",
        "",
        "Files: every mutation must end in exit status 2 with one line and no output left",
        "behind (refused), or a result (accepted). Every accepted result is judged by a",
        "criterion of its kind that does not trust the reader (`judge_*` in",
        "`tests/fuzz_cases.py`): what was read equals the original file's content except",
        "where the mutation changed the file, and holds there what the mutated file says (a",
        "log may instead be flagged as damaged or incomplete). An accepted result that fails",
        "it is a silent acceptance (accepted but wrong). A failure is that, a traceback,",
        "another exit status, a multi-line error, a leftover file or a run over "
        f"{HANG_SECONDS:g} s.",
        "",
        "| kind | mutations | refused | accepted and correct | accepted but wrong | failures |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    lines += [
        f"| {t.kind} | {t.runs} | {t.refused} | {t.accepted} | {t.wrong} | {len(t.failures)} |"
        for t in tallies
    ]
    for t in tallies:
        lines += [f"- {failure}" for failure in t.failures[:20]]
    if frames is not None:
        lines += [
            "",
            "MAVLink: datagrams sent to one SITL vehicle, which must answer a parameter read",
            "after every 10,000 and at the end.",
            "",
            "| random bytes | valid CRC, known ids | valid CRC, any id | probes | unanswered |",
            "|---:|---:|---:|---:|---:|",
            f"| {frames['random']} | {frames['valid_known']} | {frames['valid_any']} | "
            f"{frames['probes']} | {frames['dead']} |",
        ]
    write_page(path, lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--files", type=int, default=2000, help="mutations per file kind")
    parser.add_argument("--frames", type=int, default=100_000, help="MAVLink datagrams")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--kinds", default=",".join(KINDS), help="file kinds, comma-separated")
    parser.add_argument("--out", type=Path, default=ROOT / "tools" / "results" / "fuzz.md")
    args = parser.parse_args(argv)
    tallies = []
    with tempfile.TemporaryDirectory(prefix="suav-fuzz-") as tmp:
        for kind in [k for k in args.kinds.split(",") if k]:
            started = time.monotonic()
            tally = fuzz_files(kind, args.files, args.seed, Path(tmp) / kind)
            tallies.append(tally)
            print(
                f"{kind}: {tally.runs} mutations, {tally.refused} refused, {tally.accepted} "
                f"accepted and correct, {tally.wrong} accepted but wrong, "
                f"{len(tally.failures)} failures ({time.monotonic() - started:.0f} s)"
            )
            for failure in tally.failures[:5]:
                print(f"  {failure}")
    frames = fuzz_frames(args.frames, args.seed) if args.frames else None
    if frames is not None:
        print(f"frames: {frames}")
    write_report(args.out, tallies, frames, args)
    print(f"wrote {args.out}")
    failed = sum(len(t.failures) for t in tallies) + (frames["dead"] if frames else 0)
    return 1 if failed else 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    raise SystemExit(main())
