"""The sweep spec's edges that mutation testing found untested (tools/results/mutation.md):
the one-line errors for names, seeds and budgets of the wrong type or just out of range, a
cell's key as the hash of its identity (every field counts; a cell that only plans keeps the
key it had before flights existed), and the expansion of axes and guidance modes into
cells."""

from __future__ import annotations

import hashlib
import itertools
import json
from pathlib import Path

import pytest

from suav_sitl.scenario import default_scenario_text
from suav_sitl.sweep import SpecError, parse_spec

BUDGET = "[budget]\npop_size = 8\niterations = 3\n"
PLAN = Path(__file__).resolve().parent / "fixtures" / "default-seed1-plan.json"


def _error(text: str) -> str:
    """The one-line message of the SpecError that ``text`` raises (parse and expand)."""
    with pytest.raises(SpecError) as raised:
        parse_spec(text, "spec.toml").cells()
    message = str(raised.value)
    assert "\n" not in message and message.startswith("spec.toml: ")
    return message


def _identity_key(**identity) -> str:
    """A cell's key from its identity, as the key is defined: the first 20 hex digits (80 bits)
    of the sha256 of the identity's JSON with sorted keys. Twenty, not KEY_LENGTH: the folders
    of earlier sweeps hold cells named so, and a resume must find them."""
    digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()
    return digest[:20]


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


# ---------------------------------------------------------------------------- name


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("name = 5", "name: must be a non-empty string"),
        ("name = ['a']", "name: must be a non-empty string"),
        ('name = ""', "name: must be a non-empty string"),
    ],
)
def test_a_name_that_is_not_a_non_empty_string_gets_one_line(text, message):
    assert message in _error(text)


# ---------------------------------------------------------------------------- seeds


def test_seeds_are_the_non_negative_signed_64_bit_integers():
    largest = 2**63 - 1  # TOML's integers are signed 64-bit (Python's reader takes any)
    spec = parse_spec(f"seeds = [0, {largest}]")
    assert spec.seeds == (0, largest)
    assert [cell.task.seed for cell in spec.cells()] == [0, largest]
    for seed in (-1, 2**63):
        message = _error(f"seeds = [0, {seed}]")
        assert f"seeds[1]: must be a non-negative integer, got {seed}" in message


# ---------------------------------------------------------------------------- budget


@pytest.mark.parametrize("key", ["pop_size", "iterations"])
@pytest.mark.parametrize("value", ["20.0", '"20"', "true"])
def test_a_budget_that_is_not_an_integer_gets_one_line(key, value):
    message = _error(f"[budget]\n{key} = {value}")
    assert f"budget.{key}: must be an integer of at least" in message


# ---------------------------------------------------------------------------- cell keys


def test_a_cell_that_only_plans_keeps_the_key_it_had_before_flights_existed():
    (cell,) = parse_spec(BUDGET).cells()
    assert cell.key == _identity_key(
        scenario="@default",
        scenario_sha256=_sha256(default_scenario_text()),
        method="iwoa",
        objective="balanced",
        seed=0,
        pop_size=8,
        iterations=3,
    )


def test_a_budget_at_its_limit_is_accepted_and_one_more_is_not():
    from suav_sitl import limits

    top = f"[budget]\npop_size = {limits.MAX_POP_SIZE}\niterations = {limits.MAX_ITERATIONS}"
    spec = parse_spec(top)
    assert (spec.pop_size, spec.iterations) == (limits.MAX_POP_SIZE, limits.MAX_ITERATIONS)
    for key, most in (("pop_size", limits.MAX_POP_SIZE), ("iterations", limits.MAX_ITERATIONS)):
        message = _error(f"[budget]\n{key} = {most + 1}")
        assert f"budget.{key}: must be at most {most}, got {most + 1}" in message


# ---------------------------------------------------------------------------- axes


def test_only_a_sub_tables_own_fields_go_with_its_values_when_each_is_checked():
    # Each value is fine on its own; the first start and the first goal together are not. The
    # gust's values are checked with the other gust field only, so the spec parses and the
    # combination is named when the cells are made.
    spec = parse_spec(
        """
        [vary]
        flight.start = [[100.0, 100.0], [0.0, 0.0]]
        flight.goal = [[100.0, 100.0], [750.0, 750.0]]
        wind.gust = { amplitude = 2.0, length = 40.0 }
        """,
        "spec.toml",
    )
    with pytest.raises(SpecError) as raised:
        spec.cells()
    message = str(raised.value)
    assert message.startswith("spec.toml: with flight.start = [100.0, 100.0], ")
    assert "must differ from the start by more than the arrival radius" in message


def test_an_axis_names_its_section_and_its_field_in_the_section():
    from suav_sitl.sweep.spec import Axis

    gust = Axis("wind.gust.amplitude", (2.0,))
    assert (gust.section, gust.key) == ("wind", "gust.amplitude")
    tau = Axis("sky.tau_b", (0.3,))
    assert (tau.section, tau.key) == ("sky", "tau_b")


def test_cells_are_the_product_of_axes_methods_objectives_seeds_and_guidance_in_order():
    spec = parse_spec(
        """
        methods = ["pso", "woa"]
        objectives = ["time", "energy"]
        seeds = [4, 9]
        [budget]
        pop_size = 6
        iterations = 2
        [vary]
        sky.tau_b = [0.3, 0.6]
        aircraft.mass = [2.5, 3.0]
        [fly]
        guidance = ["open-loop", "track"]
        """
    )
    axes = [(0.3, 0.6), (2.5, 3.0), ("pso", "woa"), ("time", "energy"), (4, 9)]
    expected = list(itertools.product(*axes, ("open-loop", "track")))
    cells = spec.cells()
    assert spec.n_cells == len(cells) == len(expected) == 64
    fields = ("sky.tau_b", "aircraft.mass", "method", "objective", "seed", "guidance")
    assert [tuple(cell.inputs[f] for f in fields) for cell in cells] == expected
    assert [cell.index for cell in cells] == list(range(64))
    assert len({cell.key for cell in cells}) == 64
    inputs = ("scenario", "scenario_name", "site.local_time", "sky.tau_b", "aircraft.mass")
    columns = inputs + ("method", "objective", "seed", "pop_size", "iterations", "guidance")
    assert spec.input_columns == columns
    assert all(tuple(cell.inputs) == columns for cell in cells)
    assert all(cell.inputs["site.local_time"] == "12:00:00" for cell in cells)
    assert all((cell.task.pop_size, cell.task.iterations) == (6, 2) for cell in cells)


def test_a_departure_time_axis_is_the_time_column_and_a_planning_sweep_has_no_guidance():
    spec = parse_spec("[vary]\nsite.local_time = [07:00:00, 09:30:00]\nsky.albedo = 0.3")
    columns = ("scenario", "scenario_name", "site.local_time", "sky.albedo")
    assert spec.input_columns == columns + ("method", "objective", "seed", "pop_size", "iterations")
    cells = spec.cells()
    assert [cell.inputs["site.local_time"] for cell in cells] == ["07:00:00", "09:30:00"]
    assert all(tuple(cell.inputs) == spec.input_columns for cell in cells)
    assert all(cell.task.guidance == "" and cell.task.plan_text == "" for cell in cells)


def test_a_flying_cells_key_holds_its_guidance_and_its_plan():
    spec = parse_spec(BUDGET + '[fly]\nguidance = ["track", "reactive"]')
    cells = spec.cells()
    base = {
        "scenario": "@default",
        "scenario_sha256": _sha256(default_scenario_text()),
        "method": "iwoa",
        "objective": "balanced",
        "seed": 0,
        "pop_size": 8,
        "iterations": 3,
    }
    assert [cell.key for cell in cells] == [
        _identity_key(**base, guidance=mode, plan_sha256=_sha256(""))
        for mode in ("track", "reactive")
    ]
    assert [cell.task.guidance for cell in cells] == ["track", "reactive"]


def test_a_fixed_plans_cells_take_its_settings_and_its_text_is_in_their_keys(tmp_path):
    plan_text = PLAN.read_text()
    plan = json.loads(plan_text)
    (tmp_path / "plan.json").write_text(plan_text)
    spec = parse_spec(
        '[vary]\nsky.tau_b = [0.3, 0.5]\n[fly]\nplan = "plan.json"\n'
        'guidance = ["open-loop", "track"]',
        "spec.toml",
        tmp_path,
    )
    cells = spec.cells()
    assert spec.n_cells == len(cells) == 4
    settings = (plan["method"], plan["objective"], plan["seed"], plan["pop_size"], plan["max_iter"])
    for cell in cells:
        task = cell.task
        assert (task.method, task.objective, task.seed, task.pop_size, task.iterations) == settings
        assert task.plan_text == plan_text
    first = cells[0]
    assert first.key == _identity_key(
        scenario="@default",
        scenario_sha256=_sha256(first.task.scenario_text),
        method=plan["method"],
        objective=plan["objective"],
        seed=plan["seed"],
        pop_size=plan["pop_size"],
        iterations=plan["max_iter"],
        guidance="open-loop",
        plan_sha256=_sha256(plan_text),
    )
    assert [cell.task.guidance for cell in cells] == ["open-loop", "track"] * 2


# ---------------------------------------------------------------------------- values shown


def test_a_value_is_shown_whole_up_to_sixty_characters_and_cut_after():
    sixty = "a/" + "b" * 56  # its repr, with the quotes, is 60 characters
    assert f"got {sixty!r}" in _error(f'name = "{sixty}"')
    longer = sixty + "c"
    message = _error(f'name = "{longer}"')
    assert message.endswith(f"got {repr(longer)[:57]}...")


@pytest.mark.parametrize(
    ("text", "shown"),
    [
        ("site.local_time = [07:00:00, 07:00:00]", "value 07:00:00 is listed twice"),
        ("site.date = [2017-06-01, 2017-06-01]", "value 2017-06-01 is listed twice"),
    ],
)
def test_times_and_dates_are_shown_as_the_spec_writes_them(text, shown):
    assert shown in _error(f"[vary]\n{text}")


def test_table_values_are_json_text_and_dates_iso_text_in_the_table():
    spec = parse_spec("[vary]\nflight.goal = [[700.0, 750.0]]\nsite.date = 2017-06-01")
    (cell,) = spec.cells()
    assert cell.inputs["flight.goal"] == "[700.0, 750.0]"
    assert cell.inputs["site.date"] == "2017-06-01"


def test_a_bad_sub_table_value_is_named_and_not_its_sibling():
    # length is checked first, with the first amplitude; the second amplitude is the bad one
    message = _error("[vary]\nwind.gust = { length = [40.0], amplitude = [2.0, -1.0] }")
    assert "vary.wind.gust.amplitude[1] = -1.0: " in message
    assert "length[0]" not in message


# ---------------------------------------------------------------------------- limits


def test_as_many_seeds_as_an_axis_may_have_values_and_no_more():
    from suav_sitl.sweep.ranges import MAX_AXIS_VALUES

    most = MAX_AXIS_VALUES

    assert parse_spec(f"seeds = {most}").seeds == tuple(range(most))
    assert f"seeds: a number of seeds must lie in [1, {most}], got {most + 1}" in _error(
        f"seeds = {most + 1}"
    )
    listed = parse_spec(f"seeds = {list(range(most))}").seeds
    assert listed == tuple(range(most))
    too_many = _error(f"seeds = {list(range(most + 1))}")
    assert f"seeds: {most + 1} seeds is more than {most}" in too_many


def test_an_axis_may_have_as_many_values_as_allowed_and_no_more(monkeypatch):
    from suav_sitl.sweep import spec as spec_module

    monkeypatch.setattr(spec_module, "MAX_AXIS_VALUES", 3)
    assert parse_spec("[vary]\nsky.tau_b = [0.3, 0.4, 0.5]").axes[0].values == (0.3, 0.4, 0.5)
    message = _error("[vary]\nsky.tau_b = [0.3, 0.4, 0.5, 0.6]")
    assert "vary.sky.tau_b: 4 values is more than 3" in message


def test_a_million_cells_are_accepted_and_one_more_is_not():
    from suav_sitl.sweep.spec import MAX_CELLS

    assert MAX_CELLS == 1_000_000 == 100_000 * 10 and MAX_CELLS + 1 == 9901 * 101
    spec = parse_spec("seeds = 100000\n[vary]\nsky.tau_b = { start = 0.1, stop = 1.0, num = 10 }")
    assert spec.n_cells == MAX_CELLS
    message = _error("seeds = 9901\n[vary]\nsky.tau_b = { start = 0.1, stop = 1.1, num = 101 }")
    assert message == "spec.toml: vary: 1000001 cells is more than 1000000; split the sweep"


# ---------------------------------------------------------------------------- defaults, lists


def test_what_a_spec_leaves_out_takes_its_defaults():
    spec = parse_spec("", "when.toml")
    assert spec.name == "when"  # the file's stem
    assert spec.methods is None and spec.objectives == ("balanced",) and spec.seeds == (0,)
    assert (spec.pop_size, spec.iterations) == (None, None)
    assert spec.axes == () and spec.fly is None
    (cell,) = spec.cells()
    assert (cell.task.method, cell.task.objective, cell.task.seed) == ("iwoa", "balanced", 0)


def test_one_option_alone_stands_for_the_list():
    spec = parse_spec('methods = "pso"\nobjectives = "time"')
    assert (spec.methods, spec.objectives) == (("pso",), ("time",))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("methods = []", "methods: must be a non-empty list of: "),
        ("methods = 3", "methods: must be a non-empty list of: "),
        ("objectives = []", "objectives: must be a non-empty list of: "),
        ("seeds = true", "seeds: must be a number of seeds"),
        ("seeds = []", "seeds: must be a number of seeds"),
        ('seeds = "3"', "seeds: must be a number of seeds"),
        ("seeds = [0, true]", "seeds[1]: must be a non-negative integer, got True"),
        ("seeds = [0, 1.5]", "seeds[1]: must be a non-negative integer, got 1.5"),
        ("seeds = [0, 5, 7, 5]", "seeds[3]: seed 5 is listed twice"),
        ("[budget]\niterations = 0", "budget.iterations: must be an integer of at least 1, got 0"),
        ("[vary]\nplanner.pop_size = [10]", "vary.planner.pop_size: is set by the spec itself"),
        ("[vary]\nplanner.iterations = [10]", "vary.planner.iterations: is set by the spec itself"),
        ("[vary]\nsky = 5", "vary.sky: must be a table of field = values"),
        ("[vary]\naircraft.mass = [2, 3, 2.0]", "vary.aircraft.mass[2]: value 2.0 is listed twice"),
        (
            "[vary]\nflight.goal = [[700.0, 750.0], [700, 750]]",
            "vary.flight.goal[1]: value [700, 750] is listed twice",
        ),
        ("[vary]\nsky.tau_b = [{ a = 1 }, { a = 1 }]", "vary.sky.tau_b[1]: value {'a': 1} is"),
    ],
)
def test_bad_lists_get_one_line(text, message):
    assert message in _error(text)


def test_the_smallest_budget_and_seed_are_accepted():
    spec = parse_spec("seeds = [0]\n[budget]\npop_size = 5\niterations = 1")
    assert (spec.seeds, spec.pop_size, spec.iterations) == ((0,), 5, 1)
    assert parse_spec("seeds = 1").seeds == (0,)


def test_a_spec_and_its_axes_cannot_be_changed_once_read():
    import dataclasses

    spec = parse_spec("[vary]\nsky.tau_b = [0.3, 0.5]")
    (axis,) = spec.axes
    assert hash(axis) == hash(type(axis)("sky.tau_b", (0.3, 0.5)))
    with pytest.raises(dataclasses.FrozenInstanceError):
        axis.values = (0.7,)
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.seeds = (0, 1)
    cell = spec.cells()[0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        cell.task.seed = 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        cell.index = 5


def test_two_cells_of_the_same_plan_are_refused():
    # parse_spec refuses repeated values, so a spec with two equal cells can only be made by
    # hand; the expansion still refuses it rather than plan one cell twice
    import dataclasses

    from suav_sitl.sweep.spec import Axis

    spec = parse_spec("[vary]\nsky.tau_b = [0.3, 0.5]", "spec.toml")
    twice = dataclasses.replace(spec, axes=(Axis("sky.tau_b", (0.3, 0.5, 0.3)),))
    with pytest.raises(SpecError) as raised:
        twice.cells()
    message = str(raised.value)
    assert message.startswith("spec.toml: cells 0 and 2 are the same plan (scenario = '@default', ")
    assert message.endswith("); remove the duplicate scenario or value")
