"""The figures (Figs. 7-9): what their legends name, what Fig. 9's curves and bands are, and
where the 3-D view's sun line points, read back from the matplotlib artists."""

from __future__ import annotations

import dataclasses
import datetime as dt
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pvlib
import pytest

from suav_sitl import plots
from suav_sitl.compare import SolverRun
from suav_sitl.cost import ENERGY_PENALTY
from suav_sitl.plan import Plan

PLAN_FILE = Path(__file__).resolve().parent / "fixtures" / "default-seed1-plan.json"


@pytest.fixture(scope="module")
def shaded_plans() -> dict[str, Plan]:
    """The fixture plan twice, the second with steps 100-199 marked as in building shadow."""
    plan = Plan.load(PLAN_FILE)
    shadow = np.zeros(len(plan.t), dtype=bool)
    shadow[100:200] = True
    shaded = dataclasses.replace(plan, samples={**plan.samples, "shadow": shadow})
    return {"sunlit": plan, "shaded": shaded}


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _legend_entries(ax) -> dict[str, object]:
    legend = ax.get_legend()
    return {
        text.get_text(): handle
        for text, handle in zip(legend.texts, legend.legend_handles, strict=True)
    }


def _shadow_entry(entries: dict[str, object]):
    (label,) = [text for text in entries if "in building shadow" in text]
    return entries[label]


def _east_north(line) -> tuple[np.ndarray, np.ndarray]:
    """A line's data across (east) and up the page (north), in a 2-D or a 3-D axes."""
    return line.get_data_3d()[:2] if hasattr(line, "get_data_3d") else line.get_data()


@pytest.mark.parametrize("figure", [plots.top_view_figure, plots.view_3d_figure])
def test_fig7_legend_names_the_marked_shadow_steps(scenario, shaded_plans, figure):
    ax = figure(scenario, shaded_plans).axes[0]
    shaded = shaded_plans["shaded"]
    (marks,) = [
        line
        for line in ax.lines
        if len(_east_north(line)[0]) == 100
        and np.array_equal(_east_north(line)[0], shaded.y[100:200])
        and np.array_equal(_east_north(line)[1], shaded.x[100:200])
    ]
    entries = _legend_entries(ax)
    handle = _shadow_entry(entries)
    assert marks.get_linestyle() == "None" and marks.get_marker() == handle.get_marker() != "None"
    assert any(text.startswith("building shadow at 150 m") for text in entries)


def test_fig8_thick_line_is_in_the_legend(shaded_plans):
    fig = plots.energy_figure(shaded_plans)
    ax = fig.axes[0]
    handle = _shadow_entry(_legend_entries(ax))
    energy = shaded_plans["shaded"].energy
    (thick,) = [
        line
        for line in ax.lines
        if np.ma.is_masked(line.get_ydata()) and np.ma.count(line.get_ydata()) == 100
    ]
    np.testing.assert_array_equal(np.ma.compressed(thick.get_ydata()), energy[100:200])
    thin = [line.get_linewidth() for line in ax.lines if line.get_label() == "shaded"]
    assert handle.get_linewidth() == thick.get_linewidth() > 2 * thin[0]
    assert "thick" not in ax.get_title()


def _runs(method: str, curves: np.ndarray) -> list[SolverRun]:
    return [
        SolverRun(method, seed, float(c[-1]), bool(c[-1] < ENERGY_PENALTY), 1.0, tuple(c))
        for seed, c in enumerate(curves)
    ]


def _band(ax, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The iterations and the lower and upper edges of the ``index``-th filled band."""
    vertices = ax.collections[index].get_paths()[0].vertices
    xs = np.unique(vertices[:, 0])
    low = np.array([vertices[vertices[:, 0] == x, 1].min() for x in xs])
    high = np.array([vertices[vertices[:, 0] == x, 1].max() for x in xs])
    return xs, low, high


def test_fig9_draws_the_median_and_the_interquartile_band():
    rng = np.random.default_rng(7)
    feasible = np.minimum.accumulate(50 + rng.random((9, 12)) * 10, axis=1)
    penalised = np.minimum.accumulate(50 + rng.random((6, 12)) * 10, axis=1)
    penalised[:4, :5] = ENERGY_PENALTY + 3.0  # four runs find a feasible plan at iteration 5
    penalised[0, :] = ENERGY_PENALTY + 1.0  # and one never does
    fig = plots.fitness_figure(_runs("gwo", feasible) + _runs("woa", penalised))
    ax = fig.axes[0]
    assert ax.get_ylabel() == "cost J"
    (gwo,) = [line for line in ax.lines if line.get_label().startswith("GWO")]
    np.testing.assert_allclose(gwo.get_ydata(), np.median(feasible, axis=0), rtol=1e-12)
    xs, low, high = _band(ax, 0)
    np.testing.assert_array_equal(xs, np.arange(12))
    np.testing.assert_allclose(low, np.percentile(feasible, 25, axis=0), rtol=1e-12)
    np.testing.assert_allclose(high, np.percentile(feasible, 75, axis=0), rtol=1e-12)
    # The penalised method: each iteration's statistics over its feasible runs only.
    (woa,) = [line for line in ax.lines if line.get_label() == "WOA (5/6 feasible)"]
    late = [np.percentile(penalised[1:, k], (25, 50, 75)) for k in range(5, 12)]
    early = [np.percentile(penalised[4:, k], (25, 50, 75)) for k in range(5)]
    expected = np.array(early + late)
    np.testing.assert_allclose(woa.get_ydata(), expected[:, 1], rtol=1e-12)
    _, low, high = _band(ax, 1)
    np.testing.assert_allclose(low, expected[:, 0], rtol=1e-12)
    np.testing.assert_allclose(high, expected[:, 2], rtol=1e-12)


def _sun_line_angles(fig) -> tuple[str, float, float]:
    """The sun line's label and its azimuth (clockwise from north) and elevation [deg]."""
    ax = fig.axes[0]
    (line,) = [line for line in ax.lines if line.get_label().startswith("toward the sun")]
    east, north, up = (np.diff(values)[0] for values in line.get_data_3d())
    azimuth = math.degrees(math.atan2(east, north)) % 360.0
    elevation = math.degrees(math.atan2(up, math.hypot(east, north)))
    return line.get_label(), azimuth, elevation


def test_3d_view_sun_line_at_solar_noon_of_the_paper_clock(scenario, shaded_plans):
    """At 12:00 local solar time the sun stands due south at 90 deg - latitude + declination
    (eq. 5 with the hour angle 0)."""
    site = scenario.site
    assert site.clock == "paper" and site.local_time == dt.time(12, 0)
    day = site.date.timetuple().tm_yday
    declination = math.degrees(0.4093 * math.sin(2 * math.pi * (284 + day) / 365))
    label, azimuth, elevation = _sun_line_angles(plots.view_3d_figure(scenario, shaded_plans))
    assert azimuth == pytest.approx(180.0, abs=1e-9)
    assert elevation == pytest.approx(90.0 - site.latitude_deg + declination, abs=1e-9)
    assert f"elevation {elevation:.1f} deg" in label and "azimuth 180.0 deg" in label


def test_3d_view_sun_line_matches_pvlib_on_the_civil_clock(scenario, shaded_plans):
    site = dataclasses.replace(
        scenario.site, clock="spa", timezone="Asia/Shanghai", local_time=dt.time(9, 30)
    )
    scenario = dataclasses.replace(scenario, site=site, buildings=())
    _, azimuth, elevation = _sun_line_angles(plots.view_3d_figure(scenario, shaded_plans))
    when = pd.DatetimeIndex([pd.Timestamp("2017-03-01 09:30", tz="Asia/Shanghai")])
    sun = pvlib.solarposition.get_solarposition(when, site.latitude_deg, site.longitude_deg)
    assert azimuth == pytest.approx(float(sun["azimuth"].iloc[0]), abs=0.01)
    assert elevation == pytest.approx(float(sun["apparent_elevation"].iloc[0]), abs=0.01)
    assert 100.0 < azimuth < 160.0 and 10.0 < elevation < 40.0  # morning, south-east
