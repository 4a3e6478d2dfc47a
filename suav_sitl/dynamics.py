"""The aircraft's physics along a flight: 3-DOF turn dynamics and the power balance per step.

The planner's rollout and the SITL vehicle both call these functions, so planned and flown
energy agree by construction. Step k of a flight happens at t_k = k * dT after departure;
the sun and sky are evaluated at exactly those times.

References
----------
.. [1] J. Wu, H. Wang, N. Li, P. Yao, Y. Huang, H. Yang, "Path planning for solar-powered UAV in
   urban environment", Neurocomputing 275 (2018) 2055-2065, :doi:`10.1016/j.neucom.2017.10.037`.
   Eq. 2 with the speed restored, psi_dot = g tan(phi) / V (printed without V); the helpers of eqs.
   28-30: the wrap into (-pi, pi] of Remark 3, phi = atan(V psi_dot / g) for eq. 29 and the clamp
   of eq. 30 on |phi|; the shadow rule of section 2.3.3 (step 3) in :func:`power_state`. See
   ``docs/paper-corrections.md``.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
import pandas as pd

from suav_sitl import energy, flight_record, solar
from suav_sitl.buildings import BuildingArrays, as_arrays
from suav_sitl.scenario import Scenario
from suav_sitl.shadow import NO_SHADOW, caster_of_point
from suav_sitl.ufuncs import physics_ufunc
from suav_sitl.wind.field import WindSample, WindTimeline, steady_sample

GRAVITY = energy.GRAVITY


@physics_ufunc("float64(float64, float64)")
def turn_rate(bank, speed):
    """Heading rate of a level coordinated turn, psi_dot = g tan(phi) / V [rad/s] (eq. 2)."""
    return GRAVITY * math.tan(bank) / speed


@physics_ufunc("float64(float64, float64)")
def turn_radius(bank, speed):
    """Radius of a level coordinated turn, R = V / psi_dot = V^2 / (g tan(phi)) [m] (eq. 2)."""
    return speed**2 / (GRAVITY * math.tan(bank))


@physics_ufunc("float64(float64, float64)")
def bank_for_turn_rate(rate, speed):
    """Bank that flies a heading rate, phi = atan(V psi_dot / g) [rad] (eq. 29)."""
    return math.atan(speed * rate / GRAVITY)


@physics_ufunc("float64(float64)")
def wrap_angle(angle):
    """Wrap an angle difference into (-pi, pi] (Remark 3)."""
    shifted = angle + math.pi
    # Only outside (0, 2 pi) does the modulo change the number: inside, a step's turn, the
    # compiled code skips the C library's fmod, 2-3 % of a rollout's time.
    if not 0.0 < shifted < 2 * math.pi:
        shifted = shifted % (2 * math.pi)
    wrapped = shifted - math.pi
    return math.pi if wrapped == -math.pi else wrapped


@physics_ufunc("float64(float64, float64)")
def clamp_bank(bank, max_bank):
    """Restrain a bank command to |phi| <= phi_max (eq. 30)."""
    return min(max(bank, -max_bank), max_bank)


@numba.njit(cache=True, inline="always")
def restrained_bank(heading, heading_command, speed, dt_s, max_bank):
    """The bank phi_a that turns toward ``heading_command`` within the limit (eqs. 28-30).

    psi_dot_c = wrap(psi_c - psi) / dT (eq. 28), phi_c = atan(V psi_dot_c / g) (eq. 29),
    clamped to |phi| <= phi_max (eq. 30). Angles [rad], speed [m/s], dT [s].
    """
    rate = wrap_angle(heading_command - heading) / dt_s
    return clamp_bank(bank_for_turn_rate(rate, speed), max_bank)


@numba.njit(cache=True, inline="always")
def heading_for_course(course, speed, wind_north, wind_east):
    """The heading [rad] whose ground track is ``course`` [rad] in a wind: the wind triangle.

    The air velocity V (cos psi, sin psi) plus the wind w must point along the course chi, so
    V sin(psi - chi) cancels the crosswind w_x = -w_N sin chi + w_E cos chi (positive to the
    right of the track): psi = chi - asin(w_x / V), the crab angle. In still air psi = chi.
    Speed and wind [m/s]; the crosswind must stay below the airspeed.
    """
    if wind_north == 0.0 and wind_east == 0.0:
        return course  # still air: no crab angle, and no sine, cosine and arcsine a step
    crosswind = -wind_north * math.sin(course) + wind_east * math.cos(course)
    return course - math.asin(crosswind / speed)


@numba.njit(cache=True, inline="always")
def step_pose(x, y, heading, bank, speed, dt_s, wind_north, wind_east):
    """One step of the discretised 3-DOF model (eq. 2, with the speed restored), in a wind.

    psi(t+1) = psi(t) + g tan(phi(t)) / V dT;  x(t+1) = x(t) + (V cos(psi(t+1)) + w_N) dT;
    y(t+1) = y(t) + (V sin(psi(t+1)) + w_E) dT. V is the airspeed along the heading, and the
    wind (w_N, w_E) [m/s] carries the aircraft over the ground; in still air this is eq. 2.
    Scalars; returns (x, y, heading) [m, m, rad].
    """
    new_heading = heading + turn_rate(bank, speed) * dt_s
    return (
        x + speed * math.cos(new_heading) * dt_s + wind_north * dt_s,
        y + speed * math.sin(new_heading) * dt_s + wind_east * dt_s,
        new_heading,
    )


#: The scenario's numbers that one step of the physics needs, for compiled code: the
#: aircraft's :class:`suav_sitl.energy.AircraftPower` fields, then dT [s], the flight height
#: h_0 [m], phi_max [rad], the albedo rho_r [-], the shadow rule (whether the diffuse and
#: reflected terms are kept in shadow) and the steady wind's velocity (north, east) [m/s].
#: One flat record: numba's parallel loops take flat named tuples, not nested ones.
StepConstants = NamedTuple(
    "StepConstants",
    [
        *energy.AircraftPower.__annotations__.items(),
        ("dt", float),
        ("height", float),
        ("max_bank", float),
        ("albedo", float),
        ("diffuse_in_shadow", bool),
        ("wind_north", float),
        ("wind_east", float),
    ],
)


def step_constants(scenario: Scenario) -> StepConstants:
    """The :class:`StepConstants` of a scenario."""
    return StepConstants(
        **energy.aircraft_power(scenario.aircraft)._asdict(),
        dt=scenario.flight.dt,
        height=scenario.flight.height,
        max_bank=scenario.aircraft.max_bank,
        albedo=scenario.sky.albedo,
        diffuse_in_shadow=scenario.sky.shadow_rule == "diffuse",
        wind_north=scenario.wind.north,
        wind_east=scenario.wind.east,
    )


@numba.njit(cache=True, inline="always")
def step_power(
    x,
    y,
    z,
    heading,
    bank,
    sun_north,
    sun_east,
    sun_up,
    beam_normal,
    diffuse_horizontal,
    global_horizontal,
    geometry,
    c,
):
    """The power balance of one step (eqs. 9-14 and section 2.3.3).

    At (x, y, z) [m] with heading and bank [rad], under the sun (unit vector toward it) and
    the clear sky [W m^-2]. In a building's shadow the ``paper`` rule sets P_in = 0 (section
    2.3.3, step 3); the ``diffuse`` rule (``c.diffuse_in_shadow``) keeps the diffuse and
    reflected terms and drops only the beam.

    Returns (shadow caster or -1, cos(lambda), P_b, P_d, P_r [W m^-2], P_in, P_out [W]).
    """
    caster = caster_of_point(x, y, z, sun_north, sun_east, sun_up, geometry)
    cos_lambda = solar.cos_incidence_of(sun_north, sun_east, sun_up, heading, bank)
    beam = solar.beam_on_wing(beam_normal, cos_lambda)
    diffuse = solar.diffuse_on_wing(diffuse_horizontal, bank)
    reflected = solar.reflected_on_wing(global_horizontal, bank, c.albedo)
    if caster >= 0:
        beam = 0.0
        if not c.diffuse_in_shadow:
            diffuse = 0.0
            reflected = 0.0
    p_in = energy.power_in_of(beam + diffuse + reflected, c)
    p_out = energy.power_out_of(bank, c)
    return caster, cos_lambda, beam, diffuse, reflected, p_in, p_out


@dataclass(frozen=True)
class SolarTimeline:
    """Sun and clear sky at the step times t_k = k dT of a flight."""

    t: np.ndarray  # [s] since departure
    sun: solar.SunPosition
    sky: solar.ClearSky

    def __len__(self) -> int:
        return len(self.t)

    @property
    def track(self) -> SkyTrack:
        """The sun and sky as one :class:`SkyTrack` record for compiled code."""
        direction = np.asarray(self.sun.direction, dtype=float)
        return SkyTrack(
            np.ascontiguousarray(direction[:, 0]),
            np.ascontiguousarray(direction[:, 1]),
            np.ascontiguousarray(direction[:, 2]),
            np.asarray(self.sky.beam_normal, dtype=float),
            np.asarray(self.sky.diffuse_horizontal, dtype=float),
            np.asarray(self.sky.global_horizontal, dtype=float),
        )


class SkyTrack(NamedTuple):
    """Sun and sky at the step times, arrays of shape (n,), for compiled code."""

    sun_north: np.ndarray  # unit vector toward the sun [-]
    sun_east: np.ndarray
    sun_up: np.ndarray
    beam_normal: np.ndarray  # I_b [W m^-2]
    diffuse_horizontal: np.ndarray  # I_d [W m^-2]
    global_horizontal: np.ndarray  # I_h [W m^-2]


def sun_and_sky(scenario: Scenario, t: np.ndarray) -> tuple[solar.SunPosition, solar.ClearSky]:
    """Sun position and clear sky at ``t`` seconds after the scenario's departure."""
    site, sky = scenario.site, scenario.sky
    t = np.atleast_1d(np.asarray(t, dtype=float))
    departure = pd.Timestamp(site.departure)
    times = departure + pd.to_timedelta(t, unit="s")
    sun = solar.sun_position(times, site.latitude_deg, site.longitude_deg, model=site.clock)
    day = times.day_of_year.to_numpy()
    clear = solar.clear_sky(day, sun.elevation, sky.tau_b, sky.tau_d, model=sky.model)
    return sun, clear


def solar_timeline(scenario: Scenario, n_steps: int) -> SolarTimeline:
    """Sun and sky for steps k = 0 .. n_steps - 1 (t_k = k dT)."""
    t = np.arange(n_steps) * scenario.flight.dt
    sun, clear = sun_and_sky(scenario, t)
    return SolarTimeline(t, sun, clear)


def departure_day(scenario: Scenario) -> int:
    """Day of year of the departure (1 on 1 January)."""
    return scenario.site.date.timetuple().tm_yday


@dataclass(frozen=True)
class PowerState:
    """The energy balance of one sample (eqs. 9-14 and section 2.3.3)."""

    cos_incidence: float  # [-]
    beam: float  # P_b on the wing [W m^-2], after shadow
    diffuse: float  # P_d [W m^-2], after shadow
    reflected: float  # P_r [W m^-2], after shadow
    shadow_caster: int  # building index, -1 when sunlit
    p_in: float  # [W]
    p_out: float  # [W]

    @property
    def in_shadow(self) -> bool:
        return self.shadow_caster != NO_SHADOW


def power_state(
    scenario: Scenario,
    sun: solar.SunPosition,
    sky: solar.ClearSky,
    position: np.ndarray,
    heading: float,
    bank: float,
    buildings: BuildingArrays | None = None,
) -> PowerState:
    """Power in and out for an aircraft at ``position`` (3,) [m] with heading and bank [rad].

    ``sun`` and ``sky`` are scalars for this instant; see :func:`step_power`.
    """
    arrays = as_arrays(scenario.buildings) if buildings is None else buildings
    sun_north, sun_east, sun_up = (float(v) for v in sun.direction)
    x, y, z = (float(v) for v in position)
    caster, cos_lambda, beam, diffuse, reflected, p_in, p_out = step_power(
        x,
        y,
        z,
        float(heading),
        float(bank),
        sun_north,
        sun_east,
        sun_up,
        float(sky.beam_normal),
        float(sky.diffuse_horizontal),
        float(sky.global_horizontal),
        arrays.geometry,
        step_constants(scenario),
    )
    return PowerState(cos_lambda, beam, diffuse, reflected, caster, p_in, p_out)


def departure_datetime(scenario: Scenario, t: float) -> dt.datetime:
    """Wall-clock (or solar-clock) time of ``t`` seconds into the flight."""
    return scenario.site.departure + dt.timedelta(seconds=float(t))


@dataclass(frozen=True)
class AircraftState:
    """State at step k: position (height fixed by the scenario), heading and stored energy."""

    k: int
    x: float  # [m] north
    y: float  # [m] east
    heading: float  # [rad]
    energy: float  # E_total(t_k) [J]

    def time(self, dt_s: float) -> float:
        """t_k = k dT [s]."""
        return self.k * dt_s


def initial_state(scenario: Scenario) -> AircraftState:
    """The state at departure: the start point, the initial heading, the initial storage."""
    flight = scenario.flight
    return AircraftState(
        0, flight.start[0], flight.start[1], flight.heading0, scenario.aircraft.initial_energy
    )


def sample(
    scenario: Scenario,
    state: AircraftState,
    bank: float,
    sun: solar.SunPosition,
    sky: solar.ClearSky,
    buildings: BuildingArrays | None = None,
    wind: WindSample | None = None,
) -> dict[str, float]:
    """One flight record (the fields of ``flight_record.FIELDS``) at ``state``, flying ``bank``
    in ``wind`` (default: the scenario's steady wind)."""
    z = scenario.flight.height
    power = power_state(scenario, sun, sky, (state.x, state.y, z), state.heading, bank, buildings)
    wind = steady_sample(scenario.wind) if wind is None else wind
    return {
        "t": state.time(scenario.flight.dt),
        "x": state.x,
        "y": state.y,
        "z": z,
        "heading": state.heading,
        "bank": bank,
        "sun_elevation": float(sun.elevation),
        "sun_azimuth": float(sun.azimuth),
        "cos_incidence": float(power.cos_incidence),
        "beam": float(power.beam),
        "diffuse": float(power.diffuse),
        "reflected": float(power.reflected),
        "shadow": bool(power.in_shadow),
        "shadow_caster": int(power.shadow_caster),
        "p_in": float(power.p_in),
        "p_out": float(power.p_out),
        "energy": state.energy,
        **wind._asdict(),
    }


def advance(scenario: Scenario, state: AircraftState, record: dict) -> AircraftState:
    """Fly one step dT from ``state`` as ``record`` says: its bank and wind for the pose
    (eq. 2, :func:`step_pose`), E += (P_in - P_out) dT (eq. 16)."""
    dt_s, speed = scenario.flight.dt, scenario.aircraft.speed
    x, y, heading = step_pose(
        state.x,
        state.y,
        state.heading,
        record["bank"],
        speed,
        dt_s,
        record["wind_north"],
        record["wind_east"],
    )
    energy_next = energy.stored_energy(state.energy, record["p_in"], record["p_out"], dt_s)
    return AircraftState(state.k + 1, float(x), float(y), float(heading), float(energy_next))


def fly_step(
    scenario: Scenario,
    state: AircraftState,
    bank: float,
    sun: solar.SunPosition,
    sky: solar.ClearSky,
    buildings: BuildingArrays | None = None,
    wind: WindSample | None = None,
) -> tuple[dict[str, float], AircraftState]:
    """One step dT at ``bank`` from ``state`` in ``wind`` (default: the scenario's steady
    wind): its flight record, and the state after it."""
    record = sample(scenario, state, bank, sun, sky, buildings, wind)
    return record, advance(scenario, state, record)


def fly_banks(scenario: Scenario, banks: np.ndarray) -> dict[str, np.ndarray]:
    """Fly a bank sequence from the scenario's start in the scenario's wind (turbulence and
    gust included, as the SITL vehicle flies it); one record per step plus the last.

    Each bank is clamped to phi_max. The final record carries bank 0 (nothing more is
    flown). Returns arrays keyed like ``flight_record.FIELDS``.
    """
    banks = np.asarray(banks, dtype=float)
    timeline = solar_timeline(scenario, len(banks) + 1)
    winds = WindTimeline(scenario)
    arrays = as_arrays(scenario.buildings)
    state = initial_state(scenario)
    records = []
    for k, command in enumerate(banks):
        bank = float(clamp_bank(command, scenario.aircraft.max_bank))
        record, state = fly_step(
            scenario, state, bank, timeline.sun[k], timeline.sky[k], arrays, winds.at(k)
        )
        records.append(record)
    k = len(banks)
    records.append(
        sample(scenario, state, 0.0, timeline.sun[k], timeline.sky[k], arrays, winds.at(k))
    )
    return flight_record.stack(records)
