"""Scenario files: the site, the sky, the aircraft, the flight, the buildings and planner defaults.

A scenario is a TOML file (see ``scenarios/default.toml`` for the annotated default). Loading
validates every field through :class:`~suav_sitl.inputs.Reader` and raises
:class:`ScenarioError` naming the file, the field's path (e.g. ``buildings[3].axes``) and the
problem. Angles are degrees in the file and radians in the dataclasses; every other quantity
is SI. The package ships scenarios by name (``scenarios/<name>.toml``, see
:func:`embedded_scenario_names`); an imported city may keep its buildings' original outlines
as ``[[footprints]]`` beside the superquadrics the planner avoids.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from suav_sitl import limits
from suav_sitl.errors import UserError
from suav_sitl.inputs import (
    Reader,
    at_least,
    at_most,
    fail,
    non_negative,
    parse_toml,
    positive,
    read_text,
    unique_names,
)
from suav_sitl.scenarios import EMBEDDED_PACKAGE, embedded_scenario_names
from suav_sitl.wind.turbulence import LOW_ALTITUDE_CEILING, TURBULENCE_LEVELS

CLOCK_MODELS = ("paper", "spa")
SKY_MODELS = ("paper", "ashrae2013")
SHADOW_RULES = ("paper", "diffuse")
BUILDING_KINDS = ("cuboid", "cylinder", "superquadric")
#: Shape exponents (d, e, f) of eq. 1 that the shorthand kinds stand for.
KIND_EXPONENTS = {"cuboid": (3.0, 3.0, 3.0), "cylinder": (1.0, 1.0, 3.0)}
DEFAULT_SCENARIO_NAME = "default.toml"


class ScenarioError(UserError):
    """A scenario file that cannot be used: names the file, the field path and the problem.

    A :class:`~suav_sitl.errors.UserError`, hence also a ``ValueError``."""


@dataclass(frozen=True)
class Site:
    """Where and when the flight departs."""

    latitude: float  # [rad]
    longitude: float  # [rad], east positive
    date: dt.date
    local_time: dt.time
    clock: str  # "paper": local solar time; "spa": civil clock in `timezone`
    timezone: str | None = None

    @property
    def latitude_deg(self) -> float:
        return math.degrees(self.latitude)

    @property
    def longitude_deg(self) -> float:
        return math.degrees(self.longitude)

    @property
    def departure(self) -> dt.datetime:
        """Departure time: naive local solar time (``paper``) or timezone-aware (``spa``)."""
        when = dt.datetime.combine(self.date, self.local_time)
        if self.clock == "spa":
            from zoneinfo import ZoneInfo

            when = when.replace(tzinfo=ZoneInfo(self.timezone))
        return when


@dataclass(frozen=True)
class Sky:
    """Clear-sky model and its optical depths (eqs. 3-4), ground albedo and the shadow rule."""

    model: str
    tau_b: float  # beam optical depth [-]
    tau_d: float  # diffuse optical depth [-]
    albedo: float  # ground reflection factor rho_r [-]
    shadow_rule: str = "paper"  # "paper": P_in = 0 in shadow; "diffuse": keep diffuse + reflected


@dataclass(frozen=True)
class Aircraft:
    """Airframe, propulsion and solar-cell parameters for eqs. 12-14."""

    mass: float  # [kg]
    wing_area: float  # S [m^2], also the cell area of eq. 12
    aspect_ratio: float  # R_a [-]
    oswald: float  # epsilon [-]
    cd0: float  # C_D0 [-]
    eta_prop: float  # [-]
    eta_sol: float  # [-]
    equipment_power: float  # P_E [W]
    air_density: float  # rho [kg m^-3]
    speed: float  # V [m s^-1]
    max_bank: float  # phi_max [rad]
    initial_energy: float  # E_total(0) [J]


@dataclass(frozen=True)
class Flight:
    """Start, goal and the time step of the level flight."""

    start: tuple[float, float]  # (x north, y east) [m]
    goal: tuple[float, float]  # [m]
    height: float  # h_0 [m]
    dt: float  # Delta T [s]
    arrival_radius: float  # [m], Remark 5
    initial_heading: float | None = None  # [rad]; None: toward the goal
    step_cap_factor: float = 4.0  # the rollout gives up after this many straight-line times

    @property
    def start_point(self) -> np.ndarray:
        return np.array([self.start[0], self.start[1], self.height])

    @property
    def goal_point(self) -> np.ndarray:
        return np.array([self.goal[0], self.goal[1], self.height])

    @property
    def heading0(self) -> float:
        """Initial heading [rad]: as given, else the bearing from start to goal."""
        if self.initial_heading is not None:
            return self.initial_heading
        return math.atan2(self.goal[1] - self.start[1], self.goal[0] - self.start[0])

    def max_steps(self, speed: float) -> int:
        """Step cap: ``step_cap_factor`` times the straight-line flight time."""
        distance = math.dist(self.start, self.goal)
        return int(math.ceil(self.step_cap_factor * distance / (speed * self.dt)))


@dataclass(frozen=True)
class Gust:
    """A discrete 1-cosine gust (see :mod:`suav_sitl.wind.gust`), blowing horizontally."""

    amplitude: float  # peak speed [m/s]
    length: float  # distance [m] the aircraft flies through it
    start: float  # [s] after departure
    direction: float  # where it blows from [rad], clockwise from north


@dataclass(frozen=True)
class Wind:
    """The air the aircraft flies in: a steady wind, Dryden turbulence and a gust.

    ``direction`` is meteorological: where the wind blows *from*, clockwise from north. The
    turbulence is drawn from ``seed``, so a flight repeats exactly.
    """

    speed: float = 0.0  # steady wind [m/s]
    direction: float = 0.0  # [rad], from, clockwise from north
    turbulence: str = "none"  # one of TURBULENCE_LEVELS
    gust: Gust | None = None
    seed: int = 0

    @property
    def north(self) -> float:
        """North component of the steady wind's velocity [m/s] (it blows toward -from)."""
        return -self.speed * math.cos(self.direction)

    @property
    def east(self) -> float:
        """East component of the steady wind's velocity [m/s]."""
        return -self.speed * math.sin(self.direction)

    @property
    def still(self) -> bool:
        """No steady wind, no turbulence and no gust."""
        return self.speed == 0.0 and self.turbulence == "none" and self.gust is None


#: No wind at all: the scenario default, in which flights are what they were before wind.
STILL_AIR = Wind()


@dataclass(frozen=True)
class Building:
    """A superquadric obstacle of eq. 1."""

    name: str
    kind: str
    center: tuple[float, float, float]  # (x0, y0, z0) [m]
    axes: tuple[float, float, float]  # (a, b, c) [m]
    exponents: tuple[float, float, float]  # (d, e, f) [-]
    yaw: float = 0.0  # heading of the local x axis, clockwise from north [rad]

    @property
    def top(self) -> float:
        """Roof height z0 + c [m]."""
        return self.center[2] + self.axes[2]


@dataclass(frozen=True)
class Footprint:
    """The footprint of an imported city's building, kept as it was mapped.

    The planner flies around the superquadrics in ``Scenario.buildings``; footprints are the
    outlines those were fitted to, for the scene and for checks against the real city.
    """

    name: str
    polygon: tuple[tuple[float, float], ...]  # (x north, y east) [m], open (no repeated point)
    height: float  # roof above ground [m]
    obstacle: bool = True  # False: a low building kept as scene context only
    source: str | None = None  # where it was mapped, e.g. an OSM way id
    holes: tuple[tuple[tuple[float, float], ...], ...] = ()  # inner rings (courtyards), open


@dataclass(frozen=True)
class PlannerDefaults:
    """Cost weights (eq. 43), decision-variable bounds (Table 1) and the optimiser budget."""

    weight_energy: float  # lambda_e [1/J]
    weight_time: float  # lambda_l [1/s]
    rho_bounds: tuple[float, float]
    sigma_bounds: tuple[float, float]
    theta_bounds: tuple[float, float]  # [rad]
    pop_size: int
    iterations: int
    method: str = "iwoa"
    #: Scale settings for cities of many buildings; the defaults are the paper's sums.
    #: A building is left out of the flow of eqs. 19-25 at a point when its Gamma - 1 exceeds
    #: this many times the smallest Gamma - 1 there (inf: every building counts).
    influence_ratio: float = math.inf
    #: Only buildings whose footprint comes within this distance [m] of the straight line
    #: from start to goal carry decision variables; the others keep ``fixed_reaction``.
    decision_corridor: float = math.inf
    #: (rho, sigma, theta [rad]) of the buildings outside the decision corridor.
    fixed_reaction: tuple[float, float, float] = (5.0, 5.0, math.pi / 2)


@dataclass(frozen=True)
class Scenario:
    """Everything a plan and a flight need. ``source`` is the file it was read from."""

    name: str
    site: Site
    sky: Sky
    aircraft: Aircraft
    flight: Flight
    buildings: tuple[Building, ...]
    planner: PlannerDefaults
    source: str = "<default>"
    text: str = field(default="", repr=False)  # the TOML text, kept for logs and plans
    footprints: tuple[Footprint, ...] = ()  # an imported city's building outlines
    wind: Wind = STILL_AIR

    def with_changes(self, **sections: Any) -> Scenario:
        """A copy with whole sections replaced, e.g. ``with_changes(buildings=())``."""
        return replace(self, **sections)


# --------------------------------------------------------------------------------------------
# Loading and validation
# --------------------------------------------------------------------------------------------


def _fraction(value: float) -> str | None:
    return None if 0 < value <= 1 else f"must lie in (0, 1], got {value:g}"


def _albedo(value: float) -> str | None:
    return None if 0 <= value <= 1 else f"must lie in [0, 1], got {value:g}"


def _within(low: float, high: float, closed: bool = False) -> Callable[[float], str | None]:
    """Check: an angle in (low, high) deg, or in [low, high] deg when ``closed``."""
    left, right = "[]" if closed else "()"

    def check(value: float) -> str | None:
        if (low <= value <= high) if closed else (low < value < high):
            return None
        return f"must lie in {left}{low:g}, {high:g}{right} deg, got {value:g}"

    return check


def _read_site(r: Reader) -> Site:
    lat = r.number("latitude_deg", check=_within(-90, 90))
    lon = r.number("longitude_deg", check=_within(-180, 180, closed=True))
    date = r.raw("date")
    if not isinstance(date, dt.date) or isinstance(date, dt.datetime):
        r.fail("must be a TOML date such as 2017-03-01", "date")
    local_time = r.raw("local_time")
    if isinstance(local_time, str):
        try:
            local_time = dt.time.fromisoformat(local_time)
        except ValueError:
            r.fail(f"must be a time such as 12:00:00, got {local_time!r}", "local_time")
    if not isinstance(local_time, dt.time):
        r.fail("must be a TOML time such as 12:00:00", "local_time")
    clock = r.choice("clock", CLOCK_MODELS, "paper")
    timezone = r.text("timezone", None)
    if clock == "spa" and timezone is None:
        r.fail("missing field (the spa clock needs a time zone)", "timezone")
    if timezone is not None:
        try:
            from zoneinfo import ZoneInfo

            ZoneInfo(timezone)
        except Exception:
            r.fail(f"unknown time zone {timezone!r}", "timezone")
    r.done()
    return Site(math.radians(lat), math.radians(lon), date, local_time, clock, timezone)


def _read_sky(r: Reader) -> Sky:
    sky = Sky(
        model=r.choice("model", SKY_MODELS),
        tau_b=r.number("tau_b", check=at_most(limits.MAX_OPTICAL_DEPTH, positive)),
        tau_d=r.number("tau_d", check=at_most(limits.MAX_OPTICAL_DEPTH, positive)),
        albedo=r.number("albedo", check=_albedo),
        shadow_rule=r.choice("shadow_rule", SHADOW_RULES, "paper"),
    )
    r.done()
    return sky


def _read_aircraft(r: Reader) -> Aircraft:
    aircraft = Aircraft(
        mass=r.number("mass", check=at_most(limits.MAX_MASS, positive)),
        wing_area=r.number("wing_area", check=at_most(limits.MAX_WING_AREA, positive)),
        aspect_ratio=r.number("aspect_ratio", check=at_most(limits.MAX_ASPECT_RATIO, positive)),
        oswald=r.number("oswald", check=_fraction),
        cd0=r.number("cd0", check=at_most(limits.MAX_CD0, positive)),
        eta_prop=r.number("eta_prop", check=_fraction),
        eta_sol=r.number("eta_sol", check=_fraction),
        equipment_power=r.number("equipment_power", check=at_most(limits.MAX_POWER, non_negative)),
        air_density=r.number("air_density", check=at_most(limits.MAX_AIR_DENSITY, positive)),
        speed=r.number("speed", check=at_most(limits.MAX_SPEED, positive)),
        max_bank=math.radians(r.number("max_bank_deg", check=_within(0, 90))),
        initial_energy=r.number("initial_energy", check=at_most(limits.MAX_ENERGY, non_negative)),
    )
    r.done()
    return aircraft


def _read_flight(r: Reader) -> Flight:
    start = r.vector("start", 2, check=_coordinate)
    goal = r.vector("goal", 2, check=_coordinate)
    heading = r.number("initial_heading_deg", None, check=_direction)
    flight = Flight(
        start=start,
        goal=goal,
        height=r.number("height", check=at_most(limits.MAX_HEIGHT, positive)),
        dt=r.number("dt", check=at_most(limits.MAX_DT, at_least(limits.MIN_DT, positive))),
        arrival_radius=r.number(
            "arrival_radius", 5.0, check=at_most(limits.MAX_COORDINATE, positive)
        ),
        initial_heading=None if heading is None else math.radians(heading),
        step_cap_factor=r.number(
            "step_cap_factor",
            4.0,
            check=at_most(limits.MAX_STEP_CAP_FACTOR, lambda v: None if v > 1 else "must exceed 1"),
        ),
    )
    r.done()
    if math.dist(start, goal) <= flight.arrival_radius:
        r.fail("must differ from the start by more than the arrival radius", "goal")
    return flight


def _coordinate(value: float) -> str | None:
    limit = limits.MAX_COORDINATE
    return None if abs(value) <= limit else f"must lie in [-{limit:g}, {limit:g}] m, got {value:g}"


def _direction(value: float) -> str | None:
    return None if -360 <= value <= 360 else f"must lie in [-360, 360] deg, got {value:g}"


def _read_wind(r: Reader, airspeed: float, height: float) -> Wind:
    """``[wind]``: every field optional; a wind at or above the airspeed is refused, and so
    is turbulence above the low-altitude Dryden model's ceiling."""
    speed = r.number("speed", 0.0, check=non_negative)
    if speed >= airspeed:
        r.fail(
            f"{speed:g} m/s is at or above the airspeed {airspeed:g} m/s: "
            "the aircraft cannot make headway",
            "speed",
        )
    direction = math.radians(r.number("from", 0.0, check=_direction))
    turbulence = r.choice("turbulence", TURBULENCE_LEVELS, "none")
    if turbulence != "none" and height >= LOW_ALTITUDE_CEILING:
        r.fail(
            f"the low-altitude Dryden model holds below {LOW_ALTITUDE_CEILING:g} m (1000 ft); "
            f"the flight is at {height:g} m",
            "turbulence",
        )
    seed = r.integer("seed", 0, minimum=0)
    gust = _read_gust(r.table("gust"), direction, speed, airspeed) if r.has("gust") else None
    r.done()
    return Wind(speed, direction, turbulence, gust, seed)


def _read_gust(r: Reader, wind_direction: float, wind_speed: float, airspeed: float) -> Gust:
    amplitude = r.number("amplitude", check=positive)
    if wind_speed + amplitude >= airspeed:
        r.fail(
            f"the wind and the gust together reach {wind_speed + amplitude:g} m/s, at or "
            f"above the airspeed {airspeed:g} m/s",
            "amplitude",
        )
    gust = Gust(
        amplitude=amplitude,
        length=r.number("length", check=at_most(limits.MAX_DURATION, positive)),
        start=r.number("start", 0.0, check=at_most(limits.MAX_DURATION, non_negative)),
        direction=math.radians(r.number("from", math.degrees(wind_direction), check=_direction)),
    )
    r.done()
    return gust


def _read_building(r: Reader, index: int) -> Building:
    name = _name(r, f"B{index + 1}")
    kind = r.choice("kind", BUILDING_KINDS)
    center = r.vector("center", 3, check=_coordinate)
    axes = r.vector(
        "axes", 3, check=at_most(limits.MAX_HEIGHT, at_least(limits.MIN_SIZE, positive))
    )
    if kind == "superquadric":
        exponents = r.vector(
            "exponents",
            3,
            check=at_most(
                limits.MAX_EXPONENT, lambda v: None if v >= 1 else f"must be at least 1, got {v:g}"
            ),
        )
    else:
        if r.has("exponents"):
            r.fail(f"is fixed by kind {kind!r}; use kind = 'superquadric'", "exponents")
        exponents = KIND_EXPONENTS[kind]
    yaw = math.radians(r.number("yaw", 0.0, check=_direction))
    r.done()
    return Building(name, kind, center, axes, exponents, yaw)


def _name(r: Reader, default: str) -> str:
    """A building's or footprint's name: a non-empty string (errors and logs name it)."""
    name = r.text("name", default)
    if not name.strip():
        r.fail("must not be empty", "name")
    return name


def _read_footprint(r: Reader, index: int) -> Footprint:
    name = _name(r, f"F{index + 1}")
    polygon = _ring(r, "polygon", r.vectors("polygon", 2))
    holes = tuple(
        _ring(r, f"holes[{i}]", ring) for i, ring in enumerate(r.vector_lists("holes", 2, ()))
    )
    _check_polygon(r, polygon, holes)
    footprint = Footprint(
        name=name,
        polygon=polygon,
        height=r.number("height", check=at_most(limits.MAX_HEIGHT, positive)),
        obstacle=r.boolean("obstacle", True),
        source=r.text("source", None),
        holes=holes,
    )
    r.done()
    return footprint


def _check_polygon(r: Reader, polygon: tuple, holes: tuple) -> None:
    """A footprint's rings must enclose an area and must not cross themselves or each other."""
    from suav_sitl.city.geometry import crossing_edges, polygon_area

    rings = [np.asarray(ring, dtype=float) for ring in (polygon, *holes)]
    if crossing_edges(rings) is not None:
        r.fail("crosses itself (or a hole crosses it)", "polygon")
    if polygon_area(rings[0], tuple(rings[1:])) <= 0.0:
        r.fail("encloses no area", "polygon")


def _ring(r: Reader, key: str, points: tuple[tuple[float, float], ...]) -> tuple:
    """A polygon ring kept open (a repeated closing point dropped), of 3 or more corners."""
    if len(points) > 1 and points[-1] == points[0]:
        points = points[:-1]  # a closed ring: keep each corner once
    if len(set(points)) < 3:
        r.fail(f"must have at least 3 distinct points, got {len(set(points))}", key)
    return points


def _read_planner(r: Reader) -> PlannerDefaults:
    def bounds(key: str, degrees: bool = False) -> tuple[float, float]:
        low, high = r.vector(key, 2, check=_reaction)
        if not low < high:
            r.fail(f"low must be below high, got [{low:g}, {high:g}]", key)
        if degrees:
            return math.radians(low), math.radians(high)
        if low <= 0:
            r.fail(f"must be positive, got [{low:g}, {high:g}]", key)
        return low, high

    planner = PlannerDefaults(
        weight_energy=r.number("weight_energy", check=at_most(limits.MAX_WEIGHT, non_negative)),
        weight_time=r.number("weight_time", check=at_most(limits.MAX_WEIGHT, non_negative)),
        rho_bounds=bounds("rho_bounds"),
        sigma_bounds=bounds("sigma_bounds"),
        theta_bounds=bounds("theta_bounds_deg", degrees=True),
        pop_size=r.integer("pop_size", minimum=5, maximum=limits.MAX_POP_SIZE),
        iterations=r.integer("iterations", minimum=1, maximum=limits.MAX_ITERATIONS),
        method=r.text("method", "iwoa"),
        influence_ratio=_unbounded(
            r.number("influence_ratio", None, check=at_most(limits.MAX_REACTION, _above_one))
        ),
        decision_corridor=_unbounded(r.number("decision_corridor", None, check=non_negative)),
        fixed_reaction=_fixed_reaction(r),
    )
    r.done()
    return planner


def _reaction(value: float) -> str | None:
    limit = limits.MAX_REACTION
    return None if abs(value) <= limit else f"must lie in [-{limit:g}, {limit:g}], got {value:g}"


def _unbounded(value: float | None) -> float:
    """An optional limit: absent means none (inf)."""
    return math.inf if value is None else value


def _above_one(value: float) -> str | None:
    return None if value > 1 else f"must be above 1, got {value:g}"


def _fixed_reaction(r: Reader) -> tuple[float, float, float]:
    """``fixed_reaction = [rho, sigma, theta_deg]``, each rho and sigma positive."""
    if not r.has("fixed_reaction"):
        return PlannerDefaults.fixed_reaction
    rho, sigma, theta_deg = r.vector("fixed_reaction", 3, check=_reaction)
    if rho <= 0 or sigma <= 0:
        r.fail(
            f"rho and sigma must be positive, got [{rho:g}, {sigma:g}, {theta_deg:g}]",
            "fixed_reaction",
        )
    return rho, sigma, math.radians(theta_deg)


def _read_entries(r: Reader, key: str, read: Callable[[Reader, int], Any]) -> tuple:
    """The entries of the array of tables ``[[key]]``, each with a name no other one has."""
    readers = r.tables(key)
    entries = tuple(read(entry, i) for i, entry in enumerate(readers))
    unique_names([(entry, item.name) for entry, item in zip(readers, entries, strict=True)])
    return entries


def _even_powers(u: np.ndarray, half_exponents: np.ndarray) -> np.ndarray:
    """u^(2 n) elementwise, the numbers of :func:`suav_sitl.buildings.even_power`: repeated
    products where n is an integer up to 16, else the C library's pow.

    NumPy's own power is vectorised on some processors (AVX-512) and differs there from the
    C library's in the last bit, so it would not give the kernels' numbers everywhere."""
    u2 = u * u
    u2, half_exponents = np.broadcast_arrays(u2, half_exponents)
    whole = (half_exponents == np.trunc(half_exponents)) & (half_exponents <= 16)
    product = u2
    for n in range(2, 17):  # np.where makes a new array: product is never u2 after it
        product = np.where(whole & (n <= half_exponents), product * u2, product)
    by_pow = ~whole
    product[by_pow] = [
        _libm_pow(b, e)
        for b, e in zip(u2[by_pow].tolist(), half_exponents[by_pow].tolist(), strict=True)
    ]
    return product


def _libm_pow(base: float, exponent: float) -> float:
    """base**exponent by the C library, as the compiled kernels compute it (inf on overflow)."""
    try:
        return math.pow(base, exponent)
    except OverflowError:
        return math.inf


def gamma_without_compiling(points: np.ndarray, buildings: tuple[Building, ...]) -> np.ndarray:
    """Gamma of eq. 1, (N, K), for (N, 3) points [m]: the numbers of
    :func:`suav_sitl.buildings.gamma` computed by NumPy, so that reading a scenario needs no
    numba (whose import alone takes longer than ``suav-sitl scenario check`` may); for a few
    points only. The tests hold the two equal."""
    center = np.array([b.center for b in buildings], dtype=float)
    axes = np.array([b.axes for b in buildings], dtype=float)
    exponents = np.array([b.exponents for b in buildings], dtype=float)
    yaw = np.array([b.yaw for b in buildings], dtype=float)
    offset = np.asarray(points, dtype=float)[:, None, :] - center  # (N, K, 3)
    cos_yaw, sin_yaw = np.cos(yaw), np.sin(yaw)  # as BuildingArrays.geometry computes them
    u = offset[..., 0] * cos_yaw + offset[..., 1] * sin_yaw  # the building's own axes
    v = -offset[..., 0] * sin_yaw + offset[..., 1] * cos_yaw
    vertical = _even_powers(offset[..., 2] / axes[:, 2], exponents[:, 2])
    return (
        _even_powers(u / axes[:, 0], exponents[:, 0])
        + _even_powers(v / axes[:, 1], exponents[:, 1])
        + vertical
    )


def _check_clear_of_buildings(r: Reader, flight: Flight, buildings: tuple[Building, ...]):
    if not buildings:
        return
    points = np.array([flight.start_point, flight.goal_point])
    values = gamma_without_compiling(points, buildings)
    for label, row in zip(("start", "goal"), values, strict=True):
        for building, value in zip(buildings, row, strict=True):
            if value <= 1.0:
                r.fail(
                    f"lies inside or on building {building.name!r} (Gamma = {value:.3f} <= 1)",
                    f"flight.{label}",
                )


def check_plan_size(
    r: Reader, flight: Flight, speed: float, buildings: int, planner: PlannerDefaults
) -> None:
    """Refuse a scenario whose rollout would take more than :data:`~suav_sitl.limits.MAX_STEPS`
    steps, or whose plan would need more than :data:`~suav_sitl.limits.MAX_PLAN_MEMORY`
    bytes (see :func:`~suav_sitl.limits.plan_memory`), before anything is allocated."""
    steps = flight.max_steps(speed)
    if steps > limits.MAX_STEPS:
        r.fail(
            f"the rollout would take {steps:,} steps of {flight.dt:g} s (at most "
            f"{limits.MAX_STEPS:,}): move the goal closer or lengthen dt",
            "flight",
        )
    need = limits.plan_memory(steps, planner.pop_size, buildings, planner.iterations)
    if need > limits.MAX_PLAN_MEMORY:
        r.fail(
            f"a plan would need about {need / 1024**3:.1f} GiB (at most "
            f"{limits.MAX_PLAN_MEMORY / 1024**3:g} GiB): lower pop_size or the steps",
            "planner",
        )


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text. Raises :class:`ScenarioError`."""
    r = Reader(parse_toml(text, source, ScenarioError), source, error=ScenarioError)
    name = r.text("name", Path(source).stem)
    site = _read_site(r.table("site"))
    sky = _read_sky(r.table("sky"))
    aircraft = _read_aircraft(r.table("aircraft"))
    flight = _read_flight(r.table("flight"))
    buildings = _read_entries(r, "buildings", _read_building)
    footprints = _read_entries(r, "footprints", _read_footprint)
    planner = _read_planner(r.table("planner"))
    wind = (
        _read_wind(r.table("wind"), aircraft.speed, flight.height) if r.has("wind") else STILL_AIR
    )
    r.done()
    _check_clear_of_buildings(r, flight, buildings)
    check_plan_size(r, flight, aircraft.speed, len(buildings), planner)
    return Scenario(
        name, site, sky, aircraft, flight, buildings, planner, source, text, footprints, wind
    )


def overridden_text(data: dict[str, Any], overrides: dict[str, Any], source: str) -> str:
    """TOML text of a scenario's parsed ``data`` with ``overrides`` set, each keyed by its
    dotted field path (``"wind.speed"``); a missing table is made. The result is not yet
    validated: parse it. Raises :class:`ScenarioError` where a path runs through a value."""
    import tomli_w

    data = _deep_copy(data)
    for path, value in overrides.items():
        *tables, key = path.split(".")
        table = data
        for depth in range(len(tables)):
            table = table.setdefault(tables[depth], {})
            if not isinstance(table, dict):
                fail(ScenarioError, source, ".".join(tables[: depth + 1]), "must be a table")
        table[key] = value
    return tomli_w.dumps(data)


def with_overrides(scenario: Scenario, overrides: dict[str, Any]) -> Scenario:
    """``scenario`` with ``overrides`` (see :func:`overridden_text`) set and validated, its
    text re-written; without overrides, the scenario itself."""
    if not overrides:
        return scenario
    data = parse_toml(scenario.text, scenario.source, ScenarioError)
    return parse_scenario(overridden_text(data, overrides, scenario.source), scenario.source)


def _deep_copy(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _deep_copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_deep_copy(v) for v in value]
    return value


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file. Raises :class:`ScenarioError`."""
    return parse_scenario(read_text(path, ScenarioError), str(path))


# --------------------------------------------------------------------------------------------
# Embedded scenarios (the package's scenarios/*.toml)
# --------------------------------------------------------------------------------------------


def embedded_scenario_text(name: str) -> str:
    """The TOML text of the embedded scenario ``name``. Raises :class:`ScenarioError`."""
    names = embedded_scenario_names()
    if name not in names:
        raise ScenarioError(f"no embedded scenario {name!r} (embedded: {', '.join(names)})")
    return resources.files(EMBEDDED_PACKAGE).joinpath(f"{name}.toml").read_text(encoding="utf-8")


def embedded_scenario(name: str) -> Scenario:
    """The embedded scenario ``name``; its source reads ``<name:name.toml>``."""
    return parse_scenario(embedded_scenario_text(name), f"<{name}:{name}.toml>")


def find_scenario(file_or_name: str | Path) -> Scenario:
    """A scenario file; else, when no such file exists, the embedded scenario of that name.

    Raises :class:`ScenarioError`; one for a missing file lists the embedded names."""
    path = Path(file_or_name)
    if path.is_file():
        return load_scenario(path)
    names = embedded_scenario_names()
    if str(file_or_name) in names:
        return embedded_scenario(str(file_or_name))
    try:
        return load_scenario(path)
    except ScenarioError as error:
        raise ScenarioError(f"{error} (embedded scenarios: {', '.join(names)})") from None


def default_scenario_text() -> str:
    """The TOML text of the embedded default scenario."""
    return embedded_scenario_text(DEFAULT_SCENARIO_NAME.removesuffix(".toml"))


def default_scenario() -> Scenario:
    """The embedded default scenario: Table 1 of Wu et al. 2018 over a designed city block."""
    return embedded_scenario(DEFAULT_SCENARIO_NAME.removesuffix(".toml"))


def scenario_fields(section: Any) -> dict[str, Any]:
    """The fields of one scenario section as a plain dict (for printing and logs)."""
    return {f.name: getattr(section, f.name) for f in fields(section)}
