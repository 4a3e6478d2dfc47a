"""Closed-loop guidance: the L1 law, the three modes, the closed-loop flight, the CLI."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from suav_sitl import dynamics, rifds
from suav_sitl.buildings import as_arrays, level_gammas_into, vertical_terms_into
from suav_sitl.cli import main
from suav_sitl.guidance import GUIDANCE_MODES, L1Gains, cross_track_errors, fly_guided, l1
from suav_sitl.plan import SAMPLE_FIELDS, Plan
from suav_sitl.scenario import parse_scenario
from suav_sitl.sitl import ground_flight
from suav_sitl.sitl.ground import GroundLink
from suav_sitl.sitl.testing import running_sitl
from suav_sitl.sitl.vehicle import Vehicle

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
from make_regression_fixture import FLOWN_FILE, PLAN_FILE  # noqa: E402

WINDY = '\n[wind]\nspeed = 5.0\nfrom = 270.0\nturbulence = "moderate"\n'
#: What ``track`` must hold the default plan to in WINDY (measured: 1.4 m; over four wind
#: directions and two turbulence seeds at most 5.3 m, tools/results/sweep_navl1.md).
TRACK_BOUND = 10.0  # [m]


@pytest.fixture(scope="module")
def plan() -> Plan:
    """The default scenario's plan of the regression fixture (still air)."""
    return Plan.load(PLAN_FILE)


@pytest.fixture(scope="module")
def windy(plan):
    return parse_scenario(plan.scenario_text + WINDY, "windy")


def _xy(samples) -> np.ndarray:
    return np.column_stack([samples["x"], samples["y"]])


# --- still air: every mode is the plan ------------------------------------------------------


@pytest.mark.parametrize("mode", GUIDANCE_MODES)
def test_in_still_air_every_mode_flies_the_plan_bit_for_bit(plan, mode):
    scenario = plan.scenario
    flown = fly_guided(scenario, plan, mode)
    if mode == "reactive":  # the planner's own rollout of the plan's flow field
        expected = rifds.reference_rollout(scenario, plan.params).samples
    else:  # the plan's banks flown
        expected = dynamics.fly_banks(scenario, plan.bank[:-1])
    for name in SAMPLE_FIELDS:
        np.testing.assert_array_equal(flown[name], expected[name], err_msg=name)
        # ... and the stored plan to 1e-12, as tests/test_regression.py has it.
        a, e = np.asarray(flown[name], float), np.asarray(plan.samples[name], float)
        np.testing.assert_allclose(a, e, rtol=1e-12, atol=1e-10, err_msg=name)


def test_the_lockstep_track_flight_is_the_regression_fixture(plan):
    expected = json.loads(FLOWN_FILE.read_text())
    with running_sitl(plan.scenario, speed=None) as sitl, GroundLink(sitl.port) as ground:
        ground.connect(timeout=5.0)
        result = ground_flight.fly(ground, plan, None, guidance="track")
    flown = result.samples()
    for name, values in expected.items():
        np.testing.assert_allclose(flown[name], values, rtol=1e-12, atol=1e-12, err_msg=name)
    # The roll commands travel as float32: the flight is the plan to 1e-5 m.
    assert result.cross_track_max < 1e-4 and result.guidance == "track"


# --- in moderate turbulence and a 5 m/s wind ------------------------------------------------


def test_track_holds_the_path_where_open_loop_drifts_off(plan, windy):
    path = _xy(plan.samples)
    track = cross_track_errors(path, _xy(fly_guided(windy, plan, "track")))
    drift = cross_track_errors(path, _xy(fly_guided(windy, plan, "open-loop")))
    assert track.max() < TRACK_BOUND
    assert drift.max() > 5 * TRACK_BOUND


def test_reactive_arrives_without_entering_a_building(plan, windy):
    flown = fly_guided(windy, plan, "reactive")
    goal = windy.flight.goal
    end = math.hypot(flown["x"][-1] - goal[0], flown["y"][-1] - goal[1])
    assert end < windy.flight.arrival_radius
    geometry = as_arrays(windy.buildings).geometry
    vertical, gammas = np.empty(len(windy.buildings)), np.empty(len(windy.buildings))
    vertical_terms_into(windy.flight.height, geometry, vertical)
    lowest = min(
        level_gammas_into(x, y, vertical, geometry, gammas)
        for x, y in zip(flown["x"], flown["y"], strict=True)
    )
    assert lowest > 1.0  # Gamma > 1: outside every building (eq. 1)


def test_a_windy_flight_may_take_more_or_fewer_steps_and_ends_by_the_cap(plan, windy):
    flown = fly_guided(windy, plan, "track")
    assert len(flown["t"]) != len(plan.t)
    assert len(flown["t"]) - 1 <= 2 * (len(plan.t) - 1)
    assert flown["bank"][-1] == 0.0
    assert np.max(np.abs(flown["bank"])) <= windy.aircraft.max_bank


# --- cross-track error and the L1 law -------------------------------------------------------


def test_cross_track_errors_against_brute_force():
    rng = np.random.default_rng(5)
    planned = np.cumsum(rng.normal(size=(12, 2)) * 10.0, axis=0)
    flown = rng.uniform(-40, 40, size=(50, 2)) + planned.mean(axis=0)
    flown[:3] = planned[[0, 5, 11]]  # on vertices: zero
    expected = []
    for p in flown:
        best = math.inf
        for a, b in zip(planned[:-1], planned[1:], strict=True):
            ab = b - a
            s = min(max(float(np.dot(p - a, ab) / np.dot(ab, ab)), 0.0), 1.0)
            best = min(best, math.dist(p, a + s * ab))
        expected.append(best)
    np.testing.assert_allclose(cross_track_errors(planned, flown), expected, rtol=0, atol=1e-9)
    assert np.all(cross_track_errors(planned, flown)[:3] == 0.0)


@pytest.mark.parametrize("offset", [-3.0, 2.0, 40.0])
def test_l1_on_a_straight_line_closes_the_offset_by_the_law(offset):
    """The line runs north through the origin; the aircraft flies north at y = offset."""
    gains, speed = L1Gains(6.0, 0.75), 20.0
    accel = l1.line_acceleration(0.0, offset, speed, 0.0, (-100.0, 0.0), (100.0, 0.0), gains)
    distance = 0.75 * 6.0 * speed / math.pi  # L1 = zeta T V / pi
    eta_1 = math.asin(min(max(-offset / distance, -math.sqrt(0.5)), math.sqrt(0.5)))
    assert accel == pytest.approx(4 * 0.75**2 * speed**2 / distance * math.sin(eta_1), rel=1e-12)
    # East of the line (offset > 0) it must turn left (negative), west of it right.
    assert math.copysign(1.0, accel) == -math.copysign(1.0, offset)
    assert abs(l1.bank_for_acceleration(accel)) < math.pi / 2


def test_l1_turns_toward_a_point_and_is_zero_on_course():
    gains = L1Gains()
    assert l1.point_acceleration(0, 0, 20.0, 0.0, 0.0, 50.0, gains) > 0  # east: right
    assert l1.point_acceleration(0, 0, 20.0, 0.0, 0.0, -50.0, gains) < 0
    assert l1.point_acceleration(0, 0, 20.0, 0.0, 50.0, 0.0, gains) == 0.0
    assert l1.track_acceleration(0.0, 0.0, 20.0, 0.0, 1.0, 0.0, gains) == 0.0


def test_the_vehicle_has_the_l1_parameters(plan):
    params = Vehicle(plan.scenario).params
    assert params["NAVL1_PERIOD"] == l1.DEFAULT_PERIOD
    assert params["NAVL1_DAMPING"] == l1.DEFAULT_DAMPING
    assert params.set("NAVL1_PERIOD", 8.0) and not params.set("NAVL1_DAMPING", 2.0)


# --- the command line -----------------------------------------------------------------------


def test_plan_and_fly_with_track_in_a_windy_scenario_file(plan, tmp_path, capsys):
    scenario_file = tmp_path / "windy.toml"
    scenario_file.write_text(plan.scenario_text + WINDY, encoding="utf-8")
    args = ["plan-and-fly", "--scenario", str(scenario_file), "--guidance", "track"]
    assert main([*args, "--pop", "6", "--iters", "2", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    wind = next(line for line in out.splitlines() if line.startswith("wind: "))
    assert wind.startswith("wind: planned in 5 m/s from 270 deg, moderate turbulence (seed 0); ")
    assert "deg on average, turbulence RMS u/v/w " in wind and wind.endswith("; guidance track")
    line = next(line for line in out.splitlines() if line.startswith("cross-track error"))
    largest, rms = float(line.split()[3]), float(line.split()[-1])
    assert 0.0 < rms <= largest < TRACK_BOUND


def test_an_unknown_guidance_is_a_usage_error(capsys):
    assert main(["plan-and-fly", "--guidance", "autopilot"]) == 2
    assert "--guidance" in capsys.readouterr().err
