"""The planner, the cost of eqs. 43-47, the Plan file and the ``plan`` command."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from suav_sitl import rifds
from suav_sitl.cli import main
from suav_sitl.cost import ENERGY_PENALTY, PATH_PENALTY, objective_weights, path_cost
from suav_sitl.plan import SAMPLE_FIELDS, Plan
from suav_sitl.planner import decision_bounds, decision_buildings, full_reaction, plan
from suav_sitl.scenario import Building, default_scenario

SMALL = {"pop_size": 16, "max_iter": 8}


@pytest.fixture(scope="module")
def small_plan(scenario):
    return plan(scenario, method="iwoa", seed=3, **SMALL)


def batch_of(outcome, n_steps, e_final, e_min, distance=0.0, dt=0.1):
    """A BatchRollout of given outcomes; flight time = n_steps * dt [s]."""
    n = len(outcome)
    return rifds.BatchRollout(
        outcome=np.asarray(outcome),
        n_steps=np.asarray(n_steps),
        energy_final=np.asarray(e_final, dtype=float),
        energy_min=np.asarray(e_min, dtype=float),
        shadow_steps=np.zeros(n, dtype=int),
        goal_distance=np.full(n, distance, dtype=float),
        dt=dt,
    )


def test_cost_terms_follow_eqs_45_to_47():
    batch = batch_of(
        [rifds.ARRIVED, rifds.ARRIVED, rifds.COLLIDED, rifds.STEP_CAP],
        [500, 520, 100, 2000],
        [100.0, 50.0, 10.0, 10.0],
        [5.0, -3.0, 5.0, 5.0],
        distance=40.0,
    )
    cost = path_cost(batch, weight_energy=0.5, weight_time=2.0)
    assert cost.J[0] == pytest.approx(0.5 * -100.0 + 2.0 * 50.0)
    assert cost.J_l[1] == pytest.approx(52.0)
    assert np.isinf(cost.J[1]) and np.isinf(cost.J_e[1])
    assert np.isinf(cost.J_c[2]) and np.isinf(cost.J_c[3])
    assert list(cost.feasible) == [True, False, False, False]
    assert cost.reason(1) == "the stored energy drops below zero"
    assert "building" in cost.reason(2) and "step cap" in cost.reason(3)
    # The optimisers' ranking: feasible < energy-depleted < collided, all finite.
    assert np.all(np.isfinite(cost.penalty))
    assert cost.penalty[0] < cost.penalty[1] < cost.penalty[2]
    assert cost.penalty[1] == pytest.approx(ENERGY_PENALTY + 3.0)
    assert cost.penalty[2] == pytest.approx(PATH_PENALTY + 40.0)


def test_time_objective_ignores_the_energy(scenario):
    weights = objective_weights("time", scenario.planner)
    assert weights == (0.0, scenario.planner.weight_time)
    batch = batch_of([rifds.ARRIVED], [500], [-50.0], [-80.0])
    cost = path_cost(batch, *weights)
    assert cost.J[0] == pytest.approx(50.0 * scenario.planner.weight_time)
    assert not cost.feasible[0]  # still reported as running out of energy
    assert objective_weights("energy", scenario.planner) == (scenario.planner.weight_energy, 0.0)
    with pytest.raises(ValueError, match="unknown objective"):
        objective_weights("fastest", scenario.planner)


def test_plan_has_the_promised_fields(small_plan, scenario):
    p = small_plan
    n = len(p.t)
    for name in ("t", "x", "y", "z", "heading", "bank", "shadow", "p_in", "p_out", "energy"):
        assert getattr(p, name).shape == (n,)
    assert p.flight_time == pytest.approx(p.t[-1])
    assert p.energy_total == p.energy[-1] and p.energy_min == p.energy.min()
    assert p.params.shape == (len(scenario.buildings), 3)
    assert len(p.history) == SMALL["max_iter"] + 1
    assert np.all(np.diff(p.history) <= 0)  # best so far never worsens
    assert p.feasible and math.isfinite(p.cost)
    low, high = scenario.planner.rho_bounds
    assert np.all((p.params[:, 0] >= low) & (p.params[:, 0] <= high))


def test_plan_cost_is_the_plan_flown(small_plan, scenario):
    lam_e, lam_l = objective_weights("balanced", scenario.planner)
    assert small_plan.cost == pytest.approx(
        lam_e * -small_plan.energy_total + lam_l * small_plan.flight_time
    )
    assert small_plan.history[-1] == pytest.approx(small_plan.cost)


def test_same_seed_same_plan(small_plan, scenario):
    again = plan(scenario, method="iwoa", seed=3, **SMALL)
    np.testing.assert_array_equal(again.params, small_plan.params)
    np.testing.assert_array_equal(again.x, small_plan.x)
    other = plan(scenario, method="iwoa", seed=4, **SMALL)
    assert not np.array_equal(other.params, small_plan.params)


def test_plan_file_round_trip(small_plan, tmp_path):
    path = small_plan.save(tmp_path / "plan.json")
    data = json.loads(path.read_text())
    assert data["format"] == "suav-sitl.plan" and set(data["samples"]) == set(SAMPLE_FIELDS)
    loaded = Plan.load(path)
    for name in SAMPLE_FIELDS:
        np.testing.assert_array_equal(loaded.samples[name], small_plan.samples[name])
    np.testing.assert_array_equal(loaded.params, small_plan.params)
    assert loaded.cost == small_plan.cost and loaded.seed == small_plan.seed
    assert loaded.scenario.buildings == small_plan.scenario.buildings


def test_plan_without_buildings_is_the_straight_line(scenario):
    empty = scenario.with_changes(buildings=())
    p = plan(empty, **SMALL)
    np.testing.assert_allclose(p.x, p.y, atol=1e-9)
    assert p.feasible
    assert p.history.tolist() == [p.cost]  # the one path there is


def test_plan_command_writes_its_files(tmp_path, capsys):
    out = tmp_path / "run"
    status = main(["plan", "--pop", "12", "--iters", "4", "--seed", "1", "--out", str(out)])
    assert status == 0
    for name in ("plan.json", "top-view.png", "energy.png"):
        assert (out / name).stat().st_size > 1000
    printed = capsys.readouterr().out
    assert "flight time" in printed and "feasible      yes" in printed


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [("--method", "sgd", "unknown method"), ("--objective", "fastest", "unknown objective")],
)
def test_plan_command_rejects_unknown_choices(flag, value, message, capsys):
    assert main(["plan", flag, value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_infeasible_best_exits_1_with_the_reason(tmp_path, capsys, scenario):
    # A wall of towers across the whole field: every path must enter one.
    wall = tuple(
        Building(
            f"W{i}",
            "cylinder",
            (375.0, -1000.0 + 100.0 * i, 150.0),
            (60.0, 60.0, 150.0),
            (1.0, 1.0, 3.0),
        )
        for i in range(28)
    )
    text = scenario.text
    blocks = "".join(
        f'\n[[buildings]]\nname = "{b.name}"\nkind = "cylinder"\ncenter = {list(b.center)}\n'
        f"axes = {list(b.axes)}\n"
        for b in wall
    )
    head = text[: text.index("[[buildings]]")]
    planner = text[text.index("[planner]") :]
    path = tmp_path / "walled.toml"
    path.write_text(head + blocks + "\n" + planner)
    status = main(
        [
            "plan",
            "--scenario",
            str(path),
            "--pop",
            "8",
            "--iters",
            "2",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1
    assert len(err) == 1 and "no feasible path" in err[0]


def test_short_step_cap_makes_plans_infeasible_not_crash(scenario):
    tight = scenario.with_changes(flight=replace(scenario.flight, step_cap_factor=1.001))
    p = plan(tight, pop_size=8, max_iter=2)
    assert not p.feasible and "step cap" in p.infeasible_reason


def three_in_a_row(scenario, corridor: float):
    """Three towers: one across the straight line from start to goal, two far off it."""
    places = {"off-east": (100.0, 650.0), "across": (375.0, 375.0), "off-west": (650.0, 100.0)}
    towers = tuple(
        Building(name, "cuboid", (x, y, 100.0), (30.0, 30.0, 100.0), (3.0, 3.0, 3.0))
        for name, (x, y) in places.items()
    )
    planner = replace(scenario.planner, decision_corridor=corridor)
    return scenario.with_changes(buildings=towers, planner=planner)


def test_the_decision_corridor_picks_the_buildings_near_the_line():
    narrow = three_in_a_row(default_scenario(), 50.0)
    np.testing.assert_array_equal(decision_buildings(narrow), [1])
    assert len(decision_bounds(narrow)) == 3
    fixed = list(narrow.planner.fixed_reaction)
    np.testing.assert_array_equal(
        full_reaction(narrow, [[1.0, 2.0, 3.0]]), [[*fixed, 1.0, 2.0, 3.0, *fixed]]
    )
    # Wide enough to reach the others' bounding circles (388 m off the line, radius 42 m).
    wide = three_in_a_row(default_scenario(), 350.0)
    np.testing.assert_array_equal(decision_buildings(wide), [0, 1, 2])
    everyone = three_in_a_row(default_scenario(), math.inf)
    np.testing.assert_array_equal(decision_buildings(everyone), [0, 1, 2])
    vectors = np.arange(9.0)[None, :]
    np.testing.assert_array_equal(full_reaction(everyone, vectors), vectors)


def test_a_plan_keeps_the_fixed_reaction_outside_the_corridor():
    scenario = three_in_a_row(default_scenario(), 50.0)
    result = plan(scenario, method="pso", seed=2, pop_size=10, max_iter=3)
    fixed = np.asarray(scenario.planner.fixed_reaction)
    np.testing.assert_array_equal(result.params[0], fixed)
    np.testing.assert_array_equal(result.params[2], fixed)
    assert result.extra["decision_buildings"] == [1]
    lower, upper = np.array(decision_bounds(scenario)).T
    assert np.all((lower <= result.params[1]) & (result.params[1] <= upper))
