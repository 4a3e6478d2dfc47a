"""Replay checks on logged flights: the committed example log, a fresh flight, and your own.

Run the checks on a log of your own with ``pytest tests/test_replay.py --log FILE.mcap``
(repeatable), or with ``suav-sitl log check FILE.mcap``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from suav_sitl.cli import main
from suav_sitl.flight_record import NAMES
from suav_sitl.record import FlightRecorder, read_log
from suav_sitl.record.replay_checks import (
    CHECKS,
    first_footprint_entered,
    path_samples,
    run_checks,
)
from suav_sitl.record.sample_flight import example_plan, fly_and_record
from suav_sitl.scenario import Footprint, default_scenario, default_scenario_text, parse_scenario

EXAMPLE_LOG = Path(__file__).resolve().parents[1] / "logs" / "default-flight.mcap"


def pytest_generate_tests(metafunc):
    if "user_log" in metafunc.fixturenames:
        paths = metafunc.config.getoption("--log")
        if not paths:
            skip = pytest.mark.skip(reason="no log of your own given (--log FILE.mcap)")
            metafunc.parametrize("user_log", [pytest.param(None, marks=skip)], ids=["none"])
        else:
            metafunc.parametrize("user_log", paths, ids=[Path(p).name for p in paths])


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """A flight planned now and flown step by step through the vehicle's dynamics."""
    scenario = default_scenario()
    plan = example_plan(scenario)
    path = tmp_path_factory.mktemp("replay") / "fresh.mcap"
    fly_and_record(path, scenario, plan.samples["bank"][:-1], plan=plan)
    return {"path": path, "plan": plan, "scenario": scenario, "log": read_log(path)}


@pytest.fixture(scope="module")
def lockstep(fresh, tmp_path_factory):
    """The same plan flown by ``plan-and-fly`` on the SITL over MAVLink, in lockstep."""
    folder = tmp_path_factory.mktemp("lockstep")
    plan_file = fresh["plan"].save(folder / "plan.json")
    path = folder / "lockstep.mcap"
    assert main(["plan-and-fly", "--plan", str(plan_file), "--log", str(path)]) == 0
    return read_log(path)


@pytest.fixture(scope="module")
def example():
    assert EXAMPLE_LOG.is_file(), f"{EXAMPLE_LOG} is missing; regenerate it as logs/README.md says"
    return read_log(EXAMPLE_LOG)


@pytest.mark.parametrize("check", list(CHECKS))
def test_example_log_passes(example, check):
    (result,) = run_checks(example, [check])
    assert result.passed is True, result.detail


@pytest.mark.parametrize("check", list(CHECKS))
def test_fresh_flight_passes(fresh, check):
    (result,) = run_checks(fresh["log"], [check])
    assert result.passed is True, result.detail


@pytest.mark.parametrize("check", list(CHECKS))
def test_lockstep_flight_passes(lockstep, check):
    (result,) = run_checks(lockstep, [check])
    assert result.passed is True, result.detail


def test_lockstep_log_holds_the_link(lockstep, fresh):
    assert lockstep.source == "sitl" and lockstep.complete
    assert lockstep.step_count == len(fresh["plan"].samples["t"])
    names = set(lockstep.mavlink["name"])
    assert {"HEARTBEAT", "SET_ATTITUDE_TARGET"} <= names
    assert set(lockstep.mavlink["direction"]) == {"uplink", "downlink"}


def test_user_log(user_log):
    results = run_checks(read_log(user_log))
    failed = [f"{r.name}: {r.detail}" for r in results if r.passed is False]
    assert not failed, "; ".join(failed)


def test_example_log_is_small_and_complete(example):
    assert example.complete
    assert EXAMPLE_LOG.stat().st_size < 2 * 1024**2
    assert example.plan_info["feasible"] is True
    assert example.step_count > 100


# --- Each check fails on a log corrupted in its own way ------------------------------------------


def _write(path, fresh, samples, commands, abort_reason=None):
    scenario = fresh["scenario"]
    with FlightRecorder(path, scenario, source="corrupted", plan=fresh["plan"]) as recorder:
        recorder.record_samples(samples, commands)
        if abort_reason:
            recorder.mark_aborted(abort_reason)
    return read_log(path)


def _corrupt_run(s, c, scenario):
    return "interrupted by SIGTERM"  # the samples are whole; the run did not complete


def _corrupt_building(s, c, scenario):
    k = len(s["t"]) // 2
    tower = next(b for b in scenario.buildings if b.top > scenario.flight.height)
    s["x"][k], s["y"][k] = tower.center[0], tower.center[1]


def _corrupt_bank(s, c, scenario):
    k = len(s["t"]) // 3
    s["bank"][k] = c[k] = 1.2 * scenario.aircraft.max_bank


def _corrupt_negative_energy(s, c, scenario):
    s["energy"] -= s["energy"].min() + 5.0


def _corrupt_shadow(s, c, scenario):
    k = int(np.flatnonzero(~s["shadow"])[len(s["t"]) // 4])
    s["shadow"][k] = True


def _corrupt_energy_step(s, c, scenario):
    s["energy"][len(s["t"]) // 2 :] += 1.0


def _corrupt_command(s, c, scenario):
    k = len(s["t"]) // 2
    c[k] = s["bank"][k] + 0.1


CORRUPTIONS = {
    "run_completed": _corrupt_run,
    "no_building_entered": _corrupt_building,
    "bank_within_limit": _corrupt_bank,
    "energy_non_negative": _corrupt_negative_energy,
    "shadow_flag": _corrupt_shadow,
    "energy_integral": _corrupt_energy_step,
    "replay": _corrupt_command,
}


def test_every_check_has_a_corruption():
    assert set(CORRUPTIONS) == set(CHECKS)


@pytest.mark.parametrize("check", list(CHECKS))
def test_check_fails_on_corrupted_log(fresh, tmp_path, check):
    good = fresh["log"].samples
    samples = {name: np.array(good[name], copy=True) for name in NAMES}
    commands = np.array(good["bank_command"], copy=True)
    abort_reason = CORRUPTIONS[check](samples, commands, fresh["scenario"])
    log = _write(tmp_path / f"{check}.mcap", fresh, samples, commands, abort_reason)
    (result,) = run_checks(log, [check])
    assert result.passed is False, f"{check} passed a corrupted log: {result.detail}"


def test_gaps_are_stepped_over_and_reported(fresh, tmp_path):
    """A record lost on a real-time link: the step-by-step checks restart after the gap."""
    good = fresh["log"].samples
    keep = np.ones(len(good["t"]), dtype=bool)
    keep[[40, 41, 300]] = False
    samples = {name: np.array(good[name])[keep] for name in NAMES}
    commands = np.array(good["bank_command"])[keep]
    log = _write(tmp_path / "gaps.mcap", fresh, samples, commands)
    for name in ("energy_integral", "replay"):
        (result,) = run_checks(log, [name])
        assert result.passed is True, result.detail
        assert "2 gaps (3 records missing" in result.detail
    samples["energy"][200:] += 1.0  # still caught between the gaps
    log = _write(tmp_path / "gaps-bad.mcap", fresh, samples, commands)
    assert run_checks(log, ["energy_integral"])[0].passed is False
    assert run_checks(log, ["replay"])[0].passed is False


def test_energy_check_does_not_apply_to_an_infeasible_plan(fresh, tmp_path):
    plan = fresh["plan"]
    infeasible = type(plan)(**{**plan.__dict__, "feasible": False, "infeasible_reason": "test"})
    path = tmp_path / "infeasible.mcap"
    fly_and_record(path, fresh["scenario"], plan.samples["bank"][:-1], plan=infeasible)
    (result,) = run_checks(read_log(path), ["energy_non_negative"])
    assert result.passed is None and "infeasible" in result.detail


def test_log_check_cli(fresh, tmp_path, capsys):
    assert main(["log", "check", str(fresh["path"])]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in CHECKS) and "FAIL" not in out
    good = fresh["log"].samples
    samples = {name: np.array(good[name], copy=True) for name in NAMES}
    commands = np.array(good["bank_command"], copy=True)
    _corrupt_shadow(samples, commands, fresh["scenario"])
    bad = tmp_path / "bad.mcap"
    _write(bad, fresh, samples, commands)
    assert main(["log", "check", str(bad), "--only", "shadow_flag"]) == 1
    assert "FAIL  shadow_flag" in capsys.readouterr().out


# --- An imported city: the path against the real footprints ---------------------------------------


def _square(center, half):
    (x, y), h = center, half
    return f"[[{x - h}, {y - h}], [{x + h}, {y - h}], [{x + h}, {y + h}], [{x - h}, {y + h}]]"


def _fly_with_footprints(fresh, tmp_path, footprints: str):
    """The fresh flight flown again in the default city with the given ``[[footprints]]``."""
    scenario = parse_scenario(default_scenario_text() + footprints, "city.toml")
    path = tmp_path / "city.mcap"
    fly_and_record(path, scenario, fresh["plan"].samples["bank"][:-1], plan=fresh["plan"])
    log = read_log(path)
    assert log.scenario.footprints
    return log


def _between(fresh, k, fraction=0.5):
    """The point ``fraction`` of the way from record k to record k + 1 of the fresh flight."""
    s = fresh["log"].samples
    return tuple(s[c][k] + fraction * (s[c][k + 1] - s[c][k]) for c in "xy")


def test_a_path_through_a_real_footprint_fails(fresh, tmp_path):
    # A 0.6 m hut a quarter of the way between two records 2 m apart: neither the records
    # nor the point halfway are in it; the points sampled between them are.
    k = len(fresh["log"].samples["t"]) // 2
    hut = f'[[footprints]]\nname = "hut"\npolygon = {_square(_between(fresh, k, 0.25), 0.3)}\n'
    log = _fly_with_footprints(fresh, tmp_path, hut + "height = 400.0\n")
    (result,) = run_checks(log, ["no_building_entered"])
    assert result.passed is False
    assert "inside footprint hut (roof 400 m)" in result.detail
    assert f"between steps {k} and {k + 1}" in result.detail
    assert "min Gamma" in result.detail  # the superquadrics are still checked


def test_a_path_over_low_and_context_footprints_passes(fresh, tmp_path):
    k = len(fresh["log"].samples["t"]) // 3
    center = _between(fresh, k)
    footprints = (
        f'[[footprints]]\nname = "low"\npolygon = {_square(center, 20.0)}\nheight = 100.0\n'
        f'[[footprints]]\nname = "context"\npolygon = {_square(center, 5.0)}\n'
        "height = 400.0\nobstacle = false\n"
    )
    results = {r.name: r for r in run_checks(_fly_with_footprints(fresh, tmp_path, footprints))}
    assert all(r.passed for r in results.values()), results
    assert "outside the 1 obstacle footprints" in results["no_building_entered"].detail


def test_a_courtyard_is_not_inside_its_footprint():
    outer = ((0.0, 0.0), (60.0, 0.0), (60.0, 60.0), (0.0, 60.0))
    yard = ((15.0, 15.0), (45.0, 15.0), (45.0, 45.0), (15.0, 45.0))
    court = Footprint("court", outer, 30.0, holes=(yard,))
    assert first_footprint_entered(np.array([[30.0, 30.0, 10.0]]), [court]) is None
    points = np.array([[30.0, 30.0, 10.0], [5.0, 30.0, 40.0], [5.0, 30.0, 10.0]])
    assert first_footprint_entered(points, [court]) == (court, 2)


def test_path_samples_keep_the_records_and_fill_between():
    points = np.array([[0.0, 0.0, 100.0], [2.0, 0.0, 100.0], [2.0, 0.0, 100.0], [2.0, 1.2, 100.0]])
    path = path_samples(points, spacing=0.5)
    np.testing.assert_allclose(path[:, 3], [0, 0.25, 0.5, 0.75, 1, 2, 1 / 3 + 2, 2 / 3 + 2, 3])
    np.testing.assert_allclose(path[path[:, 3] % 1 == 0, :3], points)
    assert np.max(np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1)) <= 0.5
