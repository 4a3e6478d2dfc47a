"""Mutations of the user's files and the verdict on what the CLI made of each.

Shared by ``tests/test_fuzz_files.py`` (a few seeded mutations per kind, seconds each) and
``tools/fuzz.py`` (thousands). A mutation is structural (a value of the parsed file replaced
by one of :data:`HOSTILE`, a key deleted or renamed, a list cut or nested deep) or textual
(bits flipped, a slice deleted, doubled or cut off). Every run must end in one of two ways:
exit status 2 with one line ``suav-sitl: error: ...`` and no output left behind, or a correct
result. A traceback, another exit status or a leftover output file is a failure.

"Correct" is judged for every accepted mutation, by a criterion of its kind that does not
trust the reader (the ``judge_*`` functions): what was read must equal what the original file
holds, except where the mutation changed the file, and there it must hold what the mutated
file says (or the reader must flag the file as damaged, for a log). An accepted mutation that
fails its judge is a silent acceptance, counted apart (``Tally.wrong``).
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import random
import struct
import tomllib
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Values a hostile user puts where a file expects something else.
HOSTILE: tuple[Any, ...] = (
    math.nan,
    math.inf,
    -math.inf,
    -1,
    0,
    1e308,
    -1e308,
    1e-300,
    2**64,
    "abc",
    "",
    True,
    False,
    [],
    {},
    [1.0, 2.0],
    {"a": 1},
)


@dataclass
class Tally:
    """The verdicts of one file kind: counts by outcome and the first failures in detail."""

    kind: str
    runs: int = 0
    refused: int = 0  # exit 2 with one line
    accepted: int = 0  # a result, judged correct
    wrong: int = 0  # a result that its judge finds wrong: a silent acceptance
    failures: list[str] = field(default_factory=list)

    def add(self, verdict: str | None, accepted: bool, what: str) -> None:
        self.runs += 1
        if verdict is not None:
            self.failures.append(f"{what}: {verdict}")
            self.wrong += verdict.startswith(WRONG)
        elif accepted:
            self.accepted += 1
        else:
            self.refused += 1

    def merge(self, other: Tally) -> None:
        self.runs += other.runs
        self.refused += other.refused
        self.accepted += other.accepted
        self.wrong += other.wrong
        self.failures += other.failures


#: How a judge's verdict on an accepted mutation begins when the result is wrong.
WRONG = "accepted but wrong"


# -- mutations ---------------------------------------------------------------------------------


def _places(data: Any, limit: int = 5000) -> list[tuple[Any, Any]]:
    """(container, key) of every value in nested dicts and lists (the first ``limit``)."""
    out, stack = [], [data]
    while stack and len(out) < limit:
        item = stack.pop()
        keys = item.keys() if isinstance(item, dict) else range(len(item))
        for key in keys:
            out.append((item, key))
            if isinstance(item[key], dict | list):
                stack.append(item[key])
    return out


def mutate_tree(rng: random.Random, data: Any) -> Any:
    """A copy of parsed ``data`` with one structural change."""
    data = copy.deepcopy(data)
    places = _places(data)
    if not places:
        return rng.choice(HOSTILE)
    container, key = rng.choice(places)
    action = rng.randrange(6)
    if action == 0 and isinstance(container, dict):
        del container[key]
    elif action == 1 and isinstance(container, dict):
        container[f"{key}_x" if rng.random() < 0.5 else key[::-1]] = container.pop(key)
    elif action == 2 and isinstance(container[key], list) and container[key]:
        value = container[key]
        container[key] = value[: rng.randrange(len(value))] or value * 3
    elif action == 3:
        nested: Any = container[key]
        for _ in range(rng.choice((3, 40, 200))):
            nested = [nested]
        container[key] = nested
    else:
        container[key] = rng.choice(HOSTILE)
    return data


def mutate_bytes(rng: random.Random, data: bytes) -> bytes:
    """``data`` with bits flipped, a slice deleted, doubled or replaced, or its tail cut."""
    data = bytearray(data)
    if not data:
        return bytes(rng.randrange(256) for _ in range(8))
    action = rng.randrange(5)
    start = rng.randrange(len(data))
    end = min(len(data), start + rng.choice((1, 4, 16, 256)))
    if action == 0:
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    elif action == 1:
        del data[start:end]
    elif action == 2:
        data[start:start] = data[start:end]
    elif action == 3:
        data[start:end] = bytes(rng.randrange(256) for _ in range(end - start))
    else:
        del data[start:]
    return bytes(data)


def _mutate_text(rng: random.Random, text: str, load, dump, deep) -> str:
    """A structural mutation of parsed ``text`` (7 in 10), text nested far beyond any
    parser's recursion (``deep(text, depth)``, 1 in 20), or a byte mutation."""
    roll = rng.random()
    if roll < 0.05:
        return deep(text, rng.choice((1000, 100_000)))
    if roll < 0.7:
        try:
            return dump(mutate_tree(rng, load(text)))
        except (TypeError, ValueError, RecursionError):
            pass  # not representable (in TOML, a list of tables and values): mutate the text
    return mutate_bytes(rng, text.encode()).decode("utf-8", "replace")


def mutate_json(rng: random.Random, text: str) -> str:
    def deep(text: str, n: int) -> str:
        return f'{text.rstrip()[:-1]}, "deep": {"[" * n}{"]" * n}}}'

    return _mutate_text(rng, text, json.loads, json.dumps, deep)


def mutate_toml(rng: random.Random, text: str) -> str:
    import tomli_w

    def deep(text: str, n: int) -> str:
        return f"deep = {'[' * n}{']' * n}\n{text}"

    return _mutate_text(rng, text, tomllib.loads, tomli_w.dumps, deep)


def _top_records(data: bytes):
    """(opcode, start, end) of the records outside chunks, in order."""
    position = 8
    while position + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, position)
        yield opcode, position, position + 9 + length
        position += 9 + length


def unguarded_mcap(data: bytes) -> bytes:
    """An MCAP file with its chunks' CRCs set to 0 (not computed), so that a mutation inside
    a chunk reaches the records instead of failing the CRC, and the data section's CRC made
    again to match (so the file is as consistent as one whose writer skipped chunk CRCs).
    Uncompressed chunks only."""
    import zlib

    out = bytearray(data)
    for opcode, start, _ in _top_records(bytes(out)):
        if opcode == 0x06:  # chunk: start, end, uncompressed size, then the CRC
            struct.pack_into("<I", out, start + 9 + 24, 0)
        elif opcode == 0x0F and start + 13 <= len(out):  # data end: the data section's CRC
            struct.pack_into("<I", out, start + 9, zlib.crc32(out[:start]))
            break
    return bytes(out)


def mutate_mcap_schema(rng: random.Random, data: bytes) -> bytes:
    """An uncompressed, unguarded MCAP with one field name in a schema record renamed (same
    length, so the protobuf stays well formed)."""
    names = [b"energy", b"bank", b"shadow", b"heading", b"position", b"in_shadow", b"p_in"]
    name = rng.choice(names)
    schemas = [(a, b) for opcode, a, b in _top_records(data) if opcode == 0x03]
    spots = [i for a, b in schemas for i in range(a, b) if data.startswith(name, i)]
    if not spots:
        return data
    spot = rng.choice(spots)
    renamed = bytes(reversed(name)) if rng.random() < 0.5 else name.upper()
    return unguarded_mcap(data[:spot] + renamed + data[spot + len(name) :])


# -- running the CLI ---------------------------------------------------------------------------


def run_cli(argv: list[str]) -> tuple[int | None, str, str]:
    """(exit status, stderr, traceback or "") of ``suav-sitl argv`` run in this process."""
    from suav_sitl.cli import main

    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = main(argv)
    except SystemExit as exit_:
        return (exit_.code if isinstance(exit_.code, int) else 2), err.getvalue(), ""
    except BaseException:  # noqa: BLE001 - any escape is the failure being counted
        return None, err.getvalue(), traceback.format_exc(limit=-3)
    return rc, err.getvalue(), ""


def verdict(
    rc: int | None, err: str, trace: str, outputs: list[Path], ok: tuple[int, ...] = (0,)
) -> tuple[str | None, bool]:
    """(failure or None, accepted) of one run: ``ok`` statuses are a result; 2 must come with
    one error line and no output file left behind."""
    if trace:
        return f"traceback {trace.strip().splitlines()[-1]}", False
    if rc in ok:
        return None, True
    if rc != 2:
        return f"exit status {rc}: {err.strip()[:200]}", False
    lines = err.strip().splitlines()
    if len(lines) != 1 or not lines[0].startswith("suav-sitl: error: "):
        return f"not one error line: {err.strip()[:300]!r}", False
    left = [str(p) for p in outputs if p.exists()]
    if left:
        return f"left behind {left}", False
    return None, False


def fuzz(
    kind: str,
    count: int,
    seed: int,
    mutate: Callable[[random.Random], bytes | str],
    check: Callable[[Path], tuple[str | None, bool]],
    folder: Path,
) -> Tally:
    """``count`` mutations of one kind, each written to a fresh file in ``folder`` and judged
    by ``check``."""
    rng = random.Random(seed)
    tally = Tally(kind)
    for i in range(count):
        case = folder / f"{kind}-{i}"
        case.mkdir(parents=True)
        content = mutate(rng)
        target = case / {"mcap": "in.mcap", "plan": "plan.json"}.get(kind, "in.toml")
        if isinstance(content, str):
            target.write_text(content, encoding="utf-8", errors="surrogateescape")
        else:
            target.write_bytes(content)
        failure, accepted = check(target)
        tally.add(failure, accepted, f"{kind} #{i} (seed {seed})")
    return tally


# -- the base files and the check of each kind --------------------------------------------------

FIXTURE_PLAN = Path(__file__).parent / "fixtures" / "default-seed1-plan.json"

#: A sweep spec that exercises every section: ranges of numbers and times, seeds, a budget.
BASE_SPEC = """\
name = "fuzz"
scenarios = ["@default"]
methods = ["iwoa", "pso"]
seeds = [0, 1]

[budget]
pop_size = 5
iterations = 1

[vary]
sky.tau_b = [0.3, 0.5]
aircraft.equipment_power = { start = 6.0, stop = 7.0, step = 0.5 }
site.local_time = { start = 09:00:00, stop = 15:00:00, step = "3h" }
"""


def make_logs(folder: Path) -> dict[str, bytes]:
    """The base MCAP files: the fixture plan flown and recorded, zstd-compressed and
    uncompressed with its chunk CRCs cleared."""
    from suav_sitl.plan import Plan
    from suav_sitl.record.sample_flight import fly_and_record

    plan = Plan.load(FIXTURE_PLAN)
    out = {}
    for name, compression in (("zstd", "zstd"), ("raw", "none")):
        path = folder / f"base-{name}.mcap"
        fly_and_record(
            path,
            plan.scenario,
            plan.samples["bank"][:-1],
            plan=plan,
            recorder_options={"compression": compression, "handle_signals": False},
        )
        out[name] = path.read_bytes() if name == "zstd" else unguarded_mcap(path.read_bytes())
    return out


def mcap_mutator(logs: dict[str, bytes]) -> Callable[[random.Random], bytes]:
    def mutate(rng: random.Random) -> bytes:
        roll = rng.random()
        if roll < 0.4:
            return mutate_bytes(rng, logs["zstd"])
        if roll < 0.7:
            return mutate_bytes(rng, logs["raw"])
        return mutate_mcap_schema(rng, logs["raw"])

    return mutate


def read_originals(logs: dict[str, bytes], folder: Path) -> list:
    """The unmutated logs of :func:`make_logs`, read: what an accepted mutation must equal."""
    from suav_sitl.record import read_log

    out = []
    for name, data in logs.items():
        path = folder / f"original-{name}.mcap"
        path.write_bytes(data)
        out.append(read_log(path))
    return out


def check_mcap(path: Path, originals: list, actions: tuple[str, ...] = ("info", "check")) -> tuple:
    """``log info``, ``log check`` (1 is a result: a replay check failed) and, when asked,
    ``view --save``; an accepted log must pass :func:`judge_mcap`."""
    for action in actions:
        if action == "view":
            out = path.with_suffix(".rrd")
            rc, err, trace = run_cli(["view", str(path), "--save", str(out)])
            failure, accepted = verdict(rc, err, trace, [out])
            if failure is None and accepted and not out.exists():
                failure = "view exited 0 without its .rrd"
        else:
            rc, err, trace = run_cli(["log", action, str(path)])
            failure, accepted = verdict(rc, err, trace, [], ok=(0, 1))
        if failure is not None:
            return f"{action}: {failure}", False
    if accepted:
        return judged(judge_mcap, path, originals), True
    return None, accepted


def check_plan(path: Path) -> tuple:
    """``export``: a result is a waypoint file of a plan that passes :func:`judge_plan`; a
    refusal leaves none."""
    out = path.with_suffix(".waypoints")
    rc, err, trace = run_cli(["export", str(path), "-o", str(out)])
    failure, accepted = verdict(rc, err, trace, [out])
    if failure is None and accepted and not out.exists():
        failure = "export exited 0 without its file"
    if failure is None and accepted:
        failure = judged(judge_plan, path, FIXTURE_PLAN.read_text())
    return failure, accepted


def check_scenario(path: Path) -> tuple:
    """``scenario check``; an accepted scenario must be one a plan can be made for (its
    rollout's steps and memory within the limits)."""
    rc, err, trace = run_cli(["scenario", "check", str(path)])
    failure, accepted = verdict(rc, err, trace, [])
    if failure is None and accepted:
        from suav_sitl.scenario import default_scenario_text

        failure = judged(judge_scenario, path, default_scenario_text())
    return failure, accepted


def check_spec(path: Path) -> tuple:
    """Load the spec and, for a small one, make its cells; an accepted spec's results folder
    must lie inside ``out/``."""
    from suav_sitl.commands.sweep import default_folder
    from suav_sitl.errors import UserError
    from suav_sitl.sweep.spec import load_spec

    try:
        spec = load_spec(path)
        if spec.n_cells <= 64:
            spec.cells()
        folder = default_folder(spec.name, path.parent / "out")
    except UserError as error:
        text = str(error)
        return (None if "\n" not in text else f"not one line: {text[:300]!r}"), False
    except Exception:  # noqa: BLE001 - any other escape is a failure
        return f"traceback {traceback.format_exc(limit=-2).strip().splitlines()[-1]}", False
    if not folder.resolve().is_relative_to((path.parent / "out").resolve()):
        return f"results folder {folder} outside out/", True
    return judged(judge_spec, path, spec), True


def make_sweep(folder: Path) -> Path:
    """A finished two-cell sweep in ``folder`` (planned in this process)."""
    from suav_sitl.sweep import run_sweep
    from suav_sitl.sweep.engines import Outcome
    from suav_sitl.sweep.spec import parse_spec

    class Here:
        name = "here"

        def run(self, fn, tasks):
            for task in tasks:
                yield Outcome(task.key, result=fn(task))

        def close(self):
            pass

    spec = parse_spec(
        'name = "cells"\nscenarios = ["@default"]\nseeds = 2\n'
        "[budget]\npop_size = 5\niterations = 1\n"
    )
    run_sweep(spec, folder, engine=Here(), progress=False)
    return folder


def check_cells(out: Path, key: str, base: Path | None = None) -> tuple:
    """``sweep report`` of a folder whose cell ``key`` was mutated, and the store's own
    reading: a bad cell is dropped (to be planned again; counted as refused), never a
    traceback."""
    from suav_sitl.sweep import ResultStore

    rc, err, trace = run_cli(["sweep", "report", str(out), "--no-plots"])
    failure, accepted = verdict(rc, err, trace, [])
    if failure is None:
        try:
            store = ResultStore(out)
            accepted = key in store.done_keys()
            store.table()
        except Exception:  # noqa: BLE001 - the store must never raise on a cell file
            failure = f"store: {traceback.format_exc(limit=-2).strip().splitlines()[-1]}"
    if failure is None and accepted and base is not None:
        failure = judged(judge_cell, out, base, key)
    return failure, accepted


def fuzz_cells(count: int, seed: int, base: Path, folder: Path) -> Tally:
    """``count`` mutations of one cell file of the sweep in ``base``, each in a fresh copy."""
    import shutil

    rng = random.Random(seed)
    tally = Tally("cell")
    cells = sorted((base / "cells").glob("*.json"))
    for i in range(count):
        out = folder / f"cell-{i}"
        shutil.copytree(base, out)
        victim = out / "cells" / rng.choice(cells).name
        victim.write_text(mutate_json(rng, victim.read_text()))
        failure, accepted = check_cells(out, victim.stem, base)
        tally.add(failure, accepted, f"cell #{i} (seed {seed})")
    return tally


# -- judging an accepted mutation ----------------------------------------------------------------

_MISSING = object()


def same(a: Any, b: Any) -> bool:
    """Deep equality of parsed or loaded values: NaN equals NaN, True is not 1, arrays and
    sequences by element, dataclasses by field."""
    import dataclasses

    import numpy as np

    if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b):
        return type(a) is type(b) and all(
            same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, np.ndarray | np.generic) or isinstance(b, np.ndarray | np.generic):
        a, b = np.asarray(a), np.asarray(b)
        if a.shape != b.shape or (a.dtype == bool) != (b.dtype == bool):
            return False
        if a.dtype.kind in "fc" or b.dtype.kind in "fc":
            return bool(np.array_equal(a, b, equal_nan=True))
        return (
            all(same(x, y) for x, y in zip(a.tolist(), b.tolist(), strict=True))
            if a.ndim
            else (same(a.item(), b.item()))
        )
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    try:
        return bool(a == b)
    except Exception:  # noqa: BLE001 - incomparable values differ
        return False


def touched(original: dict, mutated: Any) -> set[str]:
    """The top-level keys whose values differ between two parsed files (every key, when
    the mutated file is not a table)."""
    if not isinstance(mutated, dict):
        return set(original) | {"<root>"}
    keys = set(original) | set(mutated)
    return {k for k in keys if not same(original.get(k, _MISSING), mutated.get(k, _MISSING))}


def _wrong(problem: str) -> str:
    return f"{WRONG}: {problem}"


def judged(judge: Callable[..., str | None], *args: Any) -> str | None:
    """``judge(*args)``; an accepted file that the judge cannot even read back is wrong."""
    try:
        return judge(*args)
    except Exception as error:  # noqa: BLE001 - the reader accepted what it cannot reload
        return _wrong(f"does not read back ({type(error).__name__}: {str(error)[:150]})")


def _parsed(path: Path, load) -> Any:
    try:
        return load(path.read_text(encoding="utf-8", errors="surrogateescape"))
    except Exception:  # noqa: BLE001 - read as text by the reader, not by this parser
        return None


#: Plan fields the file states but the plan recomputes (they must agree with the samples).
_PLAN_INFORMATION = ("package_version",)


def judge_plan(path: Path, original_text: str) -> str | None:
    """An accepted plan file: the plan it loads to holds the invariants of a plan, saves and
    loads back to itself, and equals the original plan except in the fields the mutation
    changed, where it holds what the mutated file says (or, for a field left out, the
    default)."""
    import numpy as np

    from suav_sitl import flight_record
    from suav_sitl.plan import Plan

    plan = Plan.load(path)
    s = plan.samples
    n = len(s["t"])
    for f in flight_record.FIELDS:
        values = np.asarray(s[f.name])
        if values.shape != (n,):
            return _wrong(f"samples.{f.name} holds {values.shape} entries for {n} steps")
        if values.dtype.kind == "f" and not np.all(np.isfinite(values)):
            return _wrong(f"samples.{f.name} is not finite")
    if n > 1 and not np.all(np.diff(s["t"]) > 0):
        return _wrong("t does not increase")
    if not isinstance(plan.feasible, bool) or plan.pop_size < 0 or plan.max_iter < 0:
        return _wrong("feasible, pop_size or max_iter out of their domains")
    if np.shape(plan.params) != (len(plan.building_names), 3):
        return _wrong("params do not match the buildings")
    loaded = plan.to_dict()
    again = Plan.from_text(json.dumps(loaded)).to_dict()
    if not same(json.loads(json.dumps(again)), json.loads(json.dumps(loaded))):
        return _wrong("the plan does not save and load back to itself")
    original_raw = json.loads(original_text)
    raw = _parsed(path, json.loads)
    changes = touched(original_raw, raw)
    if "samples" in changes and isinstance(raw.get("samples"), dict):
        changes |= {f"samples.{k}" for k in touched(original_raw["samples"], raw["samples"])}
    before = Plan.from_text(original_text).to_dict()
    after = json.loads(json.dumps(loaded))
    before = json.loads(json.dumps(before))
    for key in before:
        if key in _PLAN_INFORMATION:
            continue
        pairs = (
            [(f"samples.{k}", before[key][k], after[key].get(k, _MISSING)) for k in before[key]]
            if key == "samples"
            else [(key, before[key], after[key])]
        )
        for name, was, now in pairs:
            stated = _stated(raw, name)
            if name not in changes and not same(was, now):
                return _wrong(f"{name} changed, which the mutation did not touch")
            if name in changes and stated is not _MISSING and not same(stated, now):
                return _wrong(f"the file says {name} = {_short(stated)}, the plan {_short(now)}")
    return None


def _stated(raw: Any, name: str) -> Any:
    """What a parsed file states at a dotted ``name`` (``_MISSING`` where it states none)."""
    for part in name.split("."):
        if not isinstance(raw, dict) or part not in raw:
            return _MISSING
        raw = raw[part]
    return raw


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


#: The scenario's attributes and the TOML tables (or keys) they are read from.
_SCENARIO_TABLES = {
    "name": ("name",),
    "site": ("site",),
    "sky": ("sky",),
    "aircraft": ("aircraft",),
    "flight": ("flight",),
    "buildings": ("buildings",),
    "planner": ("planner",),
    "footprints": ("footprints", "city"),
    "wind": ("wind",),
}


def _new_non_finite(value: Any, original: Any, where: str = "") -> str | None:
    """The first number in a loaded value (dataclasses, tuples, arrays) that is not finite
    where the original's is (an unbounded default such as an infinite ratio stays allowed),
    or None."""
    import dataclasses

    import numpy as np

    if dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            was = getattr(original, f.name, None) if dataclasses.is_dataclass(original) else None
            found = _new_non_finite(getattr(value, f.name), was, f"{where}.{f.name}")
            if found:
                return found
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            was = original[i] if isinstance(original, list | tuple) and i < len(original) else None
            found = _new_non_finite(item, was, f"{where}[{i}]")
            if found:
                return found
    elif isinstance(value, np.ndarray) and value.dtype.kind == "f":
        if not np.all(np.isfinite(value)) and not same(value, original):
            return where
    elif isinstance(value, float) and not math.isfinite(value) and not same(value, original):
        return where
    return None


def judge_scenario(path: Path, original_text: str) -> str | None:
    """An accepted scenario file: equal to the original scenario except in the sections the
    mutation changed, every number finite, and its rollout within the step limit."""
    from suav_sitl import limits
    from suav_sitl.scenario import load_scenario, parse_scenario

    scenario = load_scenario(path)
    if scenario.flight.max_steps(scenario.aircraft.speed) > limits.MAX_STEPS:
        return _wrong("a scenario whose rollout exceeds the step limit")
    original = parse_scenario(original_text)
    found = _new_non_finite(scenario, original)
    if found:
        return _wrong(f"{found} is not finite")
    changes = touched(tomllib.loads(original_text), _parsed(path, tomllib.loads))
    for attribute, tables in _SCENARIO_TABLES.items():
        if not changes.intersection(tables) and not same(
            getattr(original, attribute), getattr(scenario, attribute)
        ):
            return _wrong(f"{attribute} changed, which the mutation did not touch")
    return None


#: The spec's attributes and the TOML keys (or tables) they are read from.
_SPEC_KEYS = {
    "name": ("name",),
    "scenarios": ("scenarios",),
    "axes": ("vary",),
    "methods": ("methods",),
    "objectives": ("objectives",),
    "seeds": ("seeds",),
    "pop_size": ("budget",),
    "iterations": ("budget",),
    "fly": ("fly",),
}


def judge_spec(path: Path, spec) -> str | None:
    """An accepted sweep spec: equal to the base spec except where the mutation changed
    it, a name it states held as stated, and every varied number finite."""
    from suav_sitl.sweep.spec import parse_spec

    raw = _parsed(path, tomllib.loads)
    changes = touched(tomllib.loads(BASE_SPEC), raw)
    original = parse_spec(BASE_SPEC)
    for attribute, keys in _SPEC_KEYS.items():
        if not changes.intersection(keys) and not same(
            getattr(original, attribute), getattr(spec, attribute)
        ):
            return _wrong(f"{attribute} changed, which the mutation did not touch")
    if isinstance(raw, dict) and isinstance(raw.get("name"), str) and raw["name"] != spec.name:
        return _wrong(f"the file names the sweep {raw['name']!r}, the spec {spec.name!r}")
    for axis in spec.axes:
        if any(isinstance(v, float) and not math.isfinite(v) for v in axis.values):
            return _wrong(f"{axis.path} varies over a number that is not finite")
    return None


def judge_cell(out: Path, base: Path, key: str) -> str | None:
    """An accepted (kept) cell: its row in the results table equals the original row except
    in the columns the mutation changed, which hold what the file says, of the same kind."""
    from suav_sitl.sweep import ResultStore

    def row(folder: Path) -> dict:
        table = ResultStore(folder).table()
        rows = table[table["cell"] == key].to_dict("records")
        return rows[0] if rows else {}

    before, after = row(base), row(out)
    if not after:
        return _wrong("the kept cell has no row in the results table")
    original = json.loads((base / "cells" / f"{key}.json").read_text())
    raw = _parsed(out / "cells" / f"{key}.json", json.loads)
    changes = touched(original, raw)
    if "row" in changes and isinstance(raw, dict) and isinstance(raw.get("row"), dict):
        changes |= set(touched(original["row"], raw["row"]))
    for column in set(before) | set(after):
        was, now = before.get(column, _MISSING), after.get(column, _MISSING)
        if same(was, now) or (_nan(was) and _nan(now)):
            continue
        if column not in changes and not (column == "scenario_text" and "scenario_text" in changes):
            return _wrong(f"column {column} changed, which the mutation did not touch")
        if _kind(was) != _kind(now):
            return _wrong(f"column {column} holds {_short(now)} where a {_kind(was)} was")
    return None


def _nan(value: Any) -> bool:
    return isinstance(value, float) and math.isnan(value)


def _kind(value: Any) -> str:
    if value is None or _nan(value):
        return "missing"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int | float):
        return "number"
    return type(value).__name__


def judge_mcap(path: Path, originals: list) -> str | None:
    """An accepted log: read as damaged or incomplete (flagged), or read to the same
    channels, messages, schemas and metadata as one of the unmutated logs."""
    from suav_sitl.record import read_log

    log = read_log(path)
    if not log.complete:
        return None  # flagged: log info and log check say it is incomplete
    if any(_same_log(log, original) for original in originals):
        return None
    return _wrong(f"complete, but not what was written: {_log_difference(log, originals[0])}")


def _log_parts(log) -> dict:
    metadata = {name: dict(values) for name, values in log.metadata.items()}
    metadata.get("recording", {}).pop("created_utc", None)
    messages = {
        topic: [(t, m.SerializeToString()) for t, m in items]
        for topic, items in log.messages.items()
    }
    return {
        "metadata": metadata,
        "schemas": dict(log.schemas),
        "messages": messages,
        "channels": {topic: dict(c) for topic, c in log.channels.items()},
    }


def _same_log(log, original) -> bool:
    return _log_difference(log, original) == ""


def _log_difference(log, original) -> str:
    a, b = _log_parts(log), _log_parts(original)
    for part in ("metadata", "schemas", "messages"):
        if not same(a[part], b[part]):
            return part
    if a["channels"].keys() != b["channels"].keys():
        return "the topics"
    for topic, fields in b["channels"].items():
        if fields.keys() != a["channels"][topic].keys():
            return f"{topic}'s fields"
        for name, values in fields.items():
            if not same(values, a["channels"][topic][name]):
                return f"{topic} {name}"
    return ""
