"""The wind in the flight log: the ``/wind`` channel, the rerun view of it, and the replay
checks on a flight in a steady wind with moderate Dryden turbulence."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from suav_sitl.flight_record import WIND_NAMES
from suav_sitl.record import read_log
from suav_sitl.record.replay_checks import ABS_TOL, CHECKS, REL_TOL, check_replay, run_checks
from suav_sitl.record.rerun_view import WIND_ENTITY, save_rrd
from suav_sitl.record.sample_flight import example_plan, fly_and_record
from suav_sitl.record.scene import SCENE
from suav_sitl.record.writer import STEP_TOPICS
from suav_sitl.scenario import Wind, default_scenario

EXAMPLE_LOG = Path(__file__).resolve().parents[1] / "logs" / "default-flight.mcap"
#: 3 m/s from the north-east, moderate turbulence: the plan (made in the steady wind) flown
#: open-loop through the turbulence still clears the buildings and keeps its energy.
WINDY = Wind(speed=3.0, direction=math.radians(45.0), turbulence="moderate", seed=1)


@pytest.fixture(scope="module")
def windy(tmp_path_factory):
    scenario = dataclasses.replace(default_scenario(), wind=WINDY)
    plan = example_plan(scenario)
    path = tmp_path_factory.mktemp("wind") / "windy.mcap"
    fly_and_record(path, scenario, plan.samples["bank"][:-1], plan=plan)
    return read_log(path)


def test_wind_is_a_step_channel_aligned_with_the_others(windy):
    assert windy.schemas["/wind"] == "suav_sitl.Wind"
    wind = windy.channels["/wind"]
    for topic in STEP_TOPICS:
        np.testing.assert_array_equal(windy.channels[topic]["log_time"], wind["log_time"])
    assert windy.step_count == len(wind["t"])


def test_wind_channel_carries_the_flown_wind(windy):
    samples, wind = windy.samples, windy.channels["/wind"]
    assert np.ptp(samples["turbulence_u"]) > 0.1  # the turbulence is there, not zeros
    north, east = samples["wind_north"], samples["wind_east"]
    np.testing.assert_array_equal(wind["north"], north)
    np.testing.assert_array_equal(wind["turbulence_w"], samples["turbulence_w"])
    np.testing.assert_allclose(wind["speed"], np.hypot(north, east), rtol=1e-12)
    toward = np.column_stack([np.sin(wind["from_direction"]), np.cos(wind["from_direction"])])
    np.testing.assert_allclose(toward * wind["speed"][:, None], -np.column_stack([east, north]))


def test_steady_wind_is_logged_the_meteorological_way(tmp_path):
    scenario = dataclasses.replace(default_scenario(), wind=Wind(5.0, math.radians(300.0)))
    log = read_log(fly_and_record(tmp_path / "steady.mcap", scenario, np.zeros(20)))
    wind = log.channels["/wind"]
    np.testing.assert_allclose(wind["speed"], 5.0, rtol=1e-12)
    np.testing.assert_allclose(np.degrees(wind["from_direction"]), 300.0, rtol=1e-12)
    # From the west-north-west, it blows toward the east-south-east.
    np.testing.assert_allclose(wind["east"], 5.0 * math.sin(math.radians(60.0)), rtol=1e-12)
    np.testing.assert_array_equal(wind["turbulence_u"], 0.0)


@pytest.mark.parametrize("check", list(CHECKS))
def test_windy_turbulent_flight_passes(windy, check):
    (result,) = run_checks(windy, [check])
    assert result.passed is True, result.detail


def _corrupted(log, k: int, factor: float):
    """The log with the east wind of step k off by ``factor`` times the replay tolerance of
    the position it moves (dy = dv dT)."""
    wind = log.channels["/wind"]
    y_next = abs(float(log.samples["y"][k + 1]))
    delta = factor * (ABS_TOL + REL_TOL * y_next) / log.scenario.flight.dt
    channels = {**log.channels, "/wind": {**wind, "east": wind["east"].copy()}}
    channels["/wind"]["east"][k] += delta
    return dataclasses.replace(log, channels=channels)


def test_replay_replays_the_logged_wind(windy):
    k = 250
    assert check_replay(_corrupted(windy, k, 0.5)).passed is True
    result = check_replay(_corrupted(windy, k, 2.0))
    assert result.passed is False
    assert f"first: y at step {k + 1} " in result.detail, result.detail


def test_a_log_without_wind_reads_as_still_air():
    """A log from before the ``/wind`` channel existed: the example log without it."""
    recorded = read_log(EXAMPLE_LOG)
    channels = {topic: c for topic, c in recorded.channels.items() if topic != "/wind"}
    log = dataclasses.replace(recorded, channels=channels)
    samples = log.samples
    assert log.step_count == len(log.channels["/control"]["t"])
    for name in WIND_NAMES:
        np.testing.assert_array_equal(samples[name], 0.0)
    assert all(r.passed for r in run_checks(log))


def _entities(rrd: Path) -> set[str]:
    from rerun.chunk import RrdReader

    return {e.lstrip("/") for e in RrdReader(str(rrd)).store().schema().entity_paths()}


def test_view_draws_the_wind(windy, tmp_path):
    entities = _entities(save_rrd(windy, tmp_path / "windy.rrd"))
    assert WIND_ENTITY in entities
    for name in ("north", "east", "up", "turbulence_u", "turbulence_v", "turbulence_w"):
        assert f"series/wind/{name}" in entities
    assert SCENE.wind_arrow_scale * 5.0 >= 40.0  # a 5 m/s wind is visible over 750 m


def test_view_of_still_air_has_no_wind_arrow(tmp_path):
    entities = _entities(save_rrd(read_log(EXAMPLE_LOG), tmp_path / "still.rrd"))
    assert WIND_ENTITY not in entities
    assert "series/wind/north" in entities
