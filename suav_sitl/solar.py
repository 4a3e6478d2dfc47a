"""Sun position, ASHRAE clear-sky irradiance and irradiance on a banked wing (eqs. 3-11 [1]_).

Frames follow ``docs/paper-corrections.md#frames-and-units``: x north, y east, z up; azimuth
clockwise from north; heading from north toward east; bank positive with the right wing
down. Angles are radians.

Two sun models:
- ``paper``: eq. 5 with the corrected azimuth, on local *solar* time (no longitude correction,
  no equation of time). The hour angle is H = 15 deg (t_solar - 12 h); the paper's
  omega = 0.2618 (12 - t) equals -H.
- ``spa``: NREL's solar position algorithm [5]_ from pvlib, for a timezone-aware time.

Two clear-sky models:
- ``paper``: eqs. 3-4 as printed (ASHRAE 2009 air-mass exponents [2]_ [3]_,
  m = 1/sin(alpha_e)).
- ``ashrae2013``: ASHRAE Handbook of Fundamentals 2013 (Gueymard & Thevenard, RP-1613)
  [2]_ [4]_, with the Kasten-Young air mass [6]_.

References
----------
.. [1] J. Wu, H. Wang, N. Li, P. Yao, Y. Huang, H. Yang, "Path planning for solar-powered UAV in
   urban environment", Neurocomputing 275 (2018) 2055-2065, :doi:`10.1016/j.neucom.2017.10.037`.
   Eqs. 3-11. Readings, each explained in ``docs/paper-corrections.md``: I_b of eq. 4 is the beam
   normal and I_d the diffuse horizontal irradiance, and I0 = 1367 W m^-2; the azimuth formula of
   eq. 5 is replaced by atan2 of the sun vector, its omega = 0.2618 (12 - t) is -H, and t is local
   solar time; eq. 9 is used as printed (it equals pvlib's ``aoi_projection``); eq. 11 is the
   isotropic-sky transposition, with the beam 0 when cos(lambda) < 0.
.. [2] ASHRAE, "ASHRAE Handbook - Fundamentals", chapter 14, Climatic Design Information, ASHRAE,
   Atlanta, 2009 and 2013 editions.
.. [3] C. A. Gueymard, D. Thevenard, "Monthly average clear-sky broadband irradiance database for
   worldwide solar heat gain and building cooling load calculations", Solar Energy 83 (11) (2009)
   1998-2018. The model of the 2009 Handbook, whose air-mass exponents eq. 4 prints.
.. [4] C. A. Gueymard, D. Thevenard, "Revising ASHRAE climatic data for design and standards - Part
   II: Clear-sky solar radiation model (1613-RP)", ASHRAE Transactions 119 (2) (2013) 194-209. The
   model of the 2013 Handbook: its exponents, E0 = 1367 (1 + 0.033 cos(360 deg (n - 3) / 365)) and
   the air mass of [6]; its optical depths go only with its own exponents.
.. [5] I. Reda, A. Andreas, "Solar position algorithm for solar radiation applications", Solar
   Energy 76 (5) (2004) 577-589, :doi:`10.1016/j.solener.2003.12.003`. Used through
   ``pvlib.solarposition.get_solarposition(..., method="nrel_numpy")``.
.. [6] F. Kasten, A. T. Young, "Revised optical air mass tables and approximation formula", Applied
   Optics 28 (22) (1989) 4735-4738, :doi:`10.1364/AO.28.004735`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from suav_sitl.sun import (  # noqa: F401 - the sun position, re-exported
    SUN_MODELS,
    SunPosition,
    declination,
    hour_angle,
    sun_position,
    sun_position_solar_time,
)
from suav_sitl.ufuncs import physics_ufunc

SKY_MODELS = ("paper", "ashrae2013")
SOLAR_CONSTANT = 1367.0  # I_0 [W m^-2], the value ASHRAE uses; the paper gives none


@dataclass(frozen=True)
class ClearSky:
    """Clear-sky irradiance components [W m^-2] (eqs. 3-4)."""

    beam_normal: np.ndarray  # I_b, on a surface facing the sun
    diffuse_horizontal: np.ndarray  # I_d
    global_horizontal: np.ndarray  # I_h = I_b sin(alpha_e) + I_d

    def __getitem__(self, index) -> ClearSky:
        return ClearSky(
            np.asarray(self.beam_normal)[index],
            np.asarray(self.diffuse_horizontal)[index],
            np.asarray(self.global_horizontal)[index],
        )


@dataclass(frozen=True)
class WingIrradiance:
    """Irradiance on the upper wing surface (eqs. 9 and 11)."""

    cos_incidence: np.ndarray  # cos(lambda) [-]
    beam: np.ndarray  # P_b [W m^-2]
    diffuse: np.ndarray  # P_d [W m^-2]
    reflected: np.ndarray  # P_r [W m^-2]
    total: np.ndarray  # P_UAV [W m^-2]


# ---------------------------------------------------------------------------------------------
# Clear sky
# ---------------------------------------------------------------------------------------------


def extraterrestrial_irradiance(day_of_year: np.ndarray, model: str = "paper") -> np.ndarray:
    """Extraterrestrial normal irradiance [W m^-2].

    ``paper``: eq. 3, I = I0 (1 + 0.034 cos(2 pi n / 365.25)).
    ``ashrae2013``: E0 = 1367 (1 + 0.033 cos(2 pi (n - 3) / 365)).
    """
    n = np.asarray(day_of_year, dtype=float)
    if model == "paper":
        return SOLAR_CONSTANT * (1 + 0.034 * np.cos(2 * np.pi * n / 365.25))
    return SOLAR_CONSTANT * (1 + 0.033 * np.cos(2 * np.pi * (n - 3) / 365))


def air_mass(elevation: np.ndarray, model: str = "paper") -> np.ndarray:
    """Relative air mass m [-]; NaN with the sun at or below the horizon.

    ``paper``: m = 1/sin(alpha_e) (eq. 4). ``ashrae2013``: Kasten & Young 1989,
    m = 1/(sin b + 0.50572 (6.07995 + b)^-1.6364), b the elevation in degrees.
    """
    elevation = np.asarray(elevation, dtype=float)
    up = elevation > 0
    safe = np.where(up, elevation, np.pi / 2)
    if model == "paper":
        m = 1.0 / np.sin(safe)
    else:
        b = np.degrees(safe)
        m = 1.0 / (np.sin(safe) + 0.50572 * (6.07995 + b) ** -1.6364)
    return np.where(up, m, np.nan)


def air_mass_exponents(tau_b: float, tau_d: float, model: str = "paper") -> tuple[float, float]:
    """Beam and diffuse air-mass exponents (eq. 4's b and d; ASHRAE 2013's ab and ad)."""
    if model == "paper":
        ab = 1.219 - 0.043 * tau_b - 0.151 * tau_d - 0.204 * tau_b * tau_d
        ad = 0.202 + 0.852 * tau_b - 0.007 * tau_d - 0.357 * tau_b * tau_d
    else:
        ab = 1.454 - 0.406 * tau_b - 0.268 * tau_d + 0.021 * tau_b * tau_d
        ad = 0.507 + 0.205 * tau_b - 0.080 * tau_d - 0.190 * tau_b * tau_d
    return ab, ad


def clear_sky_from_air_mass(
    extraterrestrial: np.ndarray, m: np.ndarray, elevation: np.ndarray, tau_b, tau_d, model
) -> ClearSky:
    """ASHRAE clear sky given E0 and m: Eb = E0 exp(-tau_b m^ab), Ed = E0 exp(-tau_d m^ad)."""
    ab, ad = air_mass_exponents(tau_b, tau_d, model)
    up = np.isfinite(m)
    m = np.where(up, m, 1.0)
    beam = np.where(up, extraterrestrial * np.exp(-tau_b * m**ab), 0.0)
    diffuse = np.where(up, extraterrestrial * np.exp(-tau_d * m**ad), 0.0)
    global_h = beam * np.sin(np.maximum(elevation, 0.0)) + diffuse
    return ClearSky(beam, diffuse, global_h)


def clear_sky(
    day_of_year: np.ndarray,
    elevation: np.ndarray,
    tau_b: float,
    tau_d: float,
    model: str = "paper",
) -> ClearSky:
    """ASHRAE clear-sky beam normal, diffuse and global horizontal irradiance (eqs. 3-4).

    Parameters
    ----------
    day_of_year : array_like
        n_day, 1 on 1 January.
    elevation : array_like
        Sun elevation alpha_e [rad]. At or below the horizon every component is 0.
    tau_b, tau_d : float
        Beam and diffuse optical depths [-] of the same handbook edition as ``model``.
    model : {"paper", "ashrae2013"}

    Returns
    -------
    ClearSky
        beam_normal I_b, diffuse_horizontal I_d, global_horizontal I_h [W m^-2].
    """
    if model not in SKY_MODELS:
        raise ValueError(f"unknown sky model {model!r}; use one of {', '.join(SKY_MODELS)}")
    elevation = np.asarray(elevation, dtype=float)
    e0 = extraterrestrial_irradiance(day_of_year, model)
    return clear_sky_from_air_mass(e0, air_mass(elevation, model), elevation, tau_b, tau_d, model)


# ---------------------------------------------------------------------------------------------
# Wing
# ---------------------------------------------------------------------------------------------


@physics_ufunc("float64(float64, float64, float64, float64, float64)")
def cos_incidence_of(sun_north, sun_east, sun_up, heading, bank):
    """cos(lambda) of eq. 9 from the unit vector toward the sun (north, east, up) [-].

    cos(lambda) = (s_E cos(psi) - s_N sin(psi)) sin(phi) + s_U cos(phi), which is eq. 9 with
    s = (cos(ae) cos(az), cos(ae) sin(az), sin(ae)): the sun on the wing's up-normal with the
    flight path angle theta = 0. Heading and bank [rad].
    """
    return (sun_east * math.cos(heading) - sun_north * math.sin(heading)) * math.sin(
        bank
    ) + sun_up * math.cos(bank)


@physics_ufunc("float64(float64, float64)")
def beam_on_wing(beam_normal, cos_lambda):
    """P_b = I_b cos(lambda), or 0 when cos(lambda) < 0 (eq. 11, Remark 1) [W m^-2]."""
    return beam_normal * cos_lambda if cos_lambda >= 0 else 0.0


@physics_ufunc("float64(float64, float64)")
def diffuse_on_wing(diffuse_horizontal, bank):
    """P_d = I_d (1 + cos(phi)) / 2, the isotropic sky seen by the tilted wing (eq. 11)."""
    return diffuse_horizontal * (1 + math.cos(bank)) / 2


@physics_ufunc("float64(float64, float64, float64)")
def reflected_on_wing(global_horizontal, bank, albedo):
    """P_r = rho_r I_h (1 - cos(phi)) / 2, the ground-reflected light on the wing (eq. 11)."""
    return albedo * global_horizontal * (1 - math.cos(bank)) / 2


def cos_incidence(sun: SunPosition, heading: np.ndarray, bank: np.ndarray) -> np.ndarray:
    """cos(lambda) of eq. 9: the sun vector on the wing's up-normal (theta = 0).

    cos(lambda) = cos(ae) sin(az) cos(psi) sin(phi) - cos(ae) cos(az) sin(psi) sin(phi)
                  + sin(ae) cos(phi)

    Broadcasts the sun's arrays against heading and bank [rad]; see :func:`cos_incidence_of`.
    """
    direction = sun.direction
    return cos_incidence_of(direction[..., 0], direction[..., 1], direction[..., 2], heading, bank)


def wing_irradiance(
    sun: SunPosition,
    sky: ClearSky,
    heading: np.ndarray,
    bank: np.ndarray,
    albedo: float = 0.2,
) -> WingIrradiance:
    """Irradiance on the upper wing surface of a banked aircraft (eqs. 9 and 11).

    Parameters
    ----------
    sun : SunPosition
        Elevation and azimuth [rad]; azimuth clockwise from north.
    sky : ClearSky
        Beam normal, diffuse horizontal and global horizontal irradiance [W m^-2].
    heading, bank : array_like
        Heading from north toward east, and bank, right wing down positive [rad].
    albedo : float
        Ground reflection factor rho_r [-].

    Returns
    -------
    WingIrradiance
        cos_incidence [-]; beam, diffuse, reflected and total [W m^-2], each broadcast to the
        shape of heading and bank. The beam term is 0 when cos(lambda) < 0 (Remark 1).
    """
    cos_lambda = cos_incidence(sun, heading, bank)
    beam = beam_on_wing(sky.beam_normal, cos_lambda)
    diffuse = diffuse_on_wing(sky.diffuse_horizontal, bank)
    reflected = reflected_on_wing(sky.global_horizontal, bank, albedo)
    beam, diffuse, reflected = np.broadcast_arrays(beam, diffuse, reflected)
    return WingIrradiance(
        cos_lambda + 0 * beam, beam, diffuse, reflected, beam + diffuse + reflected
    )
