"""The edges of the flight physics that mutation testing found untested (tools/results/mutation.md).

Each test holds a relation of the paper against a value computed here from its equations, not
read back from the code: the level coordinated turn (eq. 2, with the speed restored, and eq.
29), the wrap of Remark 3, the wind triangle, the shadow rule of section 2.3.3 and the power
balance of eqs. 12-16.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import math
from dataclasses import replace

import numpy as np
import pytest

from suav_sitl import dynamics, energy
from suav_sitl.buildings import as_arrays
from suav_sitl.scenario import Building

G = 9.80665  # standard gravity [m s^-2]


def test_the_turn_radius_is_v_squared_over_g_tan_phi():
    speed = 20.0
    bank = np.radians([5.0, 20.0, 45.0, 60.0, -30.0])
    expected = speed**2 / (G * np.tan(bank))
    np.testing.assert_allclose(dynamics.turn_radius(bank, speed), expected, rtol=1e-14)
    # 45 degrees: tan = 1, R = V^2 / g.
    assert float(dynamics.turn_radius(math.pi / 4, 15.0)) == pytest.approx(225.0 / G, rel=1e-14)


def test_a_constant_bank_flies_a_circle_of_that_radius():
    # Eq. 2 discretised: each step turns by psi_dot dT and moves V dT along the new heading,
    # so the points lie on a circle whose chord V dT subtends psi_dot dT:
    # R_discrete = V dT / (2 sin(psi_dot dT / 2)) -> V^2 / (g tan(phi)) as dT -> 0.
    speed, dt_s, bank = 20.0, 0.01, math.radians(30.0)
    rate = G * math.tan(bank) / speed
    x, y, heading = 0.0, 0.0, 0.0
    points = []
    for _ in range(int(2 * math.pi / (rate * dt_s))):
        x, y, heading = dynamics.step_pose(x, y, heading, bank, speed, dt_s, 0.0, 0.0)
        points.append((x, y))
    points = np.array(points)
    centre = points.mean(axis=0)
    radius = np.hypot(*(points - centre).T)
    chord = speed * dt_s / (2 * math.sin(rate * dt_s / 2))
    np.testing.assert_allclose(radius, chord, rtol=1e-3)
    assert chord == pytest.approx(speed**2 / (G * math.tan(bank)), rel=1e-4)


def test_the_wrap_gives_pi_for_minus_pi_and_every_odd_multiple():
    for k in (-3, -1, 1, 3):
        assert float(dynamics.wrap_angle(k * math.pi)) == pytest.approx(math.pi, abs=1e-12)
    angles = np.linspace(-10.0, 10.0, 101)
    wrapped = dynamics.wrap_angle(angles)
    assert np.all((wrapped > -math.pi) & (wrapped <= math.pi))
    np.testing.assert_allclose(np.cos(wrapped), np.cos(angles), atol=1e-12)
    np.testing.assert_allclose(np.sin(wrapped), np.sin(angles), atol=1e-12)


def test_the_wrap_has_the_modulos_numbers_to_the_last_bit():
    # The wrap skips the modulo where it changes nothing; Python's float modulo is the
    # reference (the C library's fmod, with the sign of the divisor).
    near = [k * math.pi for k in range(-6, 7)] + [0.0, -0.0]
    near += [math.nextafter(a, d) for a in near for d in (-math.inf, math.inf)]
    angles = np.concatenate([near, np.random.default_rng(3).uniform(-40.0, 40.0, 20000)])
    shifted = [(a + math.pi) % (2 * math.pi) - math.pi for a in angles.tolist()]
    expected = np.array([math.pi if w == -math.pi else w for w in shifted])
    wrapped = dynamics.wrap_angle(angles)
    np.testing.assert_array_equal(wrapped, expected)
    assert [float(dynamics.wrap_angle(a)) for a in near] == expected[: len(near)].tolist()


# A wind of exactly 1 m/s along one axis too (still air, both components zero, is
# tests/test_wind.py's).
@pytest.mark.parametrize(
    "wind_north, wind_east",
    [(3.0, 0.0), (0.0, -4.0), (-5.0, 6.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)],
)
def test_the_crab_heading_makes_the_ground_track_the_course(wind_north, wind_east):
    speed = 20.0
    for course in np.radians([0.0, 35.0, 90.0, 160.0, -120.0]):
        psi = dynamics.heading_for_course(course, speed, wind_north, wind_east)
        ground_north = speed * math.cos(psi) + wind_north
        ground_east = speed * math.sin(psi) + wind_east
        assert math.atan2(ground_east, ground_north) == pytest.approx(course, abs=1e-12)


def test_a_step_in_a_wind_adds_the_wind_times_dt():
    x, y, heading, bank, speed, dt_s = 10.0, -20.0, 0.3, math.radians(20.0), 18.0, 0.5
    wind_north, wind_east = 3.0, -4.0
    new_heading = heading + G * math.tan(bank) / speed * dt_s
    got = dynamics.step_pose(x, y, heading, bank, speed, dt_s, wind_north, wind_east)
    expected = (
        x + (speed * math.cos(new_heading) + wind_north) * dt_s,
        y + (speed * math.sin(new_heading) + wind_east) * dt_s,
        new_heading,
    )
    assert got == pytest.approx(expected, rel=1e-14)


def test_the_states_and_records_cannot_be_changed(scenario):
    state = dynamics.initial_state(scenario)
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.energy = 0.0
    timeline = dynamics.solar_timeline(scenario, 3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        timeline.t = np.zeros(3)
    sun, sky = timeline.sun[0], timeline.sky[0]
    power = dynamics.power_state(scenario, sun, sky, scenario.flight.start_point, 0.0, 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        power.p_in = 0.0


def test_the_departure_clock_and_day(scenario):
    departure = scenario.site.departure
    later = dynamics.departure_datetime(scenario, 90.5)
    assert later - departure == dt.timedelta(seconds=90.5)
    day = (scenario.site.date - dt.date(scenario.site.date.year, 1, 1)).days + 1
    assert dynamics.departure_day(scenario) == day
    march = replace(scenario.site, date=dt.date(2017, 3, 1))
    assert dynamics.departure_day(scenario.with_changes(site=march)) == 31 + 28 + 1


def test_the_initial_state_is_the_start_heading_and_storage(scenario):
    flight = replace(scenario.flight, start=(-40.0, 25.0), initial_heading=0.7)
    case = scenario.with_changes(flight=flight)
    state = dynamics.initial_state(case)
    assert (state.k, state.x, state.y, state.heading) == (0, -40.0, 25.0, 0.7)
    assert state.energy == scenario.aircraft.initial_energy


def _shading_tower(scenario, point):
    """One tower (index 0) standing across the ray from ``point`` toward the departure sun."""
    sun = dynamics.solar_timeline(scenario, 1).sun[0]
    north, east, up = (float(v) for v in sun.direction)
    reach = (300.0 - point[2]) / up  # along the ray to the height of the tower's centre
    centre = (point[0] + reach * north, point[1] + reach * east, 300.0)
    return Building("tower", "cylinder", centre, (40.0, 40.0, 300.0), (1.0, 1.0, 3.0))


def _wing_by_pvlib(sun, sky, heading, bank, albedo):
    """P_b, P_d, P_r on the wing (eq. 11) by pvlib's isotropic sky: the wing's up-normal is
    tilted by |phi| toward heading + 90 deg (the lowered right wing) for phi > 0."""
    import pvlib

    parts = pvlib.irradiance.get_total_irradiance(
        surface_tilt=math.degrees(bank),
        surface_azimuth=math.degrees(heading) + 90.0,
        solar_zenith=90.0 - math.degrees(float(sun.elevation)),
        solar_azimuth=math.degrees(float(sun.azimuth)),
        dni=float(sky.beam_normal),
        ghi=float(sky.global_horizontal),
        dhi=float(sky.diffuse_horizontal),
        albedo=albedo,
        model="isotropic",
    )
    return parts["poa_direct"], parts["poa_sky_diffuse"], parts["poa_ground_diffuse"]


@pytest.mark.parametrize("rule", ["paper", "diffuse", "sunlit"])
def test_the_shadow_rules_against_pvlib(scenario, rule):
    point = np.array([0.0, 0.0, scenario.flight.height])
    heading, bank = 0.4, 0.3
    buildings = () if rule == "sunlit" else (_shading_tower(scenario, point),)
    sky_rule = "paper" if rule == "sunlit" else rule
    case = scenario.with_changes(
        buildings=buildings, sky=replace(scenario.sky, shadow_rule=sky_rule)
    )
    timeline = dynamics.solar_timeline(case, 1)
    sun, sky = timeline.sun[0], timeline.sky[0]
    state = dynamics.power_state(case, sun, sky, point, heading, bank)
    beam, diffuse, reflected = _wing_by_pvlib(sun, sky, heading, bank, case.sky.albedo)
    assert beam > 0 and diffuse > 0 and reflected > 0  # the sun is up and on the wing
    if rule != "sunlit":
        assert state.shadow_caster == 0 and state.in_shadow
        beam = 0.0
        if rule == "paper":
            diffuse = reflected = 0.0
    else:
        assert state.shadow_caster == -1 and not state.in_shadow
    assert (state.beam, state.diffuse, state.reflected) == pytest.approx(
        (beam, diffuse, reflected), rel=1e-9, abs=1e-12
    )
    eta_sol_area = case.aircraft.eta_sol * case.aircraft.wing_area
    assert state.p_in == pytest.approx(eta_sol_area * (beam + diffuse + reflected), rel=1e-9)
    assert state.p_out == pytest.approx(float(energy.power_out(bank, case.aircraft)), rel=1e-14)


def test_the_power_state_reads_the_scenarios_buildings_unless_given_others(scenario):
    point = np.array([0.0, 0.0, scenario.flight.height])
    case = scenario.with_changes(buildings=(_shading_tower(scenario, point),))
    timeline = dynamics.solar_timeline(case, 1)
    sun, sky = timeline.sun[0], timeline.sky[0]
    assert dynamics.power_state(case, sun, sky, point, 0.0, 0.0).in_shadow
    empty = as_arrays(())
    assert not dynamics.power_state(case, sun, sky, point, 0.0, 0.0, empty).in_shadow
