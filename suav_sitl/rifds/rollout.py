"""RIFDS rollouts (eqs. 26-30): the plain reference for one candidate and the batched kernel.

Both fly the same compiled step functions (:mod:`suav_sitl.rifds.flow`,
:mod:`suav_sitl.dynamics`); they differ only in looping one candidate, every step recorded,
or a whole population in parallel, with only what the cost needs kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from suav_sitl import dynamics, flight_record
from suav_sitl.buildings import (
    BuildingArrays,
    Geometry,
    as_arrays,
    level_gammas_into,
    level_gammas_parts_into,
    vertical_terms_into,
)
from suav_sitl.energy import stored_energy
from suav_sitl.rifds.flow import (
    LOCAL_PASS_MIN_BUILDINGS,
    TERMS,
    Workspace,
    disturbed_flow,
    flow_heading,
    gammas_near,
    goal_distance,
    prepared_heading,
    reaction_terms_into,
    workspace,
)
from suav_sitl.scenario import Scenario


def uses_local_pass(geometry: Geometry, influence_ratio: float) -> bool:
    """Whether rollouts take Gamma from :func:`~suav_sitl.rifds.flow.gammas_near`'s rings of
    grid cells (an influence ratio, a ground grid and enough buildings to pay for it) rather
    than from a pass over every building."""
    K = geometry.center.shape[0]
    return bool(
        influence_ratio != math.inf and geometry.grid_nx > 0 and K >= LOCAL_PASS_MIN_BUILDINGS
    )


# Rollout outcomes.
ARRIVED, COLLIDED, STEP_CAP = 0, 1, 2
OUTCOMES = {ARRIVED: "arrived", COLLIDED: "collided", STEP_CAP: "step cap"}


# ---------------------------------------------------------------------------------------------
# The reference rollout: one candidate, step by step, every step recorded
# ---------------------------------------------------------------------------------------------


@dataclass
class Rollout:
    """One flown candidate: its per-step records and how it ended."""

    samples: dict[str, np.ndarray]
    outcome: int  # ARRIVED, COLLIDED or STEP_CAP

    @property
    def n_steps(self) -> int:
        return len(self.samples["t"]) - 1


def reference_rollout(
    scenario: Scenario,
    params: np.ndarray,
    timeline: dynamics.SolarTimeline | None = None,
) -> Rollout:
    """Fly one candidate with RIFDS, step by step, in plain Python (the batched oracle).

    The flow of eq. 27 gives the wanted ground track; in a steady wind the heading command
    crabs into it (:func:`~suav_sitl.dynamics.heading_for_course`) and the wind carries the
    aircraft (:func:`~suav_sitl.dynamics.step_pose`). The planner sees the steady wind only.
    The loop stops on arrival within the arrival radius (Remark 5), on entering a building,
    or at the step cap. Each record k holds the state at t_k and the bank flown from there;
    the final record carries bank 0.
    """
    flight, aircraft = scenario.flight, scenario.aircraft
    buildings = as_arrays(scenario.buildings)
    geometry = buildings.geometry
    max_steps = flight.max_steps(aircraft.speed)
    if timeline is None:
        timeline = dynamics.solar_timeline(scenario, max_steps + 1)
    (goal_x, goal_y), height = flight.goal, flight.height
    params = np.ascontiguousarray(params, dtype=float).ravel()
    ws = workspace(len(buildings))
    influence_ratio = scenario.planner.influence_ratio
    state = dynamics.initial_state(scenario)
    local_pass = uses_local_pass(geometry, influence_ratio)
    vertical_terms_into(height, geometry, ws.vertical)
    gammas_near(state.x, state.y, ws.vertical, geometry, influence_ratio, ws)
    records = []
    outcome = STEP_CAP
    for k in range(max_steps + 1):
        if goal_distance(state.x, state.y, goal_x, goal_y) < flight.arrival_radius:
            outcome = ARRIVED
            break
        if k == max_steps:
            break
        bank = rifds_bank(scenario, state, params, geometry, ws)
        record, state = dynamics.fly_step(
            scenario, state, bank, timeline.sun[k], timeline.sky[k], buildings
        )
        records.append(record)
        if local_pass:
            gammas_near(state.x, state.y, ws.vertical, geometry, influence_ratio, ws)
        else:
            ws.lowest[0] = level_gammas_into(state.x, state.y, ws.vertical, geometry, ws.gammas)
        if ws.lowest[0] <= 1.0:
            outcome = COLLIDED
            break
    k_end = state.k
    records.append(
        dynamics.sample(scenario, state, 0.0, timeline.sun[k_end], timeline.sky[k_end], buildings)
    )
    return Rollout(flight_record.stack(records), outcome)


def rifds_bank(
    scenario: Scenario,
    state: dynamics.AircraftState,
    params: np.ndarray,
    geometry: Geometry,
    ws: Workspace,
) -> float:
    """The bank [rad] RIFDS flies from ``state``: the level flow's course (eq. 27), crabbed
    into the scenario's steady wind, then restrained (eqs. 28-30).

    ``ws`` holds Gamma at the state's position (from :func:`gammas_near` or
    ``level_gammas_into``) and the vertical terms at the flight height."""
    flight, aircraft, wind = scenario.flight, scenario.aircraft, scenario.wind
    course = flow_heading(
        state.x,
        state.y,
        flight.height,
        flight.goal[0],
        flight.goal[1],
        flight.height,
        aircraft.speed,
        params,
        geometry,
        scenario.planner.influence_ratio,
        ws,
    )
    command = dynamics.heading_for_course(course, aircraft.speed, wind.north, wind.east)
    return dynamics.restrained_bank(
        state.heading, command, aircraft.speed, flight.dt, aircraft.max_bank
    )


def ifds_path(scenario: Scenario, params: np.ndarray, max_steps: int | None = None) -> np.ndarray:
    """Plain IFDS streamline P_{t+1} = P_t + u_bar dT (eq. 26), no dynamics; (n, 3) [m].

    The streamline ignores the aircraft: it can reverse direction in one step, which is what
    RIFDS corrects (Fig. 3).
    """
    flight = scenario.flight
    buildings = as_arrays(scenario.buildings)
    max_steps = max_steps or flight.max_steps(scenario.aircraft.speed)
    points = [flight.start_point]
    goal = flight.goal_point
    for _ in range(max_steps):
        point = points[-1]
        if np.linalg.norm(goal - point) < flight.arrival_radius:
            break
        flow = disturbed_flow(
            point,
            goal,
            scenario.aircraft.speed,
            buildings,
            params,
            scenario.planner.influence_ratio,
        )
        points.append(point + flow * flight.dt)
    return np.array(points)


# ---------------------------------------------------------------------------------------------
# Batched numba kernel
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BatchRollout:
    """What the cost needs from each of P candidates (arrays of shape (P,))."""

    outcome: np.ndarray  # ARRIVED, COLLIDED or STEP_CAP
    n_steps: np.ndarray  # steps flown; flight time = n_steps dT
    energy_final: np.ndarray  # E_total at the last record [J]
    energy_min: np.ndarray  # lowest E_total over all records [J]
    shadow_steps: np.ndarray  # flown steps that started in shadow
    goal_distance: np.ndarray  # horizontal distance to the goal at the end [m]
    dt: float

    @property
    def flight_time(self) -> np.ndarray:
        return self.n_steps * self.dt


#: The scenario's numbers that the compiled rollout needs, by name: the fields of
#: :data:`suav_sitl.dynamics.StepConstants`, then the start (x, y [m], heading [rad], energy
#: [J]), the goal (x, y [m]), the arrival radius [m], the step cap and the flow's influence
#: ratio (see :func:`select_influential`), and whether Gamma comes from the local pass.
KernelConstants = NamedTuple(
    "KernelConstants",
    [
        *dynamics.StepConstants.__annotations__.items(),
        ("start_x", float),
        ("start_y", float),
        ("start_heading", float),
        ("start_energy", float),
        ("goal_x", float),
        ("goal_y", float),
        ("arrival_radius", float),
        ("max_steps", int),
        ("influence_ratio", float),
        ("local_pass", bool),
    ],
)


@dataclass(frozen=True)
class RolloutConstants:
    """Everything :func:`batched_rollout` needs, gathered once per plan."""

    kernel: KernelConstants
    track: dynamics.SkyTrack  # sun and sky at the step times
    buildings: BuildingArrays
    timeline: dynamics.SolarTimeline  # the sun and sky the track comes from

    @property
    def dt(self) -> float:
        return self.kernel.dt

    @property
    def max_steps(self) -> int:
        return self.kernel.max_steps


def rollout_constants(
    scenario: Scenario, timeline: dynamics.SolarTimeline | None = None
) -> RolloutConstants:
    """Gather the scenario's numbers and its sun timeline for :func:`batched_rollout`."""
    flight = scenario.flight
    max_steps = flight.max_steps(scenario.aircraft.speed)
    if timeline is None:
        timeline = dynamics.solar_timeline(scenario, max_steps + 1)
    state = dynamics.initial_state(scenario)
    buildings = as_arrays(scenario.buildings)
    kernel = KernelConstants(
        **dynamics.step_constants(scenario)._asdict(),
        start_x=float(state.x),
        start_y=float(state.y),
        start_heading=float(state.heading),
        start_energy=float(state.energy),
        goal_x=float(flight.goal[0]),
        goal_y=float(flight.goal[1]),
        arrival_radius=float(flight.arrival_radius),
        max_steps=int(max_steps),
        influence_ratio=float(scenario.planner.influence_ratio),
        local_pass=uses_local_pass(buildings.geometry, scenario.planner.influence_ratio),
    )
    return RolloutConstants(kernel, timeline.track, buildings, timeline)


# The numpy error model: a division by zero gives inf or nan instead of raising, so the step
# has no zero tests and their branches (tools/results/bench_planner.md). No division in the
# step meets a zero: the arrival radius keeps the goal's distance positive, Gamma > 1 off the
# buildings, and a vertical normal has no tangent (flow.tangent_of). A compiled function the
# kernel calls without inlining takes the kernel's error model if it does not name its own
# and the kernel compiles it first: flow's and shadow's name theirs; buildings' (the
# vertical terms, once a path) does not, and its divisions are by positive half-axes.
#
# No reference counts (numba's private ``_nrt=False``): the kernel allocates nothing, and
# every array it reads belongs to the caller, so counting references to them buys nothing.
# With counts, each step took and dropped 48 references (the inlined functions bind the
# geometry's and the workspace's arrays afresh), each an atomic operation; without them a
# candidate-step costs about 15 % less (tools/results/bench_planner.md). The callees that
# are not inlined take the setting like the error model, and numba's cache keeps what their
# first compile took: flow's and shadow's grid walk name theirs (the shadow test itself is
# inlined; the footprint test it calls takes scalars only, and nothing to count); buildings'
# vertical terms, once a path, take what they are given.
@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _fly_one(
    params, c: KernelConstants, track: dynamics.SkyTrack, g: Geometry, ws: Workspace, terms
):
    """Fly one candidate; returns (outcome, n_steps, E_final, E_min, shadow_steps, distance).

    The same steps as :func:`reference_rollout`, without the records. ``terms`` (TERMS, K)
    takes the path's reaction terms (:func:`reaction_terms_into`).
    """
    speed, height = c.speed, c.height
    x, y, heading, energy = c.start_x, c.start_y, c.start_heading, c.start_energy
    energy_min = energy
    shadow_steps = 0
    outcome = STEP_CAP
    reaction_terms_into(params, height, g, terms)
    vertical_terms_into(height, g, ws.vertical)
    gammas_near(x, y, ws.vertical, g, c.influence_ratio, ws)
    k = 0
    for k in range(c.max_steps + 1):
        if goal_distance(x, y, c.goal_x, c.goal_y) < c.arrival_radius:
            outcome = ARRIVED
            break
        if k == c.max_steps:
            break
        course = prepared_heading(
            x, y, height, c.goal_x, c.goal_y, height, speed, terms, g, c.influence_ratio, ws
        )
        command = dynamics.heading_for_course(course, speed, c.wind_north, c.wind_east)
        bank = dynamics.restrained_bank(heading, command, speed, c.dt, c.max_bank)
        caster, _, _, _, _, p_in, p_out = dynamics.step_power(
            x,
            y,
            height,
            heading,
            bank,
            track.sun_north[k],
            track.sun_east[k],
            track.sun_up[k],
            track.beam_normal[k],
            track.diffuse_horizontal[k],
            track.global_horizontal[k],
            g,
            c,
        )
        if caster >= 0:
            shadow_steps += 1
        energy = stored_energy(energy, p_in, p_out, c.dt)
        energy_min = min(energy_min, energy)
        x, y, heading = dynamics.step_pose(
            x, y, heading, bank, speed, c.dt, c.wind_north, c.wind_east
        )
        # The full pass is written here, not behind a helper: a compiled call that passes
        # the geometry costs as much as the pass (tools/results/bench_city.md).
        if c.local_pass:
            gammas_near(x, y, ws.vertical, g, c.influence_ratio, ws)
        else:
            ws.lowest[0] = level_gammas_parts_into(x, y, ws.vertical, g, ws.gammas, ws.parts)
        if ws.lowest[0] <= 1.0:
            outcome = COLLIDED
            k += 1
            break
    distance = goal_distance(x, y, c.goal_x, c.goal_y)
    return outcome, k, energy, energy_min, shadow_steps, distance


@numba.njit(cache=True, parallel=True)
def _fly_population(population, c, track, g, out_int, out_float):
    K = g.center.shape[0]
    for p in numba.prange(population.shape[0]):
        outcome, n_steps, e_final, e_min, shadow_steps, distance = _fly_one(
            population[p], c, track, g, workspace(K), np.empty((TERMS, K))
        )
        out_int[p, 0] = outcome
        out_int[p, 1] = n_steps
        out_int[p, 2] = shadow_steps
        out_float[p, 0] = e_final
        out_float[p, 1] = e_min
        out_float[p, 2] = distance


def batched_rollout(constants: RolloutConstants, population: np.ndarray) -> BatchRollout:
    """Fly every candidate of ``population`` (P, 3K) with RIFDS in one compiled call."""
    population = np.ascontiguousarray(np.atleast_2d(population), dtype=float)
    K = len(constants.buildings)
    if population.shape[1] != 3 * K:
        raise ValueError(f"population must have 3K = {3 * K} columns, got {population.shape[1]}")
    out_int = np.empty((population.shape[0], 3), dtype=np.int64)
    out_float = np.empty((population.shape[0], 3))
    _fly_population(
        population,
        constants.kernel,
        constants.track,
        constants.buildings.geometry,
        out_int,
        out_float,
    )
    return BatchRollout(
        outcome=out_int[:, 0],
        n_steps=out_int[:, 1],
        energy_final=out_float[:, 0],
        energy_min=out_float[:, 1],
        shadow_steps=out_int[:, 2],
        goal_distance=out_float[:, 2],
        dt=constants.dt,
    )
