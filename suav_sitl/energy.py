"""Power in and power out of the aircraft (eqs. 12-16), vectorised over bank and irradiance.

Each equation is one compiled function, a numba ufunc: compiled code (the planner's kernel,
the reference rollout and the vehicle, through :func:`power_in_of` and :func:`power_out_of`)
calls it on scalars, and numpy broadcasts it over arrays for the functions below. The
aircraft's numbers reach compiled code as one :class:`AircraftPower` record.

References
----------
.. [1] J. Wu, H. Wang, N. Li, P. Yao, Y. Huang, H. Yang, "Path planning for solar-powered UAV in
   urban environment", Neurocomputing 275 (2018) 2055-2065, :doi:`10.1016/j.neucom.2017.10.037`.
   Eqs. 12-16, as printed; C_L carries 1/cos(phi) (eq. 14). Eq. 16 is kept with the initial
   storage, E_total(t) = E_0 + integral of (P_in - P_out) dt (``docs/paper-corrections.md``).
.. [2] A. T. Klesh, P. T. Kabamba, "Solar-powered aircraft: energy-optimal path planning and
   perpetual endurance", Journal of Guidance, Control, and Dynamics 32 (4) (2009) 1320-1329,
   :doi:`10.2514/1.40139`. The source of eq. 14 and of the paper's aircraft, whose numbers the
   paper does not list.
.. [3] A. Noth, "Design of solar powered airplanes for continuous flight", doctoral thesis, Diss.
   ETH No. 18010, ETH Zurich, 2008. Sky-Sailor, the default scenario's airframe.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from suav_sitl.scenario import Aircraft
from suav_sitl.ufuncs import physics_ufunc

GRAVITY = 9.80665  # g [m s^-2]


class AircraftPower(NamedTuple):
    """The aircraft's constants of eqs. 12-14, gathered once per scenario."""

    speed: float  # V [m s^-1]
    eta_sol_area: float  # eta_sol S [m^2]
    drag_factor: float  # 0.5 rho V^2 S [N]
    cl_level: float  # C_L at zero bank, 2 m g / (rho V^2 S) [-]
    induced_factor: float  # 1 / (epsilon pi R_a) [-]
    cd0: float  # C_D0 [-]
    eta_prop: float  # [-]
    equipment_power: float  # P_E [W]


def aircraft_power(aircraft: Aircraft) -> AircraftPower:
    """The :class:`AircraftPower` record of an aircraft."""
    a = aircraft
    dynamic = a.air_density * a.speed**2 * a.wing_area  # rho V^2 S
    return AircraftPower(
        speed=a.speed,
        eta_sol_area=a.eta_sol * a.wing_area,
        drag_factor=0.5 * dynamic,
        cl_level=2 * a.mass * GRAVITY / dynamic,
        induced_factor=1.0 / (a.oswald * np.pi * a.aspect_ratio),
        cd0=a.cd0,
        eta_prop=a.eta_prop,
        equipment_power=a.equipment_power,
    )


@physics_ufunc("float64(float64, float64)")
def electric_power(wing_total, eta_sol_area):
    """P_in = eta_sol S P_UAV [W] (eq. 12) from P_UAV [W m^-2] and eta_sol S [m^2]."""
    return eta_sol_area * wing_total


@physics_ufunc("float64(float64, float64)")
def banked_lift_coefficient(bank, cl_level):
    """C_L = C_L,level / cos(phi) of a level coordinated turn (eq. 14) [-]."""
    return cl_level / math.cos(bank)


@physics_ufunc("float64(float64, float64, float64)")
def polar_drag_coefficient(lift_coefficient, cd0, induced_factor):
    """C_D = C_D0 + C_L^2 / (epsilon pi R_a) (eq. 14) [-]."""
    return cd0 + lift_coefficient * lift_coefficient * induced_factor


@physics_ufunc("float64(float64, float64, float64, float64, float64)")
def shaft_power(drag_coefficient, drag_factor, speed, eta_prop, equipment_power):
    """P_out = T V / eta_prop + P_E with T = D = 0.5 rho V^2 S C_D (eq. 14) [W]."""
    return drag_factor * drag_coefficient * speed / eta_prop + equipment_power


@numba.njit(cache=True, inline="always")
def power_in_of(wing_total: float, c: AircraftPower) -> float:
    """P_in [W] (eq. 12) for the aircraft ``c`` (any record with AircraftPower's fields)."""
    return electric_power(wing_total, c.eta_sol_area)


@numba.njit(cache=True, inline="always")
def power_out_of(bank: float, c: AircraftPower) -> float:
    """P_out [W] (eq. 14) at bank [rad] for the aircraft ``c`` (any record with its fields)."""
    lift = banked_lift_coefficient(bank, c.cl_level)
    drag = polar_drag_coefficient(lift, c.cd0, c.induced_factor)
    return shaft_power(drag, c.drag_factor, c.speed, c.eta_prop, c.equipment_power)


@numba.njit(cache=True, inline="always")
def stored_energy(energy: float, p_in: float, p_out: float, dt: float) -> float:
    """E_total(t + dT) = E_total(t) + (P_in - P_out) dT [J] (eq. 16, one step)."""
    return energy + (p_in - p_out) * dt


def power_in(wing_total: np.ndarray, aircraft: Aircraft) -> np.ndarray:
    """Electric power from the cells, P_in = eta_sol S P_UAV [W] (eq. 12).

    ``wing_total`` is P_UAV [W m^-2], already 0 (or the diffuse part) in shadow.
    """
    return electric_power(wing_total, aircraft_power(aircraft).eta_sol_area)


def lift_coefficient(bank: np.ndarray, aircraft: Aircraft) -> np.ndarray:
    """C_L = 2 m g / (rho V^2 S cos(phi)) of a level coordinated turn (eq. 14)."""
    return banked_lift_coefficient(bank, aircraft_power(aircraft).cl_level)


def drag_coefficient(bank: np.ndarray, aircraft: Aircraft) -> np.ndarray:
    """C_D = C_D0 + C_L^2 / (epsilon pi R_a) (eq. 14)."""
    c = aircraft_power(aircraft)
    return polar_drag_coefficient(lift_coefficient(bank, aircraft), c.cd0, c.induced_factor)


def power_out(bank: np.ndarray, aircraft: Aircraft) -> np.ndarray:
    """Consumed power P_out = T V / eta_prop + P_E with T = D [W] (eq. 14).

    Banking costs lift (C_L grows as 1/cos(phi)) and therefore induced drag.
    """
    c = aircraft_power(aircraft)
    drag = drag_coefficient(bank, aircraft)
    return shaft_power(drag, c.drag_factor, c.speed, c.eta_prop, c.equipment_power)
