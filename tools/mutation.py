"""Mutation testing with cosmic-ray, one module at a time, against the tests that cover it.

    setsid -w nice -n 19 python tools/mutation.py suav_sitl/cost.py [--minutes 30]
    python tools/mutation.py --list            # the modules in scope and their tests
    python tools/mutation.py --summary         # the committed results, every module

Needs the ``mutation`` extra (``pip install -e .[mutation]``). CI does not run it: a module
takes minutes to an hour, and the score is a measure of the tests, not a gate.

What it does, for the module given:

1. copies the package, tests, tools, examples, docs, logs and pyproject.toml into
   ``$TMPDIR/suav-mutation/<module>/``, so that the mutants (cosmic-ray edits the source in
   place) never touch the work tree;
2. runs the module's tests (``test_args``) once unmutated, which must pass (compiling with
   a fresh numba cache, as a mutant does), and sets the per-mutant timeout to
   ``max(TIMEOUT_FLOOR, TIMEOUT_FACTOR * workers * baseline)`` seconds;
3. makes a cosmic-ray session (``cosmic-ray init``, then ``cr-filter-operators`` with the
   operators of ``operator_exclusions``) and runs its mutants one at a time, in random
   order, as cosmic-ray's local distributor does; with ``--minutes`` it stops between two
   mutants when the time is up, and the next run goes on with those left (the session is
   made anew when the module's source has changed, or with ``--fresh``); ``--recheck``
   runs the session's survivors again, against the tests as they are now (after tests were
   written for them): those not listed as equivalent before the mutants not run yet, the
   listed ones after; ``--workers 2`` runs two mutants at once, each in a copy of its own;
4. writes ``tools/results/mutation/<module>.json`` (every mutant run and its outcome, and
   the sha256 of the module's source) and ``<module>.md`` (the score and the diff of each
   survivor). A timeout counts as killed, as in cosmic-ray, and is listed apart.

Equivalent survivors. A survivor that no test can kill (it changes no behaviour) is listed
in ``tools/mutation_equivalents.toml`` with the reason: its module, the source line(s) the
mutant removes and the one(s) it puts in (whitespace ignored, so one entry covers the same
change wherever the module makes it; an entry for a change too common for that also names
its line). The survivors' report marks each listed one with its
reason, and ``--summary`` gives, over the committed results of every module, the score of
the mutants run and the score of the non-equivalent ones, and names each survivor that is
neither killed nor listed.

Going on from the committed results. A session lives in ``$TMPDIR`` and is lost with the
machine, but the results JSON keeps every mutant run. A new session (not with ``--fresh``)
of a module whose source is the one of its JSON takes the JSON's outcomes as its results, so
that those mutants are not run again: the same source makes the same mutants, matched by
operator and occurrence (and checked by line). The source is the one of the JSON if its
``source_sha256`` is the module's; a JSON written before it recorded one is of the module
as it was at the commit that last wrote the JSON. ``--recheck`` then runs the survivors
again, as in a kept session, and the run time goes on from the JSON's. A changed source
starts anew.

Annotations. Every module starts with ``from __future__ import annotations``, so no
annotation is ever evaluated: a mutant that lies wholly inside one (``str | Path`` into
``str & Path``) cannot change behaviour. Such mutants are not run; they are listed as
``equivalent (annotation)`` and left out of the score. Only annotations count (an
argument's, a return's, an annotated assignment's), and only in a module with that import:
``*,`` into ``/,`` in a signature is not inside any annotation, and it does change how the
function can be called. ``--count`` gives, for each module in scope, how many mutants
``cosmic-ray init`` makes and how many of them are annotation-equivalent.

Operators. cosmic-ray replaces each binary operator by each of the eleven others and each
comparison by each of the seven others; most of those (``a + b`` into ``a >> b``, ``x < y``
into ``x is y``) die at the first test and only cost time. As in mutmut, an arithmetic or
bitwise operator is replaced by its sibling only (+ and -, * and /, // and /, % and //, **
and *, << and >>, & and |, ^ and |) and a comparison by its boundary and its negation (< and
<=, < and >=, == and !=, is and is not). Every other operator of cosmic-ray is kept: numbers
+-1, True/False, and/or, not added, unary operators, break/continue, loops run zero times,
exceptions replaced, decorators removed.

Numba. The physics kernels are ``@numba.njit(cache=True)`` and ``@physics_ufunc`` (a lazily
built ``numba.vectorize``, cached too), and numba's on-disk cache checks only the timestamp
of the kernel's own file, not of the kernels it inlines from other files (``rifds/flow.py``
inlines those of ``energy.py``). A mutant in a module with numba code therefore runs its
tests with a new, empty ``NUMBA_CACHE_DIR``: every kernel the tests touch compiles again
(correct, 10-30 s a mutant). ``NUMBA_DISABLE_JIT=1`` would be correct too, but the flight
rollouts then run in the interpreter and the tests take minutes. A module without numba code
shares one cache warmed by the baseline run, as its mutants cannot change any compiled
kernel.

Run time on the project's 2-core machine, shared (one worker, ``nice -n 19``, load 3-5),
measured: cost.py 64 mutants in 6.5 min; record/replay_checks.py 308 mutants, ~50 min
(124 run in 21 min); sweep/store.py 67 mutants, ~25 min (its tests take a minute, the
local-pool sweeps of test_sweep.py). Estimated from those, for the modules not run yet:
sweep/spec.py ~40 min, sweep/runner.py ~15 min, sitl/mission.py ~45 min, optim/ ~1.5 h,
and with numba's compilation per mutant energy.py ~30 min, dynamics.py ~1 h, solar.py,
shadow.py and buildings.py 2.5-3.5 h each. ``tools/results/mutation.md`` has the figures.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cosmic_ray.work_item import WorkResult

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "tools" / "results" / "mutation"
EQUIVALENTS = ROOT / "tools" / "mutation_equivalents.toml"  # survivors no test can kill, why
WORK = Path(tempfile.gettempdir()) / "suav-mutation"  # one copy and session per module
TIMEOUT_FACTOR = 3.0
TIMEOUT_FLOOR = 60.0  # [s] well above a slow run of any module's tests on a loaded machine
PYTEST = ["-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "--no-header", "-W", "ignore"]

_OPT = [
    "tests/test_optim.py",
    "tests/test_optim_benchmarks.py",
    "tests/test_optim_symmetry.py",
    "tests/test_optim_options.py",
]
_SWEEP = [
    "tests/test_sweep_spec.py",
    "tests/test_sweep_resume.py",
    "tests/test_sweep_wind.py",  # the [fly] table and the guidance of flying cells
    "tests/test_properties_more.py",
    "tests/test_sweep.py",
    # The engines' process handling: slow, and not this code. Named one by one: a ``-k``
    # expression would also drop any test of the kill files whose name holds its words.
    *(
        f"--deselect=tests/test_sweep.py::{name}"
        for name in (
            "test_killed_local_worker_gets_its_cell_retried",
            "test_killed_client_leaves_no_workers_and_resumes",
            "test_dask_sweep_gives_the_same_rows_as_the_local_pool",
            "test_killed_dask_worker_mid_sweep_every_cell_exactly_once",
            "test_unreachable_dask_scheduler_is_one_user_error",
        )
    ),
]
_REPLAY = ["tests/test_replay_bounds.py", "tests/test_replay.py"]

#: The pytest arguments that cover each module in scope (issue 18): the fast, direct tests
#: first, since pytest stops at the first failure.
MODULE_TESTS: dict[str, list[str]] = {
    "suav_sitl/cost.py": [
        "tests/test_constraints.py",
        "tests/test_planner.py",
        "tests/test_regression.py",
    ],
    "suav_sitl/record/replay_checks.py": _REPLAY,
    "suav_sitl/sweep/store.py": _SWEEP,
    "suav_sitl/sweep/spec.py": _SWEEP,
    "suav_sitl/sweep/runner.py": _SWEEP,
    "suav_sitl/energy.py": [
        "tests/test_energy.py",
        "tests/test_rifds.py",
        "tests/test_regression.py",
    ],
    "suav_sitl/solar.py": ["tests/test_solar.py", "tests/test_shadow.py", "tests/test_rifds.py"],
    "suav_sitl/dynamics.py": [
        "tests/test_rifds.py",
        "tests/test_sitl_vehicle.py",
        "tests/test_regression.py",
    ],
    "suav_sitl/shadow.py": [
        "tests/test_shadow.py",
        "tests/test_rifds.py",
        "tests/test_regression.py",
    ],
    "suav_sitl/buildings.py": [
        "tests/test_buildings.py",
        "tests/test_properties.py",
        "tests/test_rifds.py",
    ],
    "suav_sitl/sitl/mission.py": [
        "tests/test_tolerances.py",
        "tests/test_properties.py",
        "tests/test_properties_more.py",
        "tests/test_mission_export.py",
        "tests/test_sitl_vehicle.py",
    ],
    **{
        f"suav_sitl/optim/{name}.py": _OPT
        for name in ("__init__", "_common", "de", "functions", "gwo", "iwoa", "pso", "woa")
    },
    "suav_sitl/optim/gsa.py": [*_OPT, "tests/test_optim_gsa.py"],
}

_SIBLINGS = {
    "ReplaceBinaryOperator": {
        "Add_Sub", "Sub_Add", "Mul_Div", "Div_Mul", "FloorDiv_Div", "Mod_FloorDiv",
        "Pow_Mul", "LShift_RShift", "RShift_LShift", "BitOr_BitAnd", "BitAnd_BitOr",
        "BitXor_BitOr",
    },
    "ReplaceComparisonOperator": {
        "Eq_NotEq", "NotEq_Eq", "Lt_LtE", "LtE_Lt", "Gt_GtE", "GtE_Gt",
        "Lt_GtE", "GtE_Lt", "LtE_Gt", "Gt_LtE", "Is_IsNot", "IsNot_Is",
    },
}  # fmt: skip


def operator_exclusions() -> list[str]:
    """Names (anchored regular expressions) of the cosmic-ray operators left out."""
    from cosmic_ray.plugins import operator_names

    excluded = []
    for name in operator_names():
        family, _, pair = name.removeprefix("core/").partition("_")
        if family in _SIBLINGS and pair not in _SIBLINGS[family]:
            excluded.append(f"^{name}$")
    return excluded


EQUIVALENT_ANNOTATION = "equivalent (annotation)"

Span = tuple[tuple[int, int], tuple[int, int]]  # (line, column) from, to; columns from 0


def annotation_spans(source: str) -> list[Span]:
    """Where the annotations of ``source`` lie, if none of them is ever evaluated (the module
    has ``from __future__ import annotations``); no spans otherwise."""
    tree = ast.parse(source)
    lazy = any(
        isinstance(node, ast.ImportFrom)
        and node.module == "__future__"
        and any(alias.name == "annotations" for alias in node.names)
        for node in tree.body
    )
    if not lazy:
        return []
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.arg | ast.AnnAssign):
            found.append(node.annotation)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            found.append(node.returns)
    return [
        ((a.lineno, a.col_offset), (a.end_lineno, a.end_col_offset)) for a in found if a is not None
    ]


def in_annotation(spans: list[Span], start: tuple[int, int], end: tuple[int, int]) -> bool:
    """Whether the source text from ``start`` to ``end`` lies wholly inside one of ``spans``."""
    return any(lo <= tuple(start) and tuple(end) <= hi for lo, hi in spans)


def uses_numba(module: Path) -> bool:
    """Whether a module defines compiled kernels (then each mutant gets a fresh numba cache)."""
    text = module.read_text()
    return "@numba." in text or "@physics_ufunc(" in text


def test_args(module: str, root: Path = ROOT) -> list[str]:
    """The pytest arguments of a module: ``tests/test_mutation_kills_<stem>.py`` (the tests
    written for its survivors) first, if there is one, then ``MODULE_TESTS``."""
    kills = f"tests/test_mutation_kills_{Path(module).stem.strip('_')}.py"
    return ([kills] if (root / kills).exists() else []) + MODULE_TESTS[module]


def run_tests(module: str) -> int:
    """The test command of one mutant (run by cosmic-ray in the copy): pytest's exit code.
    cosmic-ray starts it in a session of its own, whose autogroup would take its share of
    the CPU at nice 0 from every other session: it yields as the run does."""
    if os.getsid(0) == os.getpid():
        yield_to_other_sessions()
    env = dict(os.environ, PYTHONPATH=os.getcwd())
    fresh = None
    if uses_numba(Path(module)):
        fresh = tempfile.mkdtemp(prefix="numba-")
        env["NUMBA_CACHE_DIR"] = fresh
    try:
        cmd = [sys.executable, *PYTEST, *test_args(module, Path.cwd())]
        return subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, check=False).returncode
    finally:
        if fresh:
            shutil.rmtree(fresh, ignore_errors=True)


def _copy_project(work: Path) -> None:
    skip = shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis", "results")
    for name in ("suav_sitl", "tests", "tools", "examples", "docs", "logs"):
        shutil.copytree(ROOT / name, work / name, ignore=skip, dirs_exist_ok=True)
    shutil.copy2(ROOT / "pyproject.toml", work / "pyproject.toml")


def _write_config(work: Path, module: str, timeout: float) -> Path:
    import toml

    config = {
        "cosmic-ray": {
            "module-path": module,
            "timeout": timeout,
            "excluded-modules": [],
            # the copy's own tools/mutation.py, so that editing this file does not change a run
            "test-command": f"{sys.executable} tools/mutation.py --run-tests {module}",
            "distributor": {"name": "local"},
            "filters": {"operators-filter": {"exclude-operators": operator_exclusions()}},
        }
    }
    path = work / "mutation.toml"
    path.write_text(toml.dumps(config))
    return path


def _cosmic(work: Path, *args: str) -> str:
    bin_dir = Path(sys.executable).parent
    out = subprocess.run(
        [str(bin_dir / args[0]), *args[1:]], cwd=work, check=True, capture_output=True, text=True
    )
    return out.stdout


def _baseline(work: Path, module: str) -> float:
    """Seconds the module's tests take unmutated, compiling as a mutant does: with a fresh
    numba cache for a module with kernels (a resumed session's copy keeps a warm cache, whose
    baseline would be a fraction of a mutant's run and its timeout too short)."""
    start = time.monotonic()
    cmd = [sys.executable, *PYTEST, *test_args(module, work)]
    env = dict(os.environ, PYTHONPATH=str(work))
    with tempfile.TemporaryDirectory(prefix="numba-") as fresh:
        if uses_numba(work / module):
            env["NUMBA_CACHE_DIR"] = fresh
        if subprocess.run(cmd, cwd=work, env=env, check=False).returncode != 0:
            sys.exit(f"{module}: its tests fail unmutated; fix them first")
    return time.monotonic() - start


def outcome_of(result: dict) -> str:
    """A mutant's outcome in the results, from its cosmic-ray result (as ``cosmic-ray dump``
    gives it): killed, survived, incompetent, timeout, or the worker's outcome if abnormal."""
    if result["worker_outcome"] != "normal":
        return result["worker_outcome"]
    if result["test_outcome"] == "killed" and result["output"] == "timeout":
        return "timeout"
    return result["test_outcome"]


def _mutants(work: Path, module: str) -> tuple[list[dict], int]:
    """The mutants run so far (and those found equivalent), and how many are still pending."""
    spans = annotation_spans((work / module).read_text())
    rows, pending = [], 0
    for line in _cosmic(work, "cosmic-ray", "dump", "session.sqlite").splitlines():
        item, result = json.loads(line)
        mutation = item["mutations"][0]
        skipped = result is not None and result["worker_outcome"] == "skipped"
        if skipped and result["output"] != EQUIVALENT_ANNOTATION:
            continue  # an operator left out
        equivalent = in_annotation(spans, mutation["start_pos"], mutation["end_pos"])
        if result is None and not equivalent:
            pending += 1
            continue
        if equivalent:  # also one run before this check existed
            outcome, result = EQUIVALENT_ANNOTATION, {}
        else:
            outcome = outcome_of(result)
        rows.append(
            {
                "operator": mutation["operator_name"].removeprefix("core/"),
                "occurrence": mutation["occurrence"],
                "line": mutation["start_pos"][0],
                "definition": mutation.get("definition_name"),
                "outcome": outcome,
                "diff": "".join(result.get("diff") or ""),
            }
        )
    return rows, pending


def _summary(
    module: str, rows: list[dict], pending: int, seconds: float, load: str, digest: str
) -> dict:
    kinds = ("killed", "survived", "timeout")
    count = {k: sum(r["outcome"] == k for r in rows) for k in kinds}
    equivalent = sum(r["outcome"] == EQUIVALENT_ANNOTATION for r in rows)
    count["incompetent"] = len(rows) - sum(count.values()) - equivalent
    count["equivalent"] = equivalent
    dead = count["killed"] + count["timeout"]
    scored = dead + count["survived"]
    return {
        "module": module,
        "mutants": len(rows) + pending,
        "pending": pending,
        **count,
        "score": round(100.0 * dead / scored, 1) if scored else None,
        "seconds": round(seconds),  # over all the runs of this session
        "load_at_start": load,
        "source_sha256": digest,  # of the module as its mutants were made
    }


def results_stem(module: str) -> str:
    """The name of a module's results files: ``suav_sitl/sitl/mission.py`` is ``sitl.mission``."""
    return module.removeprefix("suav_sitl/").removesuffix(".py").replace("/", ".")


def _write_results(summary: dict, rows: list[dict]) -> Path:
    RESULTS.mkdir(parents=True, exist_ok=True)
    stem = results_stem(summary["module"])
    (RESULTS / f"{stem}.json").write_text(json.dumps({**summary, "mutants_run": rows}, indent=1))
    lines = [f"# {summary['module']}", "", "```", json.dumps(summary, indent=1), "```", ""]
    entries = load_equivalents().get(summary["module"], [])
    for row in rows:
        if row["outcome"] == "survived":
            head = f"## line {row['line']}: {row['operator']} in {row['definition']}"
            lines += [head, "", "```diff", row["diff"].strip(), "```", ""]
            why = equivalent_reason(row, entries)
            lines += [] if why is None else [f"Equivalent (listed): {why}", ""]
    equivalent = sorted({r["line"] for r in rows if r["outcome"] == EQUIVALENT_ANNOTATION})
    if equivalent:
        where = ", ".join(map(str, equivalent))
        lines += [f"Not run, {EQUIVALENT_ANNOTATION}: {summary['equivalent']} (lines {where}).", ""]
    path = RESULTS / f"{stem}.md"
    path.write_text("\n".join(lines))
    return path


def _squeezed(text: str) -> str:
    return "".join(text.split())


def changed_source(diff: str) -> tuple[str, str]:
    """The source a mutant's unified ``diff`` removes and the source it puts in, each with
    all whitespace dropped (cosmic-ray's diffs respace what they change: ``x[ -1]``)."""
    lines = diff.splitlines()
    removed = [x[1:] for x in lines if x.startswith("-") and not x.startswith("---")]
    added = [x[1:] for x in lines if x.startswith("+") and not x.startswith("+++")]
    return _squeezed("".join(removed)), _squeezed("".join(added))


def load_equivalents(path: Path = EQUIVALENTS) -> dict[str, list[dict]]:
    """The listed equivalent mutants, by module: each a dict with ``removed``, ``added``
    (whitespace dropped) and ``why``."""
    listed: dict[str, list[dict]] = {}
    for entry in tomllib.loads(path.read_text())["equivalent"]:
        removed, added = _squeezed(entry["removed"]), _squeezed(entry["added"])
        listed.setdefault(entry["module"], []).append({**entry, "removed": removed, "added": added})
    return listed


def equivalent_reason(row: dict, entries: list[dict]) -> str | None:
    """Why the survivor ``row`` is equivalent, if ``entries`` (its module's) list it. An
    entry with a ``line`` (for a change too common to name one mutant, ``return False``
    into ``True``) matches on that line only."""
    removed, added = changed_source(row["diff"])
    for entry in entries:
        if (entry["removed"], entry["added"]) != (removed, added):
            continue
        if entry.get("line") in (None, row.get("line")):
            return entry["why"]
    return None


COUNTS = ("mutants", "pending", "run", "killed", "survived", "listed", "annotation", "other")


def module_standing(results: dict, entries: list[dict], source: str = "current") -> dict:
    """One module's committed ``results`` against its listed equivalents (``entries``).

    Counts: ``run`` (the mutants run, annotations left out), ``killed`` (timeouts too),
    ``survived``, ``listed`` (survivors listed as equivalent), ``annotation`` (not run,
    equivalent) and ``other`` (run with another outcome, such as incompetent). Scores [%]:
    of the mutants run that were killed or survived, and of those less the listed
    survivors. ``unexplained``: the survivors not listed, as (line, operator). ``source``:
    whether the results are of the module's source as it is (``"current"``, ``"changed
    since"``, ``"missing"``)."""
    rows = results["mutants_run"]
    run = [r for r in rows if r["outcome"] != EQUIVALENT_ANNOTATION]
    dead = sum(r["outcome"] in ("killed", "timeout") for r in run)
    survivors = [r for r in run if r["outcome"] == "survived"]
    unexplained = [r for r in survivors if equivalent_reason(r, entries) is None]
    standing = {
        "module": results["module"],
        "mutants": results["mutants"],
        "pending": results["pending"],
        "run": len(run),
        "killed": dead,
        "survived": len(survivors),
        "listed": len(survivors) - len(unexplained),
        "annotation": len(rows) - len(run),
        "other": len(run) - dead - len(survivors),
        "unexplained": [(r["line"], r["operator"]) for r in unexplained],
        "source": source,
    }
    return {**standing, **_scores(dead, len(survivors), len(unexplained))}


def _scores(dead: int, survived: int, unexplained: int) -> dict:
    def percent(part: int, whole: int) -> float | None:
        return 100.0 * part / whole if whole else None

    return {
        "score": percent(dead, dead + survived),
        "score_non_equivalent": percent(dead, dead + unexplained),
    }


def _source_state(results: dict, path: Path, module: str) -> str:
    source = ROOT / module
    if not source.exists():
        return "missing"
    now = source_sha256(source.read_bytes())
    return "current" if now == recorded_sha256(results, path, module) else "changed since"


def standing(results_dir: Path = RESULTS, equivalents: Path = EQUIVALENTS) -> list[dict]:
    """``module_standing`` of every module with committed results, in ``MODULE_TESTS``'
    order, and the totals over them last (module ``"all"``, with ``no_results``: the
    modules in scope that have none yet)."""
    listed = load_equivalents(equivalents)
    found = {}
    for path in results_dir.glob("*.json"):
        results = json.loads(path.read_text())
        module = results["module"]
        state = _source_state(results, path, module)
        found[module] = module_standing(results, listed.get(module, []), state)
    order = [m for m in MODULE_TESTS if m in found] + sorted(set(found) - set(MODULE_TESTS))
    rows = [found[m] for m in order]
    total = {key: sum(r[key] for r in rows) for key in COUNTS}
    unexplained = [u for r in rows for u in r["unexplained"]]
    changed = any(r["source"] != "current" for r in rows)
    total |= {"module": "all", "unexplained": unexplained}
    total["source"] = "some changed since" if changed else "current"
    total["no_results"] = [m for m in MODULE_TESTS if m not in found]
    total |= _scores(total["killed"], total["survived"], len(unexplained))
    return [*rows, total]


def standing_table(rows: list[dict]) -> str:
    """``standing``'s rows as a markdown table, then each unexplained survivor and each
    module in scope without results. A module whose source has changed since its results
    were written is marked so: its mutants are of the older source, and its next run
    starts anew."""

    def percent(value: float | None) -> str:
        return "" if value is None else f"{value:.1f} %"

    lines = [
        "| module | mutants | pending | run | killed | survived | listed equivalent "
        "| unexplained | in annotations | score (of run) | score (of the non-equivalent) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        name = r["module"].removeprefix("suav_sitl/")
        name += "" if r["source"] == "current" else f" ({r['source']})"
        cells = [name, *(r[k] for k in ("mutants", "pending", "run", "killed", "survived"))]
        cells += [r["listed"], len(r["unexplained"]), r["annotation"]]
        cells += [percent(r["score"]), percent(r["score_non_equivalent"])]
        lines.append("| " + " | ".join(map(str, cells)) + " |")
    for r in rows[:-1]:
        if r["other"]:
            lines.append(f"- {r['module']}: {r['other']} run with another outcome (incompetent)")
        for line, operator in r["unexplained"]:
            lines.append(f"- unexplained: {r['module']}:{line} {operator}")
    lines += [f"- no results yet: {module}" for module in rows[-1]["no_results"]]
    return "\n".join(lines)


def source_sha256(source: bytes) -> str:
    """The hex sha256 of a module's source, as the results JSON records it."""
    return hashlib.sha256(source).hexdigest()


def recorded_sha256(results: dict, json_path: Path, module: str, root: Path = ROOT) -> str | None:
    """The sha256 of ``module``'s source when its results (``json_path``, read as ``results``)
    were written: the one they record, or for results written before they recorded it, that of
    the module at the commit that last wrote ``json_path``; None if neither is known."""
    if "source_sha256" in results:
        return results["source_sha256"]
    git = ["git", "-C", str(root)]
    where = json_path.resolve().relative_to(root.resolve()).as_posix()
    log = subprocess.run(
        [*git, "log", "-1", "--format=%H", "--", where], capture_output=True, text=True
    )
    commit = log.stdout.strip()
    if log.returncode != 0 or not commit:
        return None
    show = subprocess.run([*git, "show", f"{commit}:{module}"], capture_output=True)
    return source_sha256(show.stdout) if show.returncode == 0 else None


#: A mutant in a session: its job id, operator (without ``core/``), occurrence and first line.
Mutant = tuple[str, str, int, int]


def match_recorded(rows: list[dict], mutants: list[Mutant]) -> dict[str, dict]:
    """The recorded result (a row of ``mutants_run``) of each of a new session's ``mutants``
    that was run before, by job id. A mutant is its operator and occurrence; the annotation
    equivalents are left out (the run marks them again). Nothing matches if a recorded
    mutant lies on another line than the session's: then the source is not the one recorded."""
    by_key = {(op.removeprefix("core/"), occ): (job, line) for job, op, occ, line in mutants}
    found = {}
    for row in rows:
        if row["outcome"] == EQUIVALENT_ANNOTATION:
            continue
        match = by_key.get((row["operator"], row["occurrence"]))
        if match is None:
            continue  # an operator left out since
        job, line = match
        if line != row["line"]:
            return {}
        found[job] = row
    return found


def _work_result(row: dict) -> WorkResult:
    """The cosmic-ray result of a recorded row (the inverse of ``outcome_of``)."""
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult

    outcome, diff = row["outcome"], row["diff"]
    if outcome == "timeout":
        return WorkResult(WorkerOutcome.NORMAL, "timeout", TestOutcome.KILLED, diff)
    if outcome in {o.value for o in TestOutcome}:
        return WorkResult(WorkerOutcome.NORMAL, None, TestOutcome(outcome), diff)
    return WorkResult(WorkerOutcome(outcome), None, None, diff)


def _resume_recorded(work: Path, module: str) -> int:
    """Record into the new session in ``work`` the outcomes of the module's results JSON, if
    its source is the one they were run on, and carry over their run time; how many."""
    from cosmic_ray.work_db import WorkDB, use_db

    json_path = RESULTS / f"{results_stem(module)}.json"
    if not json_path.exists():
        return 0
    results = json.loads(json_path.read_text())
    if recorded_sha256(results, json_path, module) != source_sha256((work / module).read_bytes()):
        return 0
    with use_db(str(work / "session.sqlite"), WorkDB.Mode.open) as db:
        mutants = [
            (item.job_id, m.operator_name, m.occurrence, m.start_pos[0])
            for item in db.pending_work_items
            for m in item.mutations[:1]
        ]
        found = match_recorded(results["mutants_run"], mutants)
        for job, row in found.items():
            db.set_result(job, _work_result(row))
    if found:
        (work / "seconds").write_text(str(results.get("seconds", 0)))
    return len(found)


def _execute(
    work: Path, config: Path, module: str, deadline: float | None, recheck: bool, workers: int = 1
) -> None:
    """cosmic-ray's local distributor, one mutant at a time, stopping between two mutants
    once ``deadline`` (time.monotonic) has passed; the rest stay pending in the session.
    A mutant inside an annotation of ``module`` is marked skipped, as equivalent, unrun.
    With ``recheck``, the survivors run again, against the tests as they are now: those not
    listed as equivalent first, those listed after the mutants not run yet. With ``workers``
    above 1, that many mutants run at once, each in a copy of the project of its own."""
    from cosmic_ray.config import load_config
    from cosmic_ray.mutating import mutate_and_test
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult

    settings = load_config(str(config))
    spans = annotation_spans((work / module).read_text())
    here = os.getcwd()
    os.chdir(work)  # the mutation specs and the test command are relative to the copy
    try:
        with use_db("session.sqlite", WorkDB.Mode.open) as db:
            entries = load_equivalents().get(module, [])

            def listed(item, result) -> bool:
                row = {"diff": "".join(result.diff or ""), "line": item.mutations[0].start_pos[0]}
                return equivalent_reason(row, entries) is not None

            survivors = [
                (listed(item, result), item)
                for item, result in db.completed_work_items
                if recheck and result.test_outcome == TestOutcome.SURVIVED
            ]
            # The survivors not listed as equivalent first, then the mutants not run yet,
            # then the listed survivors: a recheck cut short by its budget has tried the new
            # tests on the survivors they were written for and on mutants never run before
            # it spends a whole run of the tests on each mutant believed equivalent.
            unexplained = [item for is_listed, item in survivors if not is_listed]
            equivalent = [item for is_listed, item in survivors if is_listed]
            to_run = []
            for item in unexplained + list(db.pending_work_items) + equivalent:
                mutation = item.mutations[0]
                if in_annotation(spans, mutation.start_pos, mutation.end_pos):
                    skip = WorkResult(WorkerOutcome.SKIPPED, output=EQUIVALENT_ANNOTATION)
                    db.set_result(item.job_id, skip)
                else:
                    to_run.append(item)
            test = (settings.test_command, settings.timeout)
            if workers == 1:
                for item in to_run:
                    if deadline is not None and time.monotonic() > deadline:
                        break
                    db.set_result(item.job_id, mutate_and_test(item.mutations, *test))
            else:
                _execute_in_copies(work, to_run, test, deadline, workers, db.set_result)
    finally:
        os.chdir(here)


def _execute_in_copies(work, items, test, deadline, workers: int, record) -> None:
    """Run the mutants of ``items`` on ``workers`` processes, each in a copy of ``work`` of
    its own (cosmic-ray mutates the module in place), handing out one mutant at a time and
    none once ``deadline`` has passed; ``record(job_id, result)`` as each one ends. A mutant
    with a numba kernel compiles in a cache of its own, so the copies share nothing."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    from cosmic_ray.mutating import mutate_and_test

    context = multiprocessing.get_context("fork")
    copies = context.SimpleQueue()
    for index in range(workers):
        copy = work.with_name(f"{work.name}.worker{index}")
        shutil.rmtree(copy, ignore_errors=True)
        shutil.copytree(work, copy, ignore=shutil.ignore_patterns("session.sqlite"))
        copies.put(str(copy))
    with ProcessPoolExecutor(workers, context, initializer=_enter_copy, initargs=(copies,)) as pool:
        queue, running = iter(items), {}
        while True:
            while len(running) < workers and (deadline is None or time.monotonic() < deadline):
                item = next(queue, None)
                if item is None:
                    break
                running[pool.submit(mutate_and_test, item.mutations, *test)] = item.job_id
            if not running:
                return
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                record(running.pop(future), future.result())


def _enter_copy(copies) -> None:
    """A worker's start: work in the next copy of the project nobody has taken."""
    os.chdir(copies.get())


def _open_session(work: Path, module: str, fresh: bool) -> bool:
    """Copy the project into ``work``; True when a new session must be made there (none yet,
    or ``module`` changed since it was made). The stamp of the module's source is written by
    ``_stamp_session`` once the session is made, so a run that fails before (its baseline,
    say) leaves no stamp, and the next run makes the session anew."""
    stamp = work / "module.sha256"
    digest = source_sha256((ROOT / module).read_bytes())
    new = fresh or not stamp.exists() or stamp.read_text() != digest
    if new:
        shutil.rmtree(work, ignore_errors=True)
    _copy_project(work)  # over any earlier copy: the module is unmutated again, tests are new
    return new


def _stamp_session(work: Path, module: str) -> None:
    """Mark the session in ``work`` as made of the source of ``module`` in its copy, the one
    ``cosmic-ray init`` read (the project's may have been edited since the copy was made)."""
    (work / "module.sha256").write_text(source_sha256((work / module).read_bytes()))


def mutate(
    module: str,
    minutes: float | None = None,
    fresh: bool = False,
    recheck: bool = False,
    workers: int = 1,
) -> dict:
    """Run cosmic-ray over ``module`` (for at most ``minutes``, then the rest of its mutants
    wait for the next run) and write its results; returns the summary."""
    if module not in MODULE_TESTS:
        sys.exit(f"{module}: not in scope; see --list")
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    start = time.monotonic()
    deadline = None if minutes is None else start + 60.0 * minutes
    work = WORK / Path(module).with_suffix("").as_posix().replace("/", ".")
    new = _open_session(work, module, fresh)
    baseline = _baseline(work, module)
    # The baseline ran alone; with several workers the mutants share the machine.
    timeout = round(max(TIMEOUT_FLOOR, TIMEOUT_FACTOR * workers * baseline))
    print(f"{module}: baseline {baseline:.1f} s, timeout {timeout} s", flush=True)
    config = _write_config(work, module, timeout)
    if new:
        _cosmic(work, "cosmic-ray", "init", config.name, "session.sqlite")
        _cosmic(work, "cr-filter-operators", "session.sqlite", config.name)
        (work / "seconds").write_text("0")
        _stamp_session(work, module)
        if not fresh:
            print(f"{module}: {_resume_recorded(work, module)} results carried over", flush=True)
    _execute(work, config, module, deadline, recheck, workers)
    seconds = float((work / "seconds").read_text()) + time.monotonic() - start
    (work / "seconds").write_text(str(seconds))
    rows, pending = _mutants(work, module)
    digest = source_sha256((work / module).read_bytes())
    summary = _summary(module, rows, pending, seconds, load, digest)
    print(json.dumps(summary), "->", _write_results(summary, rows))
    return summary


def count_mutants(module: str) -> tuple[int, int]:
    """How many mutants cosmic-ray makes of ``module`` with the operators kept, and how many
    of them lie in annotations (``cosmic-ray init`` only parses; no test runs)."""
    with tempfile.TemporaryDirectory(prefix="suav-count-") as tmp:
        work = Path(tmp)
        (work / module).parent.mkdir(parents=True)
        shutil.copy2(ROOT / module, work / module)
        config = _write_config(work, module, TIMEOUT_FLOOR)
        _cosmic(work, "cosmic-ray", "init", config.name, "session.sqlite")
        _cosmic(work, "cr-filter-operators", "session.sqlite", config.name)
        rows, pending = _mutants(work, module)
    return len(rows) + pending, len(rows)  # nothing has run: every row is an equivalent


def yield_to_other_sessions() -> None:
    """Make a niced run nice under Linux's autogroup scheduling too.

    With ``kernel.sched_autogroup_enabled``, the scheduler shares the CPU between sessions
    first, and ``nice`` only ranks the processes within one: a run under ``nice -n 19``
    still takes half of a two-core machine from the other sessions. Started in a session of
    its own (``setsid -w``, which also waits for it), the run gives its session's group its
    own nice value, so that it only takes what the other sessions leave; otherwise it says
    how to start it. Elsewhere (no autogroups) it does nothing.
    """
    autogroup = Path("/proc/self/autogroup")
    enabled = Path("/proc/sys/kernel/sched_autogroup_enabled")
    if not autogroup.exists() or not enabled.exists() or enabled.read_text().strip() != "1":
        return
    niceness = os.nice(0)
    if niceness <= 0:
        return
    if os.getsid(0) != os.getpid():
        print(
            "note: under autogroup scheduling nice alone still takes a share of the CPU "
            "from other sessions; start the run with `setsid -w nice -n 19 ...`",
            file=sys.stderr,
        )
        return
    try:
        autogroup.write_text(str(niceness))
    except OSError as error:
        print(f"note: could not lower the session's priority ({error})", file=sys.stderr)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("module", nargs="?", help="e.g. suav_sitl/cost.py")
    parser.add_argument("--list", action="store_true", help="the modules in scope and tests")
    parser.add_argument("--minutes", type=float, help="stop after this long; run again to go on")
    parser.add_argument("--count", action="store_true", help="mutants and equivalents per module")
    parser.add_argument("--summary", action="store_true", help="the committed results' scores")
    parser.add_argument("--fresh", action="store_true", help="start the module's session anew")
    parser.add_argument("--recheck", action="store_true", help="run the survivors again")
    parser.add_argument("--workers", type=int, default=1, help="mutants run at once (cores)")
    parser.add_argument("--run-tests", metavar="MODULE", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.run_tests:
        sys.exit(run_tests(args.run_tests))
    if args.summary:
        print(standing_table(standing()))
        return
    if args.count:
        for module in [args.module] if args.module else MODULE_TESTS:
            print(module, *count_mutants(module))
        return
    if args.list or not args.module:
        for module in MODULE_TESTS:
            print(module, " ".join(test_args(module)))
        return
    yield_to_other_sessions()
    if args.workers < 1:
        sys.exit(f"--workers {args.workers}: must be at least 1")
    mutate(args.module, args.minutes, args.fresh, args.recheck, args.workers)


if __name__ == "__main__":
    main()
