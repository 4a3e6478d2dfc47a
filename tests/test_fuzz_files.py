"""Every reader of a user's file against seeded mutations of a good one (see fuzz_cases).

Each mutation must end in exit status 2 with one line and no output left behind, or in a
correct result; never a traceback. A few dozen mutations per kind, a few seconds each;
``tools/fuzz.py`` runs thousands.
"""

from __future__ import annotations

import pytest
from fuzz_cases import (
    BASE_SPEC,
    FIXTURE_PLAN,
    check_mcap,
    check_plan,
    check_scenario,
    check_spec,
    fuzz,
    fuzz_cells,
    make_logs,
    make_sweep,
    mcap_mutator,
    mutate_json,
    mutate_toml,
    read_originals,
)

from suav_sitl.scenario import default_scenario_text


def _assert_clean(tally) -> None:
    assert not tally.failures, "\n".join(tally.failures[:10])
    assert tally.refused > 0, f"no {tally.kind} mutation was refused: the mutations are too mild"


def test_plan_json_mutations(tmp_path):
    text = FIXTURE_PLAN.read_text()
    _assert_clean(fuzz("plan", 40, 1, lambda rng: mutate_json(rng, text), check_plan, tmp_path))


def test_scenario_toml_mutations(tmp_path):
    text = default_scenario_text()
    tally = fuzz("scenario", 60, 2, lambda rng: mutate_toml(rng, text), check_scenario, tmp_path)
    _assert_clean(tally)


def test_sweep_spec_mutations(tmp_path):
    tally = fuzz("spec", 60, 3, lambda rng: mutate_toml(rng, BASE_SPEC), check_spec, tmp_path)
    _assert_clean(tally)


def test_sweep_cell_mutations(tmp_path):
    base = make_sweep(tmp_path / "base")
    _assert_clean(fuzz_cells(20, 4, base, tmp_path))


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    return make_logs(tmp_path_factory.mktemp("logs"))


@pytest.fixture(scope="module")
def originals(logs, tmp_path_factory):
    return read_originals(logs, tmp_path_factory.mktemp("originals"))


def test_mcap_mutations(logs, originals, tmp_path):
    check = lambda p: check_mcap(p, originals)  # noqa: E731
    _assert_clean(fuzz("mcap", 30, 5, mcap_mutator(logs), check, tmp_path))


def test_mcap_mutations_through_the_viewer(logs, originals, tmp_path):
    check = lambda p: check_mcap(p, originals, ("view",))  # noqa: E731
    tally = fuzz("mcap", 4, 6, mcap_mutator(logs), check, tmp_path / "v")
    assert not tally.failures, "\n".join(tally.failures)


# -- the findings of the hostile-user probe, one by one -----------------------------------------


def _nested(depth: int) -> list:
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


def _plan_with(change) -> str:
    import json

    data = json.loads(FIXTURE_PLAN.read_text())
    change(data)
    return json.dumps(data)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["samples"].update(bank=d["samples"]["bank"][:10]), "samples.bank: must be"),
        (lambda d: d["samples"].update(t=[float("nan")] * 597), r"samples.t\[0\]: must be finite"),
        (lambda d: d.update(feasible="no"), "feasible: must be true or false"),
        (lambda d: d.update(pop_size=-1), "pop_size: must be at least 0"),
        (lambda d: d.update(scenario=42), "scenario: must be a string"),
        (lambda d: d["samples"]["x"].__setitem__(3, float("inf")), r"samples.x\[3\]"),
        (lambda d: d["samples"]["bank"].__setitem__(3, float("nan")), r"samples.bank\[3\]"),
        (lambda d: d.update(extra={"a": _nested(40)}), "nested more than 32 deep"),
    ],
)
def test_a_bad_plan_file_is_refused_naming_the_field(change, message):
    from suav_sitl.errors import UserError
    from suav_sitl.plan import Plan

    with pytest.raises(UserError, match=message):
        Plan.from_text(_plan_with(change), "plan.json")


def test_a_plan_nested_past_the_recursion_limit_is_one_line():
    from suav_sitl.errors import UserError
    from suav_sitl.plan import Plan

    text = FIXTURE_PLAN.read_text().rstrip()[:-1] + ', "x": ' + "[" * 100_000 + "]" * 100_000 + "}"
    with pytest.raises(UserError, match="nested more than"):
        Plan.from_text(text, "plan.json")


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("flight.dt", 1e-9, "flight.dt: must be at least"),
        ("flight.goal", [1e12, 0.0], r"flight.goal\[0\]: must lie in"),
        ("aircraft.speed", 1e300, "aircraft.speed: must be at most 340"),
        ("planner.pop_size", 10**9, "planner.pop_size: must be at most"),
        ("flight.step_cap_factor", 1e6, "step_cap_factor: must be at most"),
    ],
)
def test_scenario_fields_have_upper_bounds(path, value, message):
    from suav_sitl.scenario import ScenarioError, default_scenario, with_overrides

    with pytest.raises(ScenarioError, match=message):
        with_overrides(default_scenario(), {path: value})


def test_a_plan_too_big_for_memory_is_refused_before_allocating():
    from suav_sitl.scenario import ScenarioError, default_scenario, with_overrides

    overrides = {"flight.goal": [9e5, 9e5], "flight.dt": 0.01}
    with pytest.raises(ScenarioError, match="steps of 0.01 s"):
        with_overrides(default_scenario(), overrides)


def test_a_scenario_nested_past_the_recursion_limit_is_one_line():
    from suav_sitl.scenario import ScenarioError, parse_scenario

    with pytest.raises(ScenarioError, match="nested more than"):
        parse_scenario("x = " + "[" * 100_000 + "]" * 100_000 + "\n" + default_scenario_text())


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[vary]\naircraft.speed = {start = -1.7e308, stop = 1.7e308, num = 3}", "overflows"),
        ("[vary]\naircraft.speed = {start = 0, stop = 1, step = 1e-300}", "more than"),
        ("seeds = " + "[" * 200 + "]" * 200, "nested more than"),
        ('name = "../../elsewhere"', "must be one folder name"),
        ("seeds = 100000\n[vary]\naircraft.speed = {start = 1, stop = 10, num = 100}", "cells"),
        (
            "[vary]\nsite.local_time = {start = 23:00:00, stop = 23:59:59.999999, num = 2}\n"
            "sky.albedo = {start = 0.1, stop = 0.2, num = 2}",
            None,
        ),
    ],
)
def test_sweep_spec_edges(text, message):
    import time

    from suav_sitl.sweep.spec import SpecError, parse_spec

    started = time.monotonic()
    if message is None:
        times = [v for a in parse_spec(text).axes for v in a.values if hasattr(v, "hour")]
        assert max(times).hour == 23
        return
    with pytest.raises(SpecError, match=message):
        parse_spec(text)
    assert time.monotonic() - started < 5.0  # the cell count comes before any quadratic check


def test_a_range_of_times_that_passes_midnight_is_refused():
    from suav_sitl.sweep.ranges import _time_of_seconds

    assert _time_of_seconds(86_399.9999996) is None


def test_a_cell_file_with_a_cost_of_abc_is_planned_again(tmp_path):
    import json

    from suav_sitl.sweep import ResultStore

    out = make_sweep(tmp_path / "s")
    cell = sorted((out / "cells").glob("*.json"))[0]
    record = json.loads(cell.read_text())
    record["row"]["cost"] = "abc"
    cell.write_text(json.dumps(record))
    assert cell.stem not in ResultStore(out).done_keys()
    assert len(ResultStore(out).table()) == 1


def test_a_sweep_name_cannot_lead_outside_the_results_folder(tmp_path):
    from suav_sitl.commands.sweep import default_folder
    from suav_sitl.errors import UserError

    assert default_folder("when", tmp_path) == tmp_path / "sweep-when"
    with pytest.raises(UserError, match="outside"):
        default_folder("x/../../../etc", tmp_path)


def test_a_log_whose_schema_renames_a_field_is_refused_before_any_output(logs, tmp_path):
    from fuzz_cases import run_cli, unguarded_mcap

    data = logs["raw"]
    spot = data.index(b"in_shadow")
    one_copy = data[:spot] + b"IN_SHADOW" + data[spot + 9 :]
    every_copy = data.replace(b"in_shadow", b"IN_SHADOW")
    for name, mutated, message in (
        ("one", one_copy, "defined twice, differently"),
        ("every", every_copy, "a field 'IN_SHADOW' that this version does not write"),
    ):
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(unguarded_mcap(mutated))
        out = tmp_path / f"{name}.rrd"
        for argv in (["log", "info", str(path)], ["view", str(path), "--save", str(out)]):
            rc, err, trace = run_cli(argv)
            assert not trace and rc == 2 and len(err.splitlines()) == 1
            assert message in err
        assert not out.exists()


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('name = "T1"', 'name = ""', r"buildings\[0\].name: must not be empty"),
        ("axes = [35.0, 35.0, 130.0]", "axes = [35.0, 1e-300, 130.0]", "must be at least 0.01"),
    ],
)
def test_degenerate_buildings_are_refused(old, new, message):
    from suav_sitl.scenario import ScenarioError, parse_scenario

    text = default_scenario_text()
    assert old in text
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(text.replace(old, new, 1))


# -- silent acceptances found by judging every accepted mutation (tools/fuzz.py) ----------------


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["samples"]["reflected"].__setitem__(3, float("inf")), "reflected\\[3\\]"),
        (lambda d: d["samples"]["energy"].__setitem__(3, -1e308), "energy_min: is 20.0, but"),
        (lambda d: d.update(flight_time=1.0), "flight_time: is 1.0, but the samples give 59.6"),
        (lambda d: d.update(shadow_time=float("nan")), "shadow_time: is nan"),
        (lambda d: d.update(version=2), "version: must be 1"),
    ],
)
def test_a_plan_file_that_contradicts_itself_is_refused(change, message):
    """A plan's samples must be finite, and its stated summaries agree with its samples."""
    from suav_sitl.errors import UserError
    from suav_sitl.plan import Plan

    with pytest.raises(UserError, match=message):
        Plan.from_text(_plan_with(change), "plan.json")


@pytest.mark.parametrize(
    ("column", "value"),
    [
        ("energy_total", float("nan")),
        ("package_version", True),
        ("method", 3),
        ("cost", float("nan")),
    ],
)
def test_a_cell_with_a_value_of_the_wrong_kind_is_planned_again(tmp_path, column, value):
    import json

    from suav_sitl.sweep import ResultStore

    out = make_sweep(tmp_path / "s")
    cell = sorted((out / "cells").glob("*.json"))[0]
    record = json.loads(cell.read_text())
    record["row"][column] = value
    cell.write_text(json.dumps(record))
    assert cell.stem not in ResultStore(out).done_keys()


def test_a_log_whose_metadata_was_changed_is_flagged_by_the_data_crc(logs, tmp_path):
    """Outside the chunks (which have their own CRC) a log's records are guarded by the data
    section's CRC: a changed byte there is read, but not called complete."""
    from fuzz_cases import run_cli

    from suav_sitl.record import read_log

    data = bytearray(logs["zstd"])
    spot = data.index(b"beijing-block")
    data[spot] ^= 0x20  # "Beijing-block": a valid but different scenario name
    path = tmp_path / "renamed.mcap"
    path.write_bytes(bytes(data))
    log = read_log(path)
    assert not log.complete and "fails its CRC" in log.problem
    assert log.metadata["scenario"]["name"] == "Beijing-block"  # what it holds, flagged
    rc, _, trace = run_cli(["log", "info", str(path)])
    assert rc == 0 and not trace


def test_the_judges_find_a_wrong_result_wrong(tmp_path, logs, monkeypatch):
    """Each judge fails a reader that returns something other than the file holds where no
    mutation was (so that 'accepted and correct' can fail)."""
    import dataclasses

    from fuzz_cases import (
        WRONG,
        judge_mcap,
        judge_plan,
        judge_scenario,
        judge_spec,
        read_originals,
    )

    from suav_sitl import scenario as scenario_module
    from suav_sitl.plan import Plan
    from suav_sitl.record.sample_flight import fly_and_record
    from suav_sitl.scenario import default_scenario_text, load_scenario
    from suav_sitl.sweep.spec import parse_spec

    text = FIXTURE_PLAN.read_text()
    plan = tmp_path / "plan.json"
    plan.write_text(text)
    assert judge_plan(plan, text) is None
    load = Plan.load
    with monkeypatch.context() as patch:
        patch.setattr(Plan, "load", lambda path: dataclasses.replace(load(path), method="pso"))
        assert judge_plan(plan, text).startswith(WRONG)  # method changed, untouched
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(default_scenario_text())
    assert judge_scenario(scenario, default_scenario_text()) is None

    def other_sky(path):
        loaded = load_scenario(path)
        return loaded.with_changes(sky=dataclasses.replace(loaded.sky, albedo=0.3))

    with monkeypatch.context() as patch:
        patch.setattr(scenario_module, "load_scenario", other_sky)
        assert judge_scenario(scenario, default_scenario_text()).startswith(WRONG)
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(BASE_SPEC)
    assert judge_spec(spec_file, parse_spec(BASE_SPEC)) is None
    changed = parse_spec(BASE_SPEC.replace('methods = ["iwoa", "pso"]', 'methods = ["pso"]'))
    assert judge_spec(spec_file, changed).startswith(WRONG)
    zstd, raw = read_originals(logs, tmp_path)
    assert judge_mcap(zstd.path, [zstd]) is None
    assert judge_mcap(zstd.path, [raw]) is None  # the same records, compressed or not
    fewer = tmp_path / "fewer.mcap"
    base = Plan.load(FIXTURE_PLAN)
    fly_and_record(fewer, base.scenario, base.samples["bank"][:-10], plan=base)
    assert judge_mcap(fewer, [zstd]).startswith(WRONG)


def test_a_log_with_a_position_beyond_the_limits_is_one_line(tmp_path):
    """A damaged log whose positions lie beyond any scenario's frame is refused before the
    checks (their path sampling overflowed on y = 9e156)."""
    from fuzz_cases import run_cli

    from suav_sitl import dynamics
    from suav_sitl.record import FlightRecorder
    from suav_sitl.scenario import default_scenario

    scenario = default_scenario()
    samples = dynamics.fly_banks(scenario, [0.1] * 20)
    samples["y"] = samples["y"].copy()
    samples["y"][5] = 9e156
    path = tmp_path / "far.mcap"
    with FlightRecorder(path, scenario) as recorder:
        recorder.record_samples(samples)
    for action in ("info", "check"):
        rc, err, trace = run_cli(["log", action, str(path)])
        assert not trace and rc == 2 and "step 5: y = 9e+156 m lies beyond" in err


@pytest.mark.parametrize("name", ["beam", "bank_limit", "sun_azimuth", "turbulence_w"])
def test_a_log_with_a_number_that_is_not_finite_is_one_line(tmp_path, name):
    """A NaN compares false with every bound: the checks would take it for a value within
    them (a NaN bank limit leaves the bank unclamped; a NaN sun finds no shadow). The reader
    refuses it, in any field, as it refuses a position beyond the limits."""
    from fuzz_cases import run_cli

    from suav_sitl import dynamics
    from suav_sitl.flight_record import record_at
    from suav_sitl.record import FlightRecorder
    from suav_sitl.scenario import default_scenario

    scenario = default_scenario()
    samples = dynamics.fly_banks(scenario, [0.1] * 20)
    limits = [scenario.aircraft.max_bank] * len(samples["t"])
    if name == "bank_limit":
        limits[5] = float("nan")
    else:
        samples[name] = samples[name].copy()
        samples[name][5] = float("nan")
    path = tmp_path / "nan.mcap"
    with FlightRecorder(path, scenario) as recorder:
        for k, limit in enumerate(limits):
            recorder.record_step(record_at(samples, k), 0.1, bank_limit=limit)
    rc, err, trace = run_cli(["log", "check", str(path)])
    assert not trace and rc == 2
    assert f"step 5: {name} = nan is not a finite number (a damaged log)" in err
