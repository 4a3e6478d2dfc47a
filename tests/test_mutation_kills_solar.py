"""The edges of the clear sky and the wing irradiance that mutation testing found untested
(tools/results/mutation.md).

Each test holds solar.py to a reference of its own: pvlib's angle of incidence, ground-reflected
and plane-of-array irradiance, values worked by hand from eqs. 4, 9 and 11, the paper's Table 1
(rho_r = 0.2), and the documented edges (the sky is dark with the sun down, no beam from behind
a surface).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
from pvlib import irradiance

from suav_sitl import solar


def _grid(seed: int, n: int = 2000):
    """Suns above and below the horizon, headings and banks of +-89 deg (some level) [rad]."""
    rng = np.random.default_rng(seed)
    sun = solar.SunPosition(rng.uniform(-np.pi / 2, np.pi / 2, n), rng.uniform(0, 2 * np.pi, n))
    heading = rng.uniform(-np.pi, np.pi, n)
    bank = rng.uniform(-np.radians(89), np.radians(89), n)
    bank[:20] = 0.0
    return sun, heading, bank


def _pvlib_surface(heading, bank):
    """pvlib's tilt and surface azimuth [deg] of the upper wing (docs/paper-corrections.md)."""
    tilt = np.degrees(np.abs(bank))
    azimuth = np.degrees(np.where(bank > 0, heading + np.pi / 2, heading - np.pi / 2))
    return tilt, np.mod(azimuth, 360.0)


def test_the_clear_sky_and_the_wing_irradiance_cannot_be_changed():
    sun = solar.SunPosition(np.radians(40.0), np.radians(180.0))
    sky = solar.clear_sky(60, sun.elevation, 0.4, 2.2)
    wing = solar.wing_irradiance(sun, sky, 0.0, np.radians(20.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        sky.beam_normal = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        wing.total = 0.0


def test_the_wing_s_cos_incidence_is_pvlib_s_also_where_the_beam_is_zero():
    # The beam is 0 with the sun down (a dark sky) and with the sun behind the wing
    # (cos(lambda) < 0, Remark 1); cos(lambda) itself is eq. 9 everywhere.
    sun, heading, bank = _grid(11)
    sky = solar.clear_sky(60, sun.elevation, 0.4, 2.2)
    wing = solar.wing_irradiance(sun, sky, heading, bank)
    tilt, surface_azimuth = _pvlib_surface(heading, bank)
    expected = irradiance.aoi_projection(
        tilt, surface_azimuth, 90 - np.degrees(sun.elevation), np.degrees(sun.azimuth)
    )
    np.testing.assert_allclose(wing.cos_incidence, expected, atol=1e-12)
    assert (wing.beam == 0).any() and (wing.beam > 0).any()


def test_the_wing_s_cos_incidence_by_hand():
    # Sun due east at 30 deg, flying north (docs/paper-corrections.md, eq. 9's check): a right
    # bank of 60 deg faces the wing to the sun, cos(lambda) = 1 and P_b = I_b; a left bank of
    # 60 deg gives cos(lambda) = -cos(30) sin(60) + sin(30) cos(60) = -0.75 + 0.25 = -0.5, P_b = 0.
    sun = solar.SunPosition(np.radians(30.0), np.radians(90.0))
    sky = solar.ClearSky(np.array(800.0), np.array(100.0), np.array(500.0))
    wing = solar.wing_irradiance(sun, sky, 0.0, np.radians([60.0, -60.0]))
    np.testing.assert_allclose(wing.cos_incidence, [1.0, -0.5], atol=1e-12)
    np.testing.assert_allclose(wing.beam, [800.0, 0.0], atol=1e-9)


def test_the_default_albedo_is_the_paper_s_rho_r():
    # Table 1: rho_r = 0.2 (pvlib's own default is 0.25, so it is passed).
    sun, heading, bank = _grid(12, 500)
    sky = solar.clear_sky(60, sun.elevation, 0.4, 2.2)
    wing = solar.wing_irradiance(sun, sky, heading, bank)
    expected = irradiance.get_ground_diffuse(
        np.degrees(np.abs(bank)), sky.global_horizontal, albedo=0.2
    )
    np.testing.assert_allclose(wing.reflected, expected, atol=1e-9)
    # By hand: I_h = 800 W/m^2, a 60 deg bank: P_r = 0.2 * 800 * (1 - cos 60) / 2 = 40 W/m^2.
    level = solar.ClearSky(np.array(700.0), np.array(100.0), np.array(800.0))
    up = solar.SunPosition(np.radians(90.0), 0.0)
    assert float(solar.wing_irradiance(up, level, 0.0, np.radians(60.0)).reflected) == (
        pytest.approx(40.0, rel=1e-12)
    )


def test_the_global_horizontal_is_pvlib_s_level_plane_with_the_sun_below_it():
    # I_h is the irradiance on a level plane: pvlib's plane-of-array global at tilt 0, whose beam
    # is max(I_b cos(zenith), 0). A finite air mass passed in with the sun's centre just below
    # the horizon (an air mass of the upper limb, or refracted) gives a beam, but none of it
    # reaches the level plane: I_h = I_d there, never less.
    elevation = np.radians([-3.0, -0.5, 0.0, 0.5, 10.0, 45.0, 90.0])
    m = np.full(elevation.shape, 30.0)  # any finite air mass
    sky = solar.clear_sky_from_air_mass(1390.0, m, elevation, 0.4, 2.2, "paper")
    assert np.all(sky.beam_normal > 0)
    expected = irradiance.get_total_irradiance(
        0.0,
        180.0,
        90 - np.degrees(elevation),
        180.0,
        dni=sky.beam_normal,
        ghi=sky.global_horizontal,
        dhi=sky.diffuse_horizontal,
        model="isotropic",
    )["poa_global"]
    np.testing.assert_allclose(sky.global_horizontal, expected, atol=1e-9)
    np.testing.assert_array_equal(sky.global_horizontal[:3], sky.diffuse_horizontal[:3])


@pytest.mark.parametrize("model", solar.SKY_MODELS)
def test_a_dark_sky_raises_no_floating_point_warning(model):
    # Optical depths the scenario accepts (tau <= 20) can make an air-mass exponent negative;
    # by hand for tau_b 0.8, tau_d 3.2:
    #   paper (eq. 4) d = 0.202 + 0.6816 - 0.0224 - 0.91392 = -0.05272
    #   ashrae2013   ad = 0.507 + 0.164 - 0.256 - 0.4864 = -0.0714
    # With the sun down nothing of m^d is used, and no warning may come from it.
    tau_b, tau_d = 0.8, 3.2
    assert solar.air_mass_exponents(tau_b, tau_d, model)[1] < 0
    elevation = np.radians([-30.0, -0.5, 0.0, 20.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sky = solar.clear_sky(60, elevation, tau_b, tau_d, model)
    for component in (sky.beam_normal, sky.diffuse_horizontal, sky.global_horizontal):
        np.testing.assert_array_equal(component[:3], 0.0)
        assert component[3] > 0
    # Day, by hand (paper): m = 1/sin(20 deg) = 2.92380, I_d = I0 exp(-3.2 m^-0.05272).
    if model == "paper":
        i0 = 1367.0 * (1 + 0.034 * math.cos(2 * math.pi * 60 / 365.25))
        m = 1 / math.sin(math.radians(20.0))
        diffuse = i0 * math.exp(-3.2 * m**-0.05272)
        assert float(sky.diffuse_horizontal[3]) == pytest.approx(diffuse, rel=1e-9)
