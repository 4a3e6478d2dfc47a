"""RIFDS: the flow of eqs. 18-25, the bank-limited rollout of eqs. 26-30, and the batched kernel."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from suav_sitl import dynamics, rifds
from suav_sitl.buildings import as_arrays, gamma
from suav_sitl.scenario import STILL_AIR, Building, Wind
from suav_sitl.shadow import in_shadow
from suav_sitl.solar import SunPosition


def random_population(scenario, n, seed):
    """Candidates drawn uniformly within the scenario's Table 1 bounds."""
    p = scenario.planner
    low = np.tile([p.rho_bounds[0], p.sigma_bounds[0], p.theta_bounds[0]], len(scenario.buildings))
    high = np.tile([p.rho_bounds[1], p.sigma_bounds[1], p.theta_bounds[1]], len(scenario.buildings))
    return low + np.random.default_rng(seed).random((n, low.size)) * (high - low)


def one_building_scenario(scenario, params_building=None):
    tower = params_building or Building(
        "tower", "cylinder", (375.0, 375.0, 120.0), (40.0, 40.0, 120.0), (1.0, 1.0, 3.0)
    )
    return scenario.with_changes(buildings=(tower,))


def test_no_buildings_flies_straight_to_the_goal(scenario):
    empty = scenario.with_changes(buildings=())
    rollout = rifds.reference_rollout(empty, np.zeros(0))
    s = rollout.samples
    assert rollout.outcome == rifds.ARRIVED
    np.testing.assert_allclose(s["bank"], 0.0, atol=1e-12)
    np.testing.assert_allclose(s["heading"], math.pi / 4, atol=1e-12)
    np.testing.assert_allclose(s["x"], s["y"], atol=1e-9)  # on the diagonal start -> goal
    straight = math.dist(scenario.flight.start, scenario.flight.goal)
    expected_steps = math.ceil((straight - scenario.flight.arrival_radius) / (20.0 * 0.1))
    assert rollout.n_steps == expected_steps


def test_far_from_buildings_the_modulation_is_the_identity(scenario):
    buildings = as_arrays(scenario.buildings)
    params = np.tile([1.0, 1.0, 0.7], len(buildings))  # reaction reach grows with rho, sigma
    matrix = rifds.modulation_matrix(np.array([-5000.0, -5000.0, 150.0]), buildings, params)
    np.testing.assert_allclose(matrix, np.eye(3), atol=1e-4)


def test_weights_sum_to_one_and_favour_the_nearest_building():
    weights = rifds.obstacle_weights(np.array([1.2, 5.0, 40.0]))
    assert weights.sum() == pytest.approx(1.0)
    assert weights[0] > weights[1] > weights[2]
    assert rifds.obstacle_weights(np.array([3.0])) == pytest.approx([1.0])


def test_on_a_buildings_surface_its_weight_is_one():
    assert rifds.obstacle_weights(np.array([1.0, 5.0, 40.0])).tolist() == [1.0, 0.0, 0.0]


def test_tangent_is_a_unit_vector_in_the_tangent_plane():
    rng = np.random.default_rng(0)
    for normal, theta in zip(rng.normal(size=(50, 3)), rng.uniform(-np.pi, np.pi, 50), strict=True):
        t = rifds.tangent_vector(normal, theta)
        assert np.linalg.norm(t) == pytest.approx(1.0)
        assert t @ normal == pytest.approx(0.0, abs=1e-12)


def test_a_flight_over_a_lower_buildings_axis(scenario):
    """Right above a building's vertical axis the normal is vertical and the tangent frame
    undefined (docs/paper-corrections.md, eqs. 22-24): the tangent is 0, and a rollout that
    starts there is finite, the same in the batched kernel and the reference rollout."""
    assert rifds.tangent_vector(np.array([0.0, 0.0, 2.5]), 0.7).tolist() == [0.0, 0.0, 0.0]
    start_x, start_y = scenario.flight.start
    low = Building("low", "cylinder", (start_x, start_y, 20.0), (40.0, 40.0, 20.0), (1, 1, 3))
    case = scenario.with_changes(buildings=(low, *scenario.buildings))
    params = np.ones(3 * len(case.buildings))
    start, goal = case.flight.start_point, case.flight.goal_point
    flow = rifds.disturbed_flow(start, goal, case.aircraft.speed, case.buildings, params)
    assert np.all(np.isfinite(flow))
    population = random_population(case, 6, seed=3)
    constants = rifds.rollout_constants(case)
    batch = rifds.batched_rollout(constants, population)
    assert np.all(np.isfinite(batch.energy_final)) and np.all(np.isfinite(batch.goal_distance))
    for i, params in enumerate(population):
        reference = rifds.reference_rollout(case, params, constants.timeline)
        assert (batch.outcome[i], batch.n_steps[i]) == (reference.outcome, reference.n_steps)
        assert batch.energy_final[i] == pytest.approx(reference.samples["energy"][-1], rel=1e-12)


@pytest.mark.parametrize("rho", [2.0, 8.0, 20.0])
@pytest.mark.parametrize("sigma", [1.0, 4.0, 15.0])
@pytest.mark.parametrize("theta", [0.0, 0.5, 2.6, 3.1])
def test_one_building_is_never_entered(scenario, rho, sigma, theta):
    """A tower right on the straight line. theta near pi/2 tilts the tangent vertical, which
    level flight discards, and rho, sigma below ~1 react too late for a 60 deg bank limit;
    outside those, the flow keeps Gamma > 1 at every step."""
    single = one_building_scenario(scenario)
    rollout = rifds.reference_rollout(single, np.array([rho, sigma, theta]))
    s = rollout.samples
    points = np.column_stack([s["x"], s["y"], s["z"]])
    assert rollout.outcome == rifds.ARRIVED
    assert np.all(gamma(points, single.buildings) > 1.0)


def test_bank_is_limited_and_heading_follows_the_coordinated_turn(scenario):
    for params in random_population(scenario, 6, seed=11):
        s = rifds.reference_rollout(scenario, params).samples
        assert np.all(np.abs(s["bank"]) <= scenario.aircraft.max_bank + 1e-12)
        rate = dynamics.GRAVITY * np.tan(s["bank"][:-1]) / scenario.aircraft.speed
        np.testing.assert_allclose(np.diff(s["heading"]), rate * scenario.flight.dt, atol=1e-12)
        step = np.hypot(np.diff(s["x"]), np.diff(s["y"]))
        np.testing.assert_allclose(step, scenario.aircraft.speed * scenario.flight.dt)


def fig3_scenario(scenario):
    """The paper's Fig. 3: from (0, 0, 150) heading +x to (-300, 0, 150), |phi| <= 45 deg."""
    flight = replace(scenario.flight, start=(0.0, 0.0), goal=(-300.0, 0.0), initial_heading=0.0)
    aircraft = replace(scenario.aircraft, max_bank=math.radians(45.0))
    return scenario.with_changes(flight=flight, aircraft=aircraft, buildings=())


def test_fig3_rifds_turns_gradually_while_ifds_points_at_the_goal(scenario):
    case = fig3_scenario(scenario)
    ifds = rifds.ifds_path(case, np.zeros(0))
    # IFDS: the very first step already heads straight for the goal behind the aircraft.
    first_step = ifds[1] - ifds[0]
    np.testing.assert_allclose(first_step, [-20.0 * 0.1, 0.0, 0.0], atol=1e-12)
    s = rifds.reference_rollout(case, np.zeros(0)).samples
    bank = np.abs(s["bank"][:-1])
    # RIFDS: it turns at the bank limit until it faces the goal, then flies level.
    turning = bank > math.radians(44.999)
    assert turning[:50].all()
    turn_steps = int(np.argmin(turning))
    half_turn = math.pi / (dynamics.GRAVITY * math.tan(math.radians(45)) / 20.0) / 0.1
    # More than a half turn: the goal's bearing moves while the aircraft circles.
    assert half_turn < turn_steps < 1.25 * half_turn
    after = slice(turn_steps + 1, None)
    bearing = np.arctan2(-s["y"][after], -300.0 - s["x"][after])
    np.testing.assert_allclose(dynamics.wrap_angle(s["heading"][after] - bearing), 0, atol=0.05)
    radius = 20.0**2 / (dynamics.GRAVITY * math.tan(math.radians(45)))
    assert np.max(np.abs(s["y"])) == pytest.approx(2 * radius, rel=0.02)
    assert s["x"].max() > 0.9 * radius  # it overshoots forward before coming round
    assert math.hypot(s["x"][-1] + 300, s["y"][-1]) < case.flight.arrival_radius


def test_energy_is_the_integral_of_power_and_shadow_means_no_input(scenario):
    found_shadow = False
    for params in random_population(scenario, 8, seed=5):
        s = rifds.reference_rollout(scenario, params).samples
        integral = scenario.aircraft.initial_energy + np.concatenate(
            [[0.0], np.cumsum((s["p_in"][:-1] - s["p_out"][:-1]) * scenario.flight.dt)]
        )
        np.testing.assert_allclose(s["energy"], integral, rtol=1e-12, atol=1e-9)
        for k in np.flatnonzero(s["shadow"]):
            sun = SunPosition(s["sun_elevation"][k], s["sun_azimuth"][k])
            point = np.array([s["x"][k], s["y"][k], s["z"][k]])
            assert in_shadow(point, sun, scenario.buildings)
            assert s["p_in"][k] == 0.0
            found_shadow = True
        sunlit = ~s["shadow"]
        assert np.all(s["p_in"][sunlit] > 0)
    assert found_shadow


@pytest.mark.parametrize(
    "shadow_rule, wind",
    [("paper", STILL_AIR), ("diffuse", STILL_AIR), ("paper", Wind(7.0, math.radians(200.0)))],
    ids=["paper", "diffuse", "paper-in-a-wind"],
)
def test_batched_rollout_matches_the_reference(scenario, shadow_rule, wind):
    case = scenario.with_changes(sky=replace(scenario.sky, shadow_rule=shadow_rule), wind=wind)
    population = random_population(case, 12, seed=7)
    constants = rifds.rollout_constants(case)
    batch = rifds.batched_rollout(constants, population)
    assert set(batch.outcome) >= {rifds.ARRIVED, rifds.COLLIDED}
    for i, params in enumerate(population):
        reference = rifds.reference_rollout(case, params, constants.timeline)
        s = reference.samples
        assert batch.outcome[i] == reference.outcome
        assert batch.n_steps[i] == reference.n_steps
        assert batch.shadow_steps[i] == np.count_nonzero(s["shadow"][:-1])
        assert batch.energy_final[i] == pytest.approx(s["energy"][-1], abs=1e-9, rel=1e-9)
        assert batch.energy_min[i] == pytest.approx(s["energy"].min(), abs=1e-9, rel=1e-9)
        distance = math.hypot(case.flight.goal[0] - s["x"][-1], case.flight.goal[1] - s["y"][-1])
        assert batch.goal_distance[i] == pytest.approx(distance, abs=1e-9)


def test_batched_rollout_matches_the_reference_with_an_influence_ratio(scenario):
    """The kernel's flow over the buildings selected by the ratio (``ws.active``) is the
    reference's to the last bit."""
    case = scenario.with_changes(planner=replace(scenario.planner, influence_ratio=3.0))
    population = random_population(case, 12, seed=8)
    constants = rifds.rollout_constants(case)
    batch = rifds.batched_rollout(constants, population)
    for i, params in enumerate(population):
        reference = rifds.reference_rollout(case, params, constants.timeline)
        s = reference.samples
        assert (batch.outcome[i], batch.n_steps[i]) == (reference.outcome, reference.n_steps)
        assert (batch.energy_final[i], batch.energy_min[i]) == (s["energy"][-1], s["energy"].min())


#: Flies populations with numba's allocation statistics on (they must be switched on before
#: numba is imported, hence a process of its own) and prints, per city, whether the kernel
#: took the grid's local pass and the arrays allocated and freed meanwhile, after a first
#: call that loads the compiled code. The cities: the default, Helsinki (a ground grid), and
#: a lattice of towers with an influence ratio (the local pass).
COUNT_ALLOCATIONS = """
import math
from dataclasses import replace
import numpy as np
from numba.core.runtime import rtsys
from suav_sitl import rifds
from suav_sitl.scenario import Building, default_scenario, embedded_scenario
default = default_scenario()
ends = (default.flight.start, default.flight.goal)
towers = tuple(
    Building(f"T{i}-{j}", "cuboid", (60.0 * i, 60.0 * j, 100.0), (10.0, 10.0, 100.0), (2, 2, 2))
    for i in range(-2, 15) for j in range(-2, 15)
    if min(math.dist((60.0 * i, 60.0 * j), end) for end in ends) > 80.0  # clear of both ends
)
lattice = default.with_changes(
    buildings=towers, planner=replace(default.planner, influence_ratio=10.0)
)
for case in (default, embedded_scenario("helsinki"), lattice):
    p = case.planner
    low = np.tile([p.rho_bounds[0], p.sigma_bounds[0], p.theta_bounds[0]], len(case.buildings))
    high = np.tile([p.rho_bounds[1], p.sigma_bounds[1], p.theta_bounds[1]], len(case.buildings))
    population = low + np.random.default_rng(3).random((16, low.size)) * (high - low)
    constants = rifds.rollout_constants(case)
    rifds.batched_rollout(constants, population[:1])
    before = rtsys.get_allocation_stats()
    for _ in range(3):
        rifds.batched_rollout(constants, population)
    after = rtsys.get_allocation_stats()
    print(int(constants.kernel.local_pass), after.alloc - before.alloc, after.free - before.free)
"""


def test_the_kernel_frees_every_array_it_allocates():
    """The kernel keeps no reference counts (rollout._fly_one): its caller's arrays must
    still be freed, each exactly once, with or without a ground grid and the local pass."""
    env = {**os.environ, "NUMBA_NRT_STATS": "1"}
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run(
        [sys.executable, "-c", COUNT_ALLOCATIONS], env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    rows = [[int(n) for n in line.split()] for line in out.stdout.splitlines()]
    assert [local_pass for local_pass, _, _ in rows] == [0, 0, 1]
    per_candidate = len(rifds.Workspace._fields) + 1  # a workspace and the reaction terms
    for _, allocated, freed in rows:
        assert allocated >= 3 * 16 * per_candidate
        assert freed == allocated


def test_step_cap_ends_a_rollout(scenario):
    tight = scenario.with_changes(flight=replace(scenario.flight, step_cap_factor=1.01))
    population = random_population(tight, 20, seed=2)
    batch = rifds.batched_rollout(rifds.rollout_constants(tight), population)
    capped = batch.outcome == rifds.STEP_CAP
    assert capped.any()
    assert np.all(batch.n_steps[capped] == tight.flight.max_steps(tight.aircraft.speed))


def test_a_plan_flies_round_a_turned_slab_without_entering_it(scenario):
    """A long slab turned 30 deg across the straight line; the planner goes round it, and
    the batched kernel agrees with the reference rollout on the turned building."""
    from suav_sitl.planner import plan

    slab = Building(
        "slab",
        "cuboid",
        (375.0, 375.0, 100.0),
        (160.0, 25.0, 100.0),
        (3.0, 3.0, 3.0),
        yaw=math.radians(-30.0),
    )
    case = scenario.with_changes(buildings=(slab,))
    straight = np.linspace(case.flight.start_point, case.flight.goal_point, 200)
    assert np.any(gamma(straight, case.buildings) <= 1.0)  # the straight line is blocked
    result = plan(case, method="pso", seed=3, pop_size=20, max_iter=8)
    assert result.feasible
    s = result.samples
    # Between samples 2 m apart the path bulges by mm: check densely interpolated points too.
    t = np.linspace(0.0, 1.0, 5)[:, None]
    xy = np.column_stack([s["x"], s["y"]])
    dense = (xy[:-1, None, :] * (1 - t) + xy[1:, None, :] * t).reshape(-1, 2)
    points = np.column_stack([dense, np.full(len(dense), case.flight.height)])
    assert np.all(gamma(points, case.buildings) > 1.0)
    population = random_population(case, 12, seed=4)
    constants = rifds.rollout_constants(case)
    batch = rifds.batched_rollout(constants, population)
    for p, params in enumerate(population):
        reference = rifds.reference_rollout(case, params, constants.timeline)
        assert batch.outcome[p] == reference.outcome
        assert batch.n_steps[p] == reference.n_steps
        assert batch.energy_final[p] == pytest.approx(reference.samples["energy"][-1], abs=1e-9)


def scattered_towers(scenario, K: int, seed: int):
    """K turned towers taller than the flight height, with start and goal kept clear."""
    rng = np.random.default_rng(seed)
    start, goal = np.asarray(scenario.flight.start), np.asarray(scenario.flight.goal)
    towers = []
    while len(towers) < K:
        centre = rng.uniform(-100.0, 850.0, 2)
        if min(np.linalg.norm(centre - start), np.linalg.norm(centre - goal)) < 80.0:
            continue
        height = rng.uniform(160.0, 260.0)
        a, b = rng.uniform(8.0, 20.0, 2)
        towers.append(
            Building(
                f"T{len(towers)}",
                "cuboid",
                (float(centre[0]), float(centre[1]), height / 2),
                (a, b, height / 2),
                (3.0, 3.0, 3.0),
                yaw=rng.uniform(-math.pi, math.pi),
            )
        )
    return tuple(towers)


@pytest.mark.parametrize(
    "ratio, path_bound, heading_bound", [(1e3, 0.5, 0.01), (1e4, 0.1, 3e-3), (1e6, 1e-3, 1e-4)]
)
def test_the_local_flow_stays_close_to_the_full_sum(scenario, ratio, path_bound, heading_bound):
    """Leaving out buildings whose Gamma - 1 is over ``ratio`` times the nearest one's moves
    a 150-building path by less than ``path_bound`` [m] and the flow's heading anywhere by
    less than ``heading_bound`` [rad]. Measured: paths 0.06, 0.017 and 1.4e-4 m; headings
    3.3e-3, 1.1e-3 and 3.4e-5 rad over 2000 points."""
    city = scenario.with_changes(buildings=scattered_towers(scenario, 150, seed=150))
    local = city.with_changes(planner=replace(city.planner, influence_ratio=ratio))
    rng = np.random.default_rng(7)
    for _ in range(3):
        params = np.tile([5.0, 5.0, 1.5], 150) + rng.uniform(-3.0, 3.0, 450)
        full_path = rifds.reference_rollout(city, params).samples
        local_path = rifds.reference_rollout(local, params).samples
        n = min(len(full_path["x"]), len(local_path["x"]))
        gap = np.hypot(
            full_path["x"][:n] - local_path["x"][:n], full_path["y"][:n] - local_path["y"][:n]
        )
        assert gap.max() < path_bound
        assert abs(len(full_path["x"]) - len(local_path["x"])) <= 1
    # The heading of the flow itself, over the city, with the grid's local Gamma pass.
    from suav_sitl.buildings import as_arrays, vertical_terms_into

    geometry = as_arrays(city.buildings).geometry
    assert geometry.grid_nx > 0
    ws = rifds.workspace(150)
    vertical_terms_into(150.0, geometry, ws.vertical)
    worst = 0.0
    for x, y in rng.uniform(-50.0, 800.0, (300, 2)):
        args = (x, y, 150.0, 750.0, 750.0, 150.0, 20.0, params, geometry)
        rifds.gammas_near(x, y, ws.vertical, geometry, math.inf, ws)
        if ws.lowest[0] <= 1.0:
            continue
        full_heading = rifds.flow_heading(*args, math.inf, ws)
        rifds.gammas_near(x, y, ws.vertical, geometry, ratio, ws)
        local_heading = rifds.flow_heading(*args, ratio, ws)
        worst = max(worst, abs(float(dynamics.wrap_angle(full_heading - local_heading))))
    assert worst < heading_bound


@pytest.mark.parametrize("ratio", [10.0, 1e3, 1e6])
def test_the_grids_local_gamma_pass_selects_what_the_full_pass_selects(scenario, ratio):
    """The rings of ground-grid cells stop only when no building outside them could be
    selected or be the nearest: the influential set and the smallest Gamma are the full
    pass's, at points between, beside and inside buildings."""
    from suav_sitl.buildings import as_arrays, gamma, vertical_terms_into

    K = rifds.flow.LOCAL_PASS_MIN_BUILDINGS + 50
    city = scenario.with_changes(buildings=scattered_towers(scenario, K, seed=151))
    geometry = as_arrays(city.buildings).geometry
    assert geometry.grid_nx > 0
    ws = rifds.workspace(K)
    vertical_terms_into(150.0, geometry, ws.vertical)
    rng = np.random.default_rng(9)
    points = rng.uniform(-120.0, 870.0, (2000, 2))
    searched = []
    exact = gamma(np.column_stack([points, np.full(len(points), 150.0)]), city.buildings)
    for (x, y), row in zip(points, exact, strict=True):
        rifds.gammas_near(x, y, ws.vertical, geometry, ratio, ws)
        searched.append(ws.count[0])
        assert ws.lowest[0] == pytest.approx(row.min(), rel=1e-12)
        expected = set(np.flatnonzero(row - 1.0 <= ratio * (row.min() - 1.0)))
        n = rifds.select_influential(
            ws.gammas, ws.candidates, ws.count[0], ws.lowest[0], ratio, ws.active, ws.shifted
        )
        assert set(ws.active[:n]) == expected
        np.testing.assert_allclose(ws.gammas[ws.active[:n]], row[ws.active[:n]], rtol=1e-12)
    assert np.mean(exact.min(axis=1) <= 1.0) > 0.01  # some points are inside buildings
    assert np.median(searched) < K  # the rings leave buildings out
