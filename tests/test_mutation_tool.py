"""tools/mutation.py going on from its committed results: a new session takes the recorded
outcomes of the mutants of the same source, and none of a changed one."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))

import mutation  # noqa: E402

TINY = "def f(a, b):\n    return a + b < 3\n"


def _row(operator: str, occurrence: int, line: int, outcome: str) -> dict:
    diff = f"--- a\n+++ b\n@@ {operator} {occurrence}\n"
    return {
        "operator": operator,
        "occurrence": occurrence,
        "line": line,
        "definition": "f",
        "outcome": outcome,
        "diff": diff,
    }


def test_recorded_rows_match_the_sessions_mutants_by_operator_and_occurrence() -> None:
    mutants = [
        ("j1", "core/ReplaceBinaryOperator_Add_Sub", 0, 2),
        ("j2", "core/ReplaceComparisonOperator_Lt_LtE", 0, 2),
        ("j3", "core/ReplaceComparisonOperator_Lt_LtE", 1, 5),
        ("j4", "core/NumberReplacer", 0, 2),
    ]
    rows = [
        _row("ReplaceBinaryOperator_Add_Sub", 0, 2, "killed"),
        _row("ReplaceComparisonOperator_Lt_LtE", 1, 5, "survived"),
        _row("ReplaceComparisonOperator_Lt_GtE", 0, 2, "killed"),  # not in the session
        _row("NumberReplacer", 0, 2, mutation.EQUIVALENT_ANNOTATION),
    ]
    found = mutation.match_recorded(rows, mutants)
    assert found == {"j1": rows[0], "j3": rows[1]}  # j2 never ran, j4 is marked by the run


def test_a_recorded_mutant_on_another_line_matches_nothing() -> None:
    mutants = [("j1", "core/ReplaceBinaryOperator_Add_Sub", 0, 2), ("j2", "core/X", 0, 7)]
    rows = [_row("ReplaceBinaryOperator_Add_Sub", 0, 2, "killed"), _row("X", 0, 8, "killed")]
    assert mutation.match_recorded(rows, mutants) == {}
    assert mutation.match_recorded(rows[:1], mutants) == {"j1": rows[0]}


def _git(repo: Path, *args: str) -> str:
    run = subprocess.run(
        ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t", *args],
        capture_output=True,
        text=True,
        check=True,
    )
    return run.stdout


def test_results_without_a_digest_are_of_the_source_at_the_commit_that_wrote_them(
    tmp_path: Path,
) -> None:
    module, json_path = "pkg/m.py", tmp_path / "results" / "m.json"
    (tmp_path / "pkg").mkdir()
    json_path.parent.mkdir()
    _git(tmp_path, "init", "-q")
    assert mutation.recorded_sha256({}, json_path, module, tmp_path) is None  # not committed

    (tmp_path / module).write_text("x = 1\n")
    json_path.write_text("{}")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "commit", "-q", "-m", "run")
    (tmp_path / module).write_text("x = 2\n")
    _git(tmp_path, "commit", "-q", "-am", "edit")
    first = mutation.source_sha256(b"x = 1\n")
    assert mutation.recorded_sha256({}, json_path, module, tmp_path) == first

    json_path.write_text('{"killed": 1}')
    _git(tmp_path, "commit", "-q", "-am", "run again")
    second = mutation.source_sha256(b"x = 2\n")
    assert mutation.recorded_sha256({}, json_path, module, tmp_path) == second
    recorded = {"source_sha256": "ab" * 32}
    assert mutation.recorded_sha256(recorded, json_path, module, tmp_path) == "ab" * 32
    assert mutation.recorded_sha256({}, json_path, "pkg/gone.py", tmp_path) is None


@pytest.mark.parametrize("outcome", ["killed", "survived", "incompetent", "timeout", "exception"])
def test_a_recorded_outcome_reads_back_the_same(outcome: str) -> None:
    pytest.importorskip("cosmic_ray")
    result = mutation._work_result(_row("X", 0, 1, outcome))
    dumped = {
        "worker_outcome": result.worker_outcome.value,
        "test_outcome": result.test_outcome and result.test_outcome.value,
        "output": result.output,
    }
    assert mutation.outcome_of(dumped) == outcome
    assert result.diff == _row("X", 0, 1, outcome)["diff"]


def _new_session(work: Path, module: str) -> None:
    config = mutation._write_config(work, module, mutation.TIMEOUT_FLOOR)
    mutation._cosmic(work, "cosmic-ray", "init", config.name, "session.sqlite")
    mutation._cosmic(work, "cr-filter-operators", "session.sqlite", config.name)
    (work / "seconds").write_text("0")


def test_a_new_session_of_the_same_source_takes_the_recorded_outcomes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("cosmic_ray")
    module, work = "pkg/tiny.py", tmp_path / "work"
    (work / "pkg").mkdir(parents=True)
    (work / module).write_text(TINY)
    monkeypatch.setattr(mutation, "RESULTS", tmp_path / "results")
    _new_session(work, module)
    made, pending = mutation._mutants(work, module)
    assert made == [] and pending > 3

    dump = mutation._cosmic(work, "cosmic-ray", "dump", "session.sqlite").splitlines()
    jobs = [json.loads(line) for line in dump]
    specs = [item["mutations"][0] for item, result in jobs if result is None][:3]  # pending
    rows = [
        _row(s["operator_name"].removeprefix("core/"), s["occurrence"], s["start_pos"][0], o)
        for s, o in zip(specs, ["killed", "survived", "timeout"], strict=True)
    ]
    summary = {"source_sha256": mutation.source_sha256(TINY.encode()), "seconds": 42}
    mutation.RESULTS.mkdir()
    (mutation.RESULTS / "pkg.tiny.json").write_text(json.dumps({**summary, "mutants_run": rows}))

    assert mutation._resume_recorded(work, module) == 3
    run, left = mutation._mutants(work, module)
    key = lambda r: (r["operator"], r["occurrence"])  # noqa: E731
    assert sorted(run, key=key) == sorted(rows, key=key)
    assert left == pending - 3
    assert (work / "seconds").read_text() == "42"

    changed = tmp_path / "changed"
    (changed / "pkg").mkdir(parents=True)
    (changed / module).write_text(TINY.replace("3", "4"))
    _new_session(changed, module)
    assert mutation._resume_recorded(changed, module) == 0
    assert mutation._mutants(changed, module) == ([], pending)


def test_a_session_is_made_anew_until_one_was_made_of_the_present_source(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    module, work = "pkg/tiny.py", tmp_path / "work"
    (tmp_path / "pkg").mkdir()
    (tmp_path / module).write_text(TINY)
    monkeypatch.setattr(mutation, "ROOT", tmp_path)

    def copy_project(work: Path) -> None:
        (work / "pkg").mkdir(parents=True, exist_ok=True)
        shutil.copy2(tmp_path / module, work / module)

    monkeypatch.setattr(mutation, "_copy_project", copy_project)

    assert mutation._open_session(work, module, fresh=False)
    (work / "session.sqlite").write_bytes(b"")  # a run whose baseline failed left this
    assert mutation._open_session(work, module, fresh=False)
    assert not (work / "session.sqlite").exists()

    mutation._stamp_session(work, module)
    assert not mutation._open_session(work, module, fresh=False)
    assert mutation._open_session(work, module, fresh=True)
    mutation._stamp_session(work, module)
    (tmp_path / module).write_text(TINY.replace("3", "4"))
    assert mutation._open_session(work, module, fresh=False)

    # Edited after the copy was made (during its baseline): the stamp is the copy's source.
    (tmp_path / module).write_text(TINY.replace("3", "5"))
    mutation._stamp_session(work, module)
    assert mutation._open_session(work, module, fresh=False)


def _tiny_session(work: Path) -> Path:
    """A session of TINY whose test command checks three values of ``f``."""
    import toml

    (work / "pkg").mkdir(parents=True)
    (work / "pkg" / "tiny.py").write_text(TINY)
    check = "from pkg.tiny import f; raise SystemExit((f(1, 1), f(1, 2), f(0, 2)) != (1, 0, 1))"
    config = {
        "cosmic-ray": {
            "module-path": "pkg/tiny.py",
            "timeout": 30,
            "excluded-modules": [],
            "test-command": f"{sys.executable} -c '{check}'",
            "distributor": {"name": "local"},
        }
    }
    (work / "mutation.toml").write_text(toml.dumps(config))
    mutation._cosmic(work, "cosmic-ray", "init", "mutation.toml", "session.sqlite")
    return work / "mutation.toml"


def test_mutants_run_on_two_workers_end_as_on_one(tmp_path: Path) -> None:
    pytest.importorskip("cosmic_ray")
    module = "pkg/tiny.py"
    outcomes = []
    for workers in (1, 2):
        work = tmp_path / f"on{workers}"
        mutation._execute(work, _tiny_session(work), module, None, False, workers)
        rows, pending = mutation._mutants(work, module)
        assert pending == 0 and (work / module).read_text() == TINY
        outcomes.append(sorted((r["operator"], r["occurrence"], r["outcome"]) for r in rows))
    assert outcomes[0] == outcomes[1]
    assert {"killed", "survived"} <= {outcome for *_, outcome in outcomes[0]}
    for copy in (tmp_path / "on2.worker0", tmp_path / "on2.worker1"):
        assert (copy / module).read_text() == TINY


def _collected(args: list[str]) -> set[str]:
    """The test ids pytest selects with ``args`` (collection only)."""
    command = [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider"]
    done = subprocess.run(
        command + args, cwd=mutation.ROOT, capture_output=True, text=True, check=False
    )
    return {line for line in done.stdout.splitlines() if "::" in line}


def test_a_module_s_mutants_run_every_test_of_its_kill_file() -> None:
    """A selection option among a module's tests (a ``-k``, a ``--deselect``) must not drop
    a test written to kill its mutants: one whose name held "killed" once went unrun. (The
    sweep modules are the ones with such options.)"""
    modules = sorted(m for m in mutation.MODULE_TESTS if "/sweep/" in m)
    kill_files = [mutation.test_args(m)[0] for m in modules]
    assert all(f.startswith("tests/test_mutation_kills_") for f in kill_files)
    selected = _collected(kill_files + mutation.MODULE_TESTS[modules[0]])
    assert all(mutation.MODULE_TESTS[m] == mutation.MODULE_TESTS[modules[0]] for m in modules)
    for kills in kill_files:
        written = _collected([kills])
        assert written and written <= selected, kills


DIFF = """--- mutation diff ---
--- a/m.py
+++ b/m.py
@@ -3,3 +3,3 @@
 def f(xs):
-    return xs[0] + 1
+    return xs[ -1] + 1
"""


def test_a_mutant_s_change_is_its_removed_and_added_source_without_whitespace() -> None:
    assert mutation.changed_source(DIFF) == ("returnxs[0]+1", "returnxs[-1]+1")


def _entries(tmp_path: Path, text: str) -> list[dict]:
    path = tmp_path / "equivalents.toml"
    path.write_text(text)
    return mutation.load_equivalents(path).get("m.py", [])


def test_a_listed_survivor_counts_as_equivalent_and_an_unlisted_one_does_not(
    tmp_path: Path,
) -> None:
    entries = _entries(
        tmp_path,
        '[[equivalent]]\nmodule = "m.py"\nremoved = "return xs[0] + 1"\n'
        'added = "return xs[-1] + 1"\nwhy = "xs has one element"\n',
    )
    other = DIFF.replace("xs[ -1]", "xs[1]")
    rows = [
        {**_row("A", 0, 4, "killed"), "diff": ""},
        {**_row("B", 0, 4, "timeout"), "diff": ""},
        {**_row("C", 0, 4, "survived"), "diff": DIFF},
        {**_row("D", 0, 4, "survived"), "diff": other},
        {**_row("E", 0, 2, mutation.EQUIVALENT_ANNOTATION), "diff": ""},
    ]
    assert mutation.equivalent_reason(rows[2], entries) == "xs has one element"
    assert mutation.equivalent_reason(rows[3], entries) is None
    on_line = [{**entries[0], "line": 5}]  # a common change, named on its line only
    assert mutation.equivalent_reason(rows[2], on_line) is None
    assert mutation.equivalent_reason({**rows[2], "line": 5}, on_line) == "xs has one element"
    results = {"module": "m.py", "mutants": 6, "pending": 1, "mutants_run": rows}
    standing = mutation.module_standing(results, entries)
    assert standing["run"] == 4 and standing["killed"] == 2 and standing["survived"] == 2
    assert standing["listed"] == 1 and standing["annotation"] == 1 and standing["other"] == 0
    assert standing["unexplained"] == [(4, "D")]
    assert standing["score"] == pytest.approx(50.0)
    assert standing["score_non_equivalent"] == pytest.approx(200.0 / 3.0)


def test_every_listed_equivalent_is_a_survivor_of_the_committed_results() -> None:
    """A listed mutant that no committed run let survive is a claim nothing holds up: a test
    kills it (then it was not equivalent), or its source is gone."""
    survivors: dict[str, list[dict]] = {}
    for path in mutation.RESULTS.glob("*.json"):
        results = json.loads(path.read_text())
        rows = [row for row in results["mutants_run"] if row["outcome"] == "survived"]
        survivors[results["module"]] = rows
    for module, entries in mutation.load_equivalents().items():
        assert module in mutation.MODULE_TESTS, module
        for entry in entries:
            assert entry["why"].strip(), entry
            rows = survivors.get(module, [])
            assert any(mutation.equivalent_reason(row, [entry]) for row in rows), entry


def test_the_summary_marks_changed_and_missing_sources_and_modules_without_results(
    tmp_path: Path,
) -> None:
    results = tmp_path / "results"
    results.mkdir()
    source = (mutation.ROOT / "suav_sitl/optim/de.py").read_bytes()
    rows = [{**_row("A", 0, 4, "killed"), "diff": ""}]
    rows.append({**_row("B", 0, 5, "survived"), "diff": DIFF})
    for stem, module, digest in [
        ("optim.de", "suav_sitl/optim/de.py", mutation.source_sha256(source)),
        ("optim.pso", "suav_sitl/optim/pso.py", "0" * 64),
        ("gone", "suav_sitl/gone.py", "0" * 64),
    ]:
        record = {"module": module, "mutants": 2, "pending": 0, "source_sha256": digest}
        (results / f"{stem}.json").write_text(json.dumps({**record, "mutants_run": rows}))
    equivalents = tmp_path / "equivalents.toml"
    equivalents.write_text("equivalent = []\n")
    *modules, total = mutation.standing(results, equivalents)
    assert [(r["module"], r["source"]) for r in modules] == [
        ("suav_sitl/optim/de.py", "current"),
        ("suav_sitl/optim/pso.py", "changed since"),
        ("suav_sitl/gone.py", "missing"),  # not in scope: after those that are
    ]
    assert total["run"] == 6 and total["killed"] == 3 and len(total["unexplained"]) == 3
    assert total["source"] == "some changed since"
    assert "suav_sitl/optim/de.py" not in total["no_results"]
    assert set(total["no_results"]) == set(mutation.MODULE_TESTS) - {
        "suav_sitl/optim/de.py",
        "suav_sitl/optim/pso.py",
    }
    table = mutation.standing_table([*modules, total])
    assert "| optim/pso.py (changed since) | 2 | 0 | 2 | 1 | 1 | 0 | 1 | 0 | 50.0 % |" in table
    assert "- no results yet: suav_sitl/cost.py" in table
