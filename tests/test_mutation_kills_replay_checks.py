"""Replay checks: what their reports say, and the path between two records.

Mutation testing (tools/results/mutation.md) found these untested: the report names the
first step a check fails at, counts the steps in shadow, catches a wrong caster on its own,
and the path of a two-record log is tested between its two records too; then the bounds
themselves (a bank at its slack, a point on a roof, the energy slack of a big store) and
the ties (the first of equal Gammas, the first listed of overlapping footprints).
"""

from __future__ import annotations

import dataclasses
import re
from types import SimpleNamespace

import numpy as np
import pytest
from test_replay_bounds import _copy, _rewrite, fresh  # noqa: F401 - fresh is a fixture

from suav_sitl.record.replay_checks import (
    ABS_TOL,
    PATH_SPACING,
    REL_TOL,
    REPLAY_FIELDS,
    check_bank_within_limit,
    check_energy_integral,
    check_no_building_entered,
    check_replay,
    first_footprint_entered,
    lowest_gamma,
    path_samples,
    run_checks,
)
from suav_sitl.scenario import Building, Footprint


def _check(log, name: str):
    (result,) = run_checks(log, [name])
    return result


def _first_step(detail: str) -> int:
    return int(re.search(r"first at step (\d+)", detail).group(1))


def test_a_two_record_path_is_tested_between_its_records():
    ends = np.array([[0.0, 0.0, 50.0], [10.0, 0.0, 50.0]])
    path = path_samples(ends)
    assert len(path) == 10 / PATH_SPACING + 1
    np.testing.assert_allclose(path[:, 0], np.linspace(0.0, 10.0, len(path)))
    np.testing.assert_allclose(path[:, 3], np.linspace(0.0, 1.0, len(path)))


def test_the_shadow_report_counts_the_steps_in_shadow(fresh):  # noqa: F811
    log = fresh["log"]
    result = _check(log, "shadow_flag")
    shaded = int(np.count_nonzero(log.samples["shadow"]))
    assert result.passed
    assert f"{len(log.samples['t'])} steps agree ({shaded} in shadow)" == result.detail


def test_wrong_casters_alone_fail_the_shadow_check_at_the_first(fresh, tmp_path):  # noqa: F811
    samples = _copy(fresh)
    sunlit = np.flatnonzero(~samples["shadow"])
    first, later = sunlit[len(sunlit) // 3], sunlit[2 * len(sunlit) // 3]
    samples["shadow_caster"][[first, later]] = 0  # the flags are left as they were
    result = _check(_rewrite(fresh, tmp_path, samples), "shadow_flag")
    assert not result.passed
    assert "0 flags and 2 casters disagree" in result.detail
    assert _first_step(result.detail) == first
    assert result.detail.endswith("logged False/0, recomputed False/-1")


def test_the_energy_integral_reports_its_first_broken_step(fresh, tmp_path):  # noqa: F811
    samples = _copy(fresh)
    n = len(samples["t"])
    early, late = n // 4, 3 * n // 4
    for k in (early, late):
        samples["p_in"][k] += 1.0  # [W], 0.1 J over a step: far beyond the slack
    result = _check(_rewrite(fresh, tmp_path, samples), "energy_integral")
    assert not result.passed
    assert result.detail.startswith("2 steps break")
    assert _first_step(result.detail) == early


def test_the_gap_note_names_the_first_gap(fresh, tmp_path):  # noqa: F811
    good = _copy(fresh)
    keep = np.ones(len(good["t"]), dtype=bool)
    keep[[40, 41, 200]] = False  # records 0-39 stay in place: the first gap is after step 39
    samples = {name: values[keep] for name, values in good.items()}
    detail = _check(_rewrite(fresh, tmp_path, samples), "energy_integral").detail
    assert "2 gaps (3 records missing, first after step 39 (t = 3.900 s))" in detail


def test_the_energy_report_gives_the_first_and_last_stored_energy(fresh):  # noqa: F811
    energy = fresh["log"].samples["energy"]
    result = _check(fresh["log"], "energy_integral")
    assert result.passed
    assert result.detail.startswith(f"E_total {energy[0]:.3f} -> {energy[-1]:.3f} J; ")


def test_a_log_of_a_city_without_buildings_passes(fresh):  # noqa: F811
    empty = SimpleNamespace(
        samples=fresh["log"].samples, scenario=fresh["scenario"].with_changes(buildings=())
    )
    assert not empty.scenario.footprints
    result = check_no_building_entered(empty)
    assert (result.passed, result.detail) == (True, "no buildings in the scenario")


HUT = Footprint("hut", ((100.0, 0.0), (110.0, 0.0), (110.0, 10.0), (100.0, 10.0)), 30.0)


@pytest.mark.parametrize("point", [(100.0, 5.0), (105.0, 0.0), (100.0, 0.0), (105.0, 5.0)])
def test_a_point_on_a_footprints_south_or_west_wall_is_inside_it(point):
    """The outline test counts its south (x min) and west (y min) edges as inside; so must
    the bounding box that picks the points to test (a hut off the diagonal, so that x and
    y cannot stand in for each other)."""
    points = np.array([[20.0, 20.0, 10.0], [*point, 10.0]])
    entered = first_footprint_entered(points, [HUT])
    assert entered is not None and entered[1] == 1


def test_the_footprint_report_gives_the_height_of_the_point_inside(fresh):  # noqa: F811
    samples = fresh["log"].samples
    k = len(samples["t"]) // 2
    x, y, z = (float(samples[c][k]) for c in "xyz")
    hut = Footprint("hut", ((x - 1, y - 1), (x + 1, y - 1), (x + 1, y + 1), (x - 1, y + 1)), 400.0)
    log = SimpleNamespace(
        samples=samples, scenario=fresh["scenario"].with_changes(footprints=(hut,))
    )
    result = check_no_building_entered(log)
    assert not result.passed
    assert f"inside footprint hut (roof 400 m) at z = {z:.1f} m" in result.detail


@pytest.mark.parametrize("k", [0, 2])
def test_the_lowest_gamma_is_found_at_its_point_the_first_one_too(fresh, k):  # noqa: F811
    building = fresh["scenario"].buildings[0]
    points = np.tile(np.asarray(building.center) + [1e4, 1e4, 0.0], (4, 1))
    points[k] = building.center
    low, index, found = lowest_gamma(points, [building])
    assert low < 1.0 and index == k and found is building


def test_a_city_of_footprints_only_is_checked_against_them(fresh):  # noqa: F811
    samples = fresh["log"].samples
    x, y = (float(samples[c][len(samples["t"]) // 2]) for c in "xy")
    hut = Footprint("hut", ((x - 1, y - 1), (x + 1, y - 1), (x + 1, y + 1), (x - 1, y + 1)), 400.0)
    city = fresh["scenario"].with_changes(buildings=(), footprints=(hut,))
    result = check_no_building_entered(SimpleNamespace(samples=samples, scenario=city))
    assert not result.passed and "inside footprint hut" in result.detail


def test_the_footprint_entered_first_along_the_path_is_reported():
    """The footprints are searched in turn, past those the path never comes near; the one
    entered earliest along the path wins, at the first point inside it."""
    far = Footprint("far", ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)), 30.0)
    near = Footprint("near", ((0.0, 20.0), (10.0, 20.0), (10.0, 30.0), (0.0, 30.0)), 30.0)
    aside = Footprint("aside", ((900.0, 900.0), (910.0, 900.0), (910.0, 910.0)), 30.0)
    path = np.array(
        [[50.0, 50.0, 10.0], [5.0, 25.0, 10.0], [50.0, 50.0, 10.0], [5.0, 5.0, 10.0]]
        + [[5.0, 26.0, 10.0]]
    )
    for order in ([far, near], [near, far], [aside, far, near], [far, aside, near]):
        assert first_footprint_entered(path, order) == (near, 1)


def test_a_wrong_initial_storage_is_reported_with_its_value(fresh, tmp_path):  # noqa: F811
    samples = _copy(fresh)
    samples["energy"] += 2.0  # every step still adds up; only the start is off
    result = _check(_rewrite(fresh, tmp_path, samples), "energy_integral")
    assert not result.passed
    assert result.detail.startswith(f"E_total(0) = {samples['energy'][0]:.6f} J, not the initial")


def test_a_passing_replay_names_its_largest_difference(fresh):  # noqa: F811
    result = _check(fresh["log"], "replay")
    assert result.passed
    field = re.search(r"largest difference \S+ \((\w+)\)", result.detail).group(1)
    assert field in REPLAY_FIELDS


def test_the_replay_tolerance_grows_with_the_value(fresh, tmp_path):  # noqa: F811
    """ABS_TOL + REL_TOL |logged|: on the largest logged value (the beam irradiance), a
    difference just inside passes and one just outside fails."""
    samples = _copy(fresh)
    k = int(np.argmax(np.abs(samples["beam"])))
    bound = ABS_TOL + REL_TOL * abs(samples["beam"][k])
    assert REL_TOL * abs(samples["beam"][k]) > 0.3 * ABS_TOL  # the relative part matters
    for factor, passed in ((0.9, True), (1.1, False)):
        corrupted = {name: values.copy() for name, values in samples.items()}
        corrupted["beam"][k] += factor * bound
        assert _check(_rewrite(fresh, tmp_path, corrupted), "replay").passed is passed


@pytest.mark.parametrize(
    "lowest, passed", [(0.0, True), (-0.5 * ABS_TOL, True), (-2 * ABS_TOL, False)]
)
def test_the_stored_energy_may_touch_zero(fresh, tmp_path, lowest, passed):  # noqa: F811
    samples = _copy(fresh)
    samples["energy"] += lowest - samples["energy"].min()
    assert _check(_rewrite(fresh, tmp_path, samples), "energy_non_negative").passed is passed


@pytest.mark.parametrize("name", ["replay", "energy_integral"])
def test_time_that_stops_is_reported_where_it_first_stops(fresh, tmp_path, name):  # noqa: F811
    samples = _copy(fresh)
    n = len(samples["t"])
    first, later = n // 3, 2 * n // 3
    for k in (first, later):
        samples["t"][k + 1] = samples["t"][k]
    result = _check(_rewrite(fresh, tmp_path, samples), name)
    assert not result.passed
    assert f"time does not advance after step {first} " in result.detail


def test_a_path_that_touches_a_building_enters_it(fresh):  # noqa: F811
    """Gamma <= 1 is inside (eq. 1): a record exactly on the surface fails the check."""
    box = Building("box", "superquadric", (100.0, 0.0, 50.0), (20.0, 20.0, 50.0), (2.0,) * 3, 0.0)
    samples = {"t": np.array([0.0, 0.1]), "x": np.array([120.0, 140.0])}
    samples |= {"y": np.zeros(2), "z": np.full(2, 50.0)}
    city = fresh["scenario"].with_changes(buildings=(box,), footprints=())
    result = check_no_building_entered(SimpleNamespace(samples=samples, scenario=city))
    assert not result.passed and "min Gamma 1 (box, step 0" in result.detail


def test_the_energy_slack_grows_with_the_stored_energy(fresh):  # noqa: F811
    """A step of a 1 MJ store may be off by ABS_TOL + REL_TOL |E(k+1)|, a thousand times
    ABS_TOL: half of that passes, twice that fails."""
    store = 1.0e6  # [J]
    aircraft = dataclasses.replace(
        fresh["scenario"].aircraft, initial_energy=fresh["scenario"].aircraft.initial_energy + store
    )
    scenario = fresh["scenario"].with_changes(aircraft=aircraft)
    k = len(fresh["log"].samples["t"]) // 2
    for factor, passed in ((0.5, True), (2.0, False)):
        samples = _copy(fresh)
        samples["energy"] += store
        slack = ABS_TOL + REL_TOL * abs(samples["energy"][k + 1])
        assert slack > 500 * ABS_TOL  # the relative part is what matters
        samples["energy"][k + 1 :] += factor * slack
        log = SimpleNamespace(samples=samples, scenario=scenario)
        assert check_energy_integral(log).passed is passed


@pytest.mark.parametrize("block", [1, 2, 3, 4096])
def test_the_lowest_gamma_is_the_first_point_at_it_whatever_the_block(fresh, block):  # noqa: F811
    """A path that comes back to its closest point: the first visit is reported, however the
    points are split into blocks."""
    building = fresh["scenario"].buildings[0]
    points = np.tile(np.asarray(building.center) + [1e4, 1e4, 0.0], (5, 1))
    points[[1, 3]] = np.asarray(building.center) + [0.0, 0.0, 1.0]
    low, index, found = lowest_gamma(points, [building], block=block)
    assert low < 1.0 and index == 1 and found is building


def test_a_path_beyond_the_reach_of_gamma_passes_named_at_its_first_record(fresh):  # noqa: F811
    """Boxy superquadrics (exponents 100) 50 half-axes away: Gamma overflows to inf at every
    point, which is outside; the report names the first record and the first building."""
    box = Building("box", "superquadric", (0.0, 0.0, 50.0), (20.0, 20.0, 50.0), (100.0,) * 3, 0.0)
    tower = dataclasses.replace(box, name="tower", center=(0.0, 50.0, 50.0))
    samples = {"t": np.array([0.0, 0.1]), "x": np.array([1000.0, 1010.0])}
    samples |= {"y": np.zeros(2), "z": np.full(2, 150.0)}
    city = fresh["scenario"].with_changes(buildings=(box, tower), footprints=())
    result = check_no_building_entered(SimpleNamespace(samples=samples, scenario=city))
    assert result.passed
    assert result.detail == "min Gamma inf (box, step 0 (t = 0.000 s)): outside every building"


def test_a_path_clear_of_a_city_of_footprints_only_passes(fresh):  # noqa: F811
    samples = fresh["log"].samples
    far = max(np.max(np.abs(samples["x"])), np.max(np.abs(samples["y"]))) + 100.0
    hut = Footprint("hut", ((far, far), (far + 2, far), (far + 2, far + 2), (far, far + 2)), 400.0)
    city = fresh["scenario"].with_changes(buildings=(), footprints=(hut,))
    result = check_no_building_entered(SimpleNamespace(samples=samples, scenario=city))
    assert (result.passed, result.detail) == (True, "outside the 1 obstacle footprints")


def test_a_point_on_a_footprints_roof_is_not_inside_it():
    on_roof = np.array([[105.0, 5.0, HUT.height]])
    assert first_footprint_entered(on_roof, [HUT]) is None
    below = np.array([[105.0, 5.0, np.nextafter(HUT.height, 0.0)]])
    assert first_footprint_entered(below, [HUT]) == (HUT, 0)


def test_a_point_in_two_footprints_is_reported_in_the_first_listed():
    overlap = Footprint("overlap", ((105.0, 5.0), (115.0, 5.0), (115.0, 15.0), (105.0, 15.0)), 30.0)
    path = np.array([[50.0, 50.0, 10.0], [107.0, 7.0, 10.0]])
    assert first_footprint_entered(path, [HUT, overlap]) == (HUT, 1)
    assert first_footprint_entered(path, [overlap, HUT]) == (overlap, 1)


@pytest.mark.parametrize("beyond, passed", [(False, True), (True, False)])
def test_the_flown_bank_may_pass_the_limit_by_its_slack_only(fresh, tmp_path, beyond, passed):  # noqa: F811
    """|bank| <= phi_max + 1e-12 rad (rounding): at that bound it passes, one ulp beyond it
    fails (the logged attitude rolls the same, well within its own slack)."""
    samples = _copy(fresh)
    bound = fresh["scenario"].aircraft.max_bank + 1e-12
    samples["bank"][len(samples["t"]) // 3] = np.nextafter(bound, np.inf) if beyond else bound
    assert _check(_rewrite(fresh, tmp_path, samples), "bank_within_limit").passed is passed


@pytest.mark.parametrize("beyond, passed", [(False, True), (True, False)])
def test_the_logged_roll_may_pass_the_limit_by_its_slack_only(fresh, beyond, passed):  # noqa: F811
    """The attitude's roll (recovered from a quaternion) may pass phi_max by 1e-9 rad: at that
    bound it passes, one ulp beyond it fails; the flown bank is within the limit."""
    log = fresh["log"]
    roll = np.array(log.attitude["bank"], copy=True)
    bound = fresh["scenario"].aircraft.max_bank + 1e-9
    roll[len(log.samples["t"]) // 3] = -(np.nextafter(bound, np.inf) if beyond else bound)
    rolled = SimpleNamespace(samples=log.samples, scenario=log.scenario, attitude={"bank": roll})
    assert check_bank_within_limit(rolled).passed is passed


def test_the_replay_failure_names_the_first_step_beyond_the_tolerance(fresh, tmp_path):  # noqa: F811
    """A difference within the tolerance early on, two beyond it later: the first of those two
    is the step reported."""
    samples = _copy(fresh)
    n = len(samples["t"])
    within, first, later = 10, n // 3, 2 * n // 3
    samples["beam"][within] += 0.5 * (ABS_TOL + REL_TOL * abs(samples["beam"][within]))
    samples["beam"][[first, later]] += 1.0  # [W/m^2]
    result = _check(_rewrite(fresh, tmp_path, samples), "replay")
    assert not result.passed
    assert result.detail.startswith(f"beam differ; first: beam at step {first} (")


def test_shadow_flags_cleared_in_a_shadow_are_reported_at_the_first(fresh, tmp_path):  # noqa: F811
    """The report gives the first wrong flag, and the recomputed flag and caster there: in
    the shadow of building 0, which is a caster like any other."""
    samples = _copy(fresh)
    shaded = np.flatnonzero(samples["shadow_caster"] == 0)
    first, later = shaded[0], shaded[-1]
    samples["shadow"][[first, later]] = False  # the casters are left as they were
    result = _check(_rewrite(fresh, tmp_path, samples), "shadow_flag")
    assert not result.passed
    assert result.detail.startswith("2 flags and 0 casters disagree")
    assert _first_step(result.detail) == first
    assert result.detail.endswith("logged False/0, recomputed True/0")


def test_a_completed_run_is_told_from_an_older_log_without_a_status(fresh):  # noqa: F811
    log = fresh["log"]
    assert _check(log, "run_completed").detail == "completed"
    older = dataclasses.replace(
        log, metadata={key: value for key, value in log.metadata.items() if key != "status"}
    )
    result = _check(older, "run_completed")
    assert (result.passed, result.detail) == (
        True,
        "the file is whole (an older log, without a status)",
    )


def test_unknown_check_names_are_refused_naming_the_first(fresh):  # noqa: F811
    with pytest.raises(KeyError, match="unknown check 'no_such_check'; use one of run_completed"):
        run_checks(fresh["log"], ["replay", "no_such_check", "nor_this_one"])


def _at_its_own_slack() -> float:
    """The value s with s = ABS_TOL + REL_TOL s exactly: off by s from 0, a value is at its
    slack to the last bit [same units]."""
    value = ABS_TOL
    for _ in range(5):
        value = ABS_TOL + REL_TOL * value
    assert value == ABS_TOL + REL_TOL * abs(value)
    return value


def _empty_at_departure(fresh):  # noqa: F811
    aircraft = dataclasses.replace(fresh["scenario"].aircraft, initial_energy=0.0)
    return fresh["scenario"].with_changes(aircraft=aircraft)


@pytest.mark.parametrize("beyond, passed", [(False, True), (True, False)])
def test_a_store_empty_at_departure_may_be_logged_off_by_abs_tol_only(fresh, beyond, passed):  # noqa: F811
    samples = _copy(fresh)
    samples["energy"] -= samples["energy"][0]  # E(0) = 0 exactly, the steps as they were
    samples["energy"] += np.nextafter(ABS_TOL, 1.0) if beyond else ABS_TOL
    log = SimpleNamespace(samples=samples, scenario=_empty_at_departure(fresh))
    assert check_energy_integral(log).passed is passed


@pytest.mark.parametrize("beyond, passed", [(False, True), (True, False)])
def test_a_step_may_be_off_by_exactly_its_slack_only(fresh, beyond, passed):  # noqa: F811
    """An empty store, the power in balance: E(1) may be its slack above E(0), not more."""
    slack = _at_its_own_slack()
    samples = {"t": np.array([0.0, fresh["scenario"].flight.dt]), "p_in": np.full(2, 50.0)}
    samples |= {"p_out": np.full(2, 50.0)}
    samples["energy"] = np.array([0.0, np.nextafter(slack, 1.0) if beyond else slack])
    log = SimpleNamespace(samples=samples, scenario=_empty_at_departure(fresh))
    assert check_energy_integral(log).passed is passed


def test_a_log_starting_within_its_time_slack_is_held_to_the_initial_storage(fresh, tmp_path):  # noqa: F811
    """The first record 2 ns (TIME_TOL, whole nanoseconds) after departure is at t = 0."""
    samples = _copy(fresh)
    samples["t"] += 2e-9
    samples["energy"] += 2.0  # every step still adds up; only the start is off
    log = _rewrite(fresh, tmp_path, samples)
    assert log.samples["t"][0] == 2e-9
    result = _check(log, "energy_integral")
    assert not result.passed and result.detail.startswith("E_total(0) = ")


@pytest.mark.parametrize("beyond, passed", [(False, True), (True, False)])
def test_the_stored_energy_may_dip_abs_tol_below_zero_only(fresh, tmp_path, beyond, passed):  # noqa: F811
    samples = _copy(fresh)
    samples["energy"] = np.abs(samples["energy"]) + 1.0
    samples["energy"][len(samples["t"]) // 2] = -np.nextafter(ABS_TOL, 1.0) if beyond else -ABS_TOL
    assert _check(_rewrite(fresh, tmp_path, samples), "energy_non_negative").passed is passed


def test_a_replay_difference_of_exactly_its_tolerance_passes(fresh, tmp_path):  # noqa: F811
    """Where no beam reaches the aircraft (replayed 0 W/m^2 exactly), a logged beam at its
    tolerance passes; one beyond it, later, is the first failure."""
    samples = _copy(fresh)
    dark = np.flatnonzero(samples["beam"] == 0.0)
    samples["beam"][dark[0]] = _at_its_own_slack()
    assert _check(_rewrite(fresh, tmp_path, samples), "replay").passed
    samples["beam"][dark[0] + 2] += 1.0
    result = _check(_rewrite(fresh, tmp_path, samples), "replay")
    assert result.detail.startswith(f"beam differ; first: beam at step {dark[0] + 2} (")


def test_an_exact_replay_reports_a_largest_difference_of_0_in_x(fresh):  # noqa: F811
    """The lockstep log is reproduced bit for bit; of the fields tied at 0, the first (x)."""
    assert _check(fresh["log"], "replay").detail.endswith("largest difference 0 (x)")


def test_the_replay_failure_names_the_field_that_diverges_first(fresh, tmp_path):  # noqa: F811
    """x breaks early, beam (whose name sorts first) late: x at its step is reported."""
    samples = _copy(fresh)
    n = len(samples["t"])
    samples["x"][n // 3] += 1.0  # [m]
    samples["beam"][2 * n // 3] += 1.0  # [W/m^2]
    result = _check(_rewrite(fresh, tmp_path, samples), "replay")
    assert result.detail.startswith(f"x, beam differ; first: x at step {n // 3} (")


@pytest.mark.parametrize(
    "field, offset", [("sun_elevation", 0.01), ("sun_azimuth", -0.02), ("z", 0.5)]
)
def test_a_logged_sun_or_height_off_throughout_fails_the_replay(fresh, tmp_path, field, offset):  # noqa: F811
    """A sun logged wrong at every step (the one ``shadow_flag`` reads, and a viewer draws)
    or a wrong height: the replay recomputes both and names the field from the first step."""
    samples = _copy(fresh)
    samples[field] += offset  # [rad] or [m]
    result = _check(_rewrite(fresh, tmp_path, samples), "replay")
    assert result.passed is False
    assert result.detail.startswith(f"{field} differ; first: {field} at step 0 (")


def test_a_path_close_outside_a_building_passes(fresh):  # noqa: F811
    """22 m from the centre of a rounded box of half-axes 20 m: Gamma = 1.1^4, outside."""
    box = Building("box", "superquadric", (100.0, 0.0, 50.0), (20.0, 20.0, 50.0), (2.0,) * 3, 0.0)
    samples = {"t": np.array([0.0, 0.1]), "x": np.array([122.0, 142.0])}
    samples |= {"y": np.zeros(2), "z": np.full(2, 50.0)}
    city = fresh["scenario"].with_changes(buildings=(box,), footprints=())
    result = check_no_building_entered(SimpleNamespace(samples=samples, scenario=city))
    assert result.passed
    assert result.detail == "min Gamma 1.464 (box, step 0 (t = 0.000 s)): outside every building"


def test_a_check_result_cannot_be_altered():
    (result,) = run_checks(
        SimpleNamespace(aborted=True, abort_reason="lost link"), ["run_completed"]
    )
    assert (result.passed, result.detail) == (False, "aborted: lost link")
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.passed = True


def _held(fresh, field: str, k: int) -> SimpleNamespace:  # noqa: F811
    """The fresh log's records held in memory with a NaN at ``field``[k]: the reader refuses
    such a file, but the checks are also called on records a script holds."""
    samples = _copy(fresh)
    samples["bank_command"] = np.array(fresh["log"].samples["bank_command"], copy=True)
    samples["bank_limit"] = np.array(fresh["log"].samples["bank_limit"], copy=True)
    samples[field][k] = np.nan
    return SimpleNamespace(samples=samples, scenario=fresh["scenario"])


@pytest.mark.parametrize("field", ["beam", "p_in", "heading"])
def test_a_nan_in_a_replayed_field_fails_the_replay_at_its_step(fresh, field):  # noqa: F811
    """A NaN is beyond any tolerance: a comparison with it is false, so it must not pass as
    "not over the tolerance" either."""
    k = len(fresh["log"].samples["t"]) // 2
    result = check_replay(_held(fresh, field, k))
    assert result.passed is False
    assert f"first: {field} at step {k} (" in result.detail


@pytest.mark.parametrize(("field", "k", "first"), [("p_in", 40, 40), ("energy", 40, 39)])
def test_a_nan_in_the_energy_balance_fails_the_integral_at_its_step(fresh, field, k, first):  # noqa: F811
    result = check_energy_integral(_held(fresh, field, k))
    assert result.passed is False
    assert _first_step(result.detail) == first


def test_a_nan_initial_storage_fails_the_integral(fresh):  # noqa: F811
    result = check_energy_integral(_held(fresh, "energy", 0))
    assert result.passed is False
    assert result.detail.startswith("E_total(0) = nan J")


def test_each_pair_of_records_is_one_step_a_gap_or_irregular():
    """Whole-nanosecond times: one step and a gap of whole steps within TIME_TOL; a step a
    hair beyond it, time that stands still or goes back, and a step between whole numbers
    of dT are irregular, and each pair is exactly one of the three."""
    from suav_sitl.record.replay_checks import _step_kinds

    t = np.array([0.03, 0.04, 0.050000001, 0.070000002, 0.080000005, 0.09, 0.09, 0.086, 0.1])
    regular, gap, irregular = _step_kinds(t, 0.01)
    assert list(regular) == [True, True, False, False, False, False, False, False]
    assert list(gap) == [False, False, True, False, False, False, False, False]
    assert list(irregular) == [False, False, False, True, True, True, True, True]
    assert np.all(regular.astype(int) + gap + irregular == 1)


def test_the_time_slack_is_inclusive(monkeypatch):
    """A dyadic slack, so that a step of dT + slack and a record the slack after the one
    before are exact: both are at the slack, a step of dT and time that does not advance."""
    from suav_sitl.record import replay_checks

    slack = 2.0**-30
    monkeypatch.setattr(replay_checks, "TIME_TOL", slack)
    t = np.array([0.0, 0.125 + slack, 0.25 + slack, 0.25 + 2 * slack])
    regular, gap, irregular = replay_checks._step_kinds(t, 0.125)
    assert list(regular) == [True, True, False] and not gap.any()
    assert replay_checks._irregular_note(irregular, t, 0.125).startswith(
        "time does not advance after step 2 ("
    )


@pytest.mark.parametrize("later", [0.0, 1e-9])
def test_a_record_again_within_a_nanosecond_is_time_that_does_not_advance(later):
    from suav_sitl.record.replay_checks import _irregular_note, _step_kinds

    t = np.array([0.0, 0.1, 0.1 + later, 0.2])
    irregular = _step_kinds(t, 0.1)[2]
    assert _irregular_note(irregular, t, 0.1) == "time does not advance after step 1 (t = 0.100 s)"


@pytest.mark.parametrize("name", ["replay", "energy_integral"])
@pytest.mark.parametrize("fraction", [0.6, 1.5, 1.0 + 1e-7])
def test_a_record_between_two_steps_is_reported_as_irregular_time(fresh, tmp_path, name, fraction):  # noqa: F811
    """0.6 or 1.5 dT after the one before, or a hair beyond the slack: not a gap (there is
    no whole number of records missing), a log the vehicle could not have written."""
    samples = _copy(fresh)
    dt = fresh["scenario"].flight.dt
    k = len(samples["t"]) // 2
    samples["t"][k + 1 :] += (fraction - 1.0) * dt
    result = _check(_rewrite(fresh, tmp_path, samples), name)
    assert result.passed is False
    elapsed = samples["t"][k + 1] - samples["t"][k]
    assert f"time steps by {elapsed:.9g} s after step {k} (" in result.detail
    assert f"not a whole number of dT = {dt:g} s" in result.detail


def test_a_climbing_path_is_tested_at_most_its_spacing_apart():
    """The points between two records are at most PATH_SPACING apart along the chord in
    3-D, so a climb (or a drop through a roof) is sampled as finely as a level run."""
    ends = np.array([[0.0, 0.0, 50.0], [0.0, 0.0, 60.0]])
    path = path_samples(ends)
    assert len(path) == 10 / PATH_SPACING + 1
    np.testing.assert_allclose(path[:, 2], np.linspace(50.0, 60.0, len(path)))
    steps = np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1)
    assert steps.max() <= PATH_SPACING * (1 + 1e-12)
