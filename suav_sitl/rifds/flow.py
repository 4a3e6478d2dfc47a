"""The disturbed flow of IFDS (eqs. 18-27), compiled, and its numpy wrappers.

See :mod:`suav_sitl.rifds` for the references and ``docs/paper-corrections.md`` for the
readings of the printed equations.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from suav_sitl.buildings import (
    BuildingArrays,
    Geometry,
    as_arrays,
    gamma_parts,
    gamma_sum,
    gradient_of,
    gradient_of_parts,
    gradient_terms,
    level_gammas_parts_into,
    turned_offsets,
    vertical_terms_into,
)

# ---------------------------------------------------------------------------------------------
# The flow (eqs. 18-27), compiled
# ---------------------------------------------------------------------------------------------


@numba.njit(cache=True, inline="always")
def goal_flow_at(x, y, z, goal_x, goal_y, goal_z, speed):
    """Original fluid speed u = -V (xi - xi_d) / d toward the goal (eq. 18) [m/s]."""
    ux, uy, uz = goal_x - x, goal_y - y, goal_z - z
    distance = math.sqrt(ux * ux + uy * uy + uz * uz)
    return speed * ux / distance, speed * uy / distance, speed * uz / distance


@numba.njit(cache=True, inline="always")
def tangent_at(nx, ny, nz, theta):
    """Tangent t_k = Omega [cos theta, sin theta, 0]^T (eqs. 22-24), frame columns normalised.

    The frame's x' axis is t_k1 = (n_y, -n_x, 0), its y' axis t_k2 = (n_x n_z, n_y n_z,
    -n_x^2 - n_y^2), each divided by its length so that theta is a true angle [rad].
    """
    return tangent_of(nx, ny, nz, math.cos(theta), math.sin(theta))


@numba.njit(cache=True, inline="always")
def tangent_of(nx, ny, nz, cos_theta, sin_theta):
    """:func:`tangent_at` from cos(theta) and sin(theta), which stay the same along a path.

    Where the normal is vertical (right above a building's axis) the frame is undefined,
    and the tangent is taken as 0 (``docs/paper-corrections.md``, eqs. 22-24).
    """
    t1_norm = math.sqrt(ny * ny + nx * nx)
    if t1_norm == 0.0:
        return 0.0, 0.0, 0.0
    t1x, t1y = ny / t1_norm, -nx / t1_norm
    t2x, t2y, t2z = nx * nz, ny * nz, -(nx * nx) - ny * ny
    t2_norm = math.sqrt(t2x * t2x + t2y * t2y + t2z * t2z)
    c, s = cos_theta, sin_theta
    return c * t1x + s * t2x / t2_norm, c * t1y + s * t2y / t2_norm, s * t2z / t2_norm


#: Below this many buildings a pass over all of them costs less than the search of grid
#: rings (tools/results/bench_city.md: slower at 50 and 100 buildings, faster at 300).
LOCAL_PASS_MIN_BUILDINGS = 200


class Workspace(NamedTuple):
    """Working arrays of the flow at one point, one entry per building (K,).

    :func:`gammas_near` fills ``gammas`` of the buildings ``candidates[:count[0]]`` and the
    smallest Gamma of all, ``lowest[0]``; :func:`modulated_flow` takes them from there.
    """

    gammas: np.ndarray  # Gamma_k of the candidates
    shifted: np.ndarray  # Gamma - 1 of the buildings taken into account, in ``active`` order
    weights: np.ndarray  # omega of the buildings taken into account, in ``active`` order
    active: np.ndarray  # indices of the buildings taken into account (int)
    vertical: np.ndarray  # the vertical terms of eq. 1 at the flight height
    candidates: np.ndarray  # buildings whose Gamma is known at the point (int)
    count: np.ndarray  # (1,) int: how many candidates
    lowest: np.ndarray  # (1,) the smallest Gamma over every building
    mark: np.ndarray  # (K,) int: the visit a building was last seen in
    visit: np.ndarray  # (1,) int: the current visit
    parts: np.ndarray  # (4, K): u/a, v/b, (u/a)^(2d), (v/b)^(2e) of the candidates' Gamma
    bent: np.ndarray  # (3, K): M_k u of each building taken into account, in ``active`` order


@numba.njit(cache=True)
def workspace(K: int) -> Workspace:
    """A :class:`Workspace` for K buildings."""
    size = max(K, 1)
    return Workspace(
        np.empty(size),
        np.empty(size),
        np.empty(size),
        np.empty(size, np.int64),
        np.empty(size),
        np.empty(size, np.int64),
        np.zeros(1, np.int64),
        np.full(1, np.inf),
        np.zeros(size, np.int64),
        np.zeros(1, np.int64),
        np.empty((4, size)),
        np.empty((3, size)),
    )


@numba.njit(cache=True, inline="always")
def gammas_near(x, y, vertical, g: Geometry, influence_ratio, ws: Workspace) -> None:
    """Gamma at (x, y) of the buildings that can matter there, on a level whose vertical
    terms of eq. 1 are ``vertical``; into ``ws`` (see :class:`Workspace` and
    :func:`_gammas_near`)."""
    count, lowest = _gammas_near(
        x, y, vertical, g, influence_ratio, ws.gammas, ws.candidates, ws.mark, ws.visit, ws.parts
    )
    ws.count[0] = count
    ws.lowest[0] = lowest


# This and the other compiled functions here that the rollout kernel calls without inlining
# (select_influential, weights_into, reaction_terms_into) keep no reference counts
# (``_nrt=False``), whoever compiles them first: they allocate nothing and borrow every
# array from their caller (numpy arrays: a list would need the runtime); see
# rifds.rollout._fly_one.
@numba.njit(cache=True, error_model="python", _nrt=False)
def _gammas_near(
    x, y, vertical, g: Geometry, influence_ratio, gammas, candidates, mark, visit, parts
):
    """Gamma at (x, y) of the buildings that can matter there, on a level whose vertical
    terms of eq. 1 are ``vertical``: into ``gammas`` (and their pieces into ``parts``, see
    :func:`level_gamma_parts`) for the buildings listed in ``candidates``; returns (their
    count, the smallest Gamma of all buildings). ``mark`` and ``visit`` keep count of the
    buildings already seen in this call.

    With ``influence_ratio`` = inf, without a ground grid, off the grid, or with fewer than
    :data:`LOCAL_PASS_MIN_BUILDINGS` buildings: every building.
    Otherwise the grid's cells are taken in rings about the point until the buildings
    outside them are shown to be neither inside nor influential: such a building's centre
    lies at least d from the point, d the distance to the edge of the rings, so its Gamma is
    at least (d / (sqrt(2) A))^(2 e) (A the widest half-axis, e the flattest exponent of the
    city; at least one of |u|, |v| is d / sqrt(2)). Once that bound B has B > 1 and
    B - 1 > ratio (Gamma_min - 1), the buildings left out could not have been selected.
    """
    K = g.center.shape[0]
    cell = g.cell
    i0 = int(math.floor((x - g.grid_x) / cell)) if g.grid_nx > 0 else -1
    j0 = int(math.floor((y - g.grid_y) / cell)) if g.grid_nx > 0 else -1
    on_grid = 0 <= i0 < g.grid_nx and 0 <= j0 < g.grid_ny
    if influence_ratio == math.inf or not on_grid or K < LOCAL_PASS_MIN_BUILDINGS:
        lowest = level_gammas_parts_into(x, y, vertical, g, gammas, parts)
        for k in range(K):
            candidates[k] = k
        return K, lowest
    visit[0] += 1
    stamp, count, lowest = visit[0], 0, math.inf
    reach = math.sqrt(2.0) * g.widest
    for ring in range(max(g.grid_nx, g.grid_ny)):
        for i in range(max(i0 - ring, 0), min(i0 + ring, g.grid_nx - 1) + 1):
            edge_row = abs(i - i0) == ring
            step = 1 if edge_row else 2 * ring
            for j in range(j0 - ring, j0 + ring + 1, max(step, 1)):
                if j < 0 or j >= g.grid_ny:
                    continue
                cell_index = i * g.grid_ny + j
                for item in range(g.cell_start[cell_index], g.cell_start[cell_index + 1]):
                    k = g.cell_items[item]
                    if mark[k] == stamp:
                        continue
                    mark[k] = stamp
                    u, v = turned_offsets(
                        x - g.center[k, 0], y - g.center[k, 1], g.cos_yaw[k], g.sin_yaw[k]
                    )
                    u_a, v_b, power_u, power_v = gamma_parts(
                        u, v, g.axes[k, 0], g.axes[k, 1], g.exponents[k, 0], g.exponents[k, 1]
                    )
                    parts[0, k] = u_a
                    parts[1, k] = v_b
                    parts[2, k] = power_u
                    parts[3, k] = power_v
                    value = gamma_sum(power_u, power_v, vertical[k])
                    gammas[k] = value
                    candidates[count] = k
                    count += 1
                    lowest = min(lowest, value)
        west = x - (g.grid_x + (i0 - ring) * cell) if i0 - ring > 0 else math.inf
        east = g.grid_x + (i0 + ring + 1) * cell - x if i0 + ring < g.grid_nx - 1 else math.inf
        south = y - (g.grid_y + (j0 - ring) * cell) if j0 - ring > 0 else math.inf
        north = g.grid_y + (j0 + ring + 1) * cell - y if j0 + ring < g.grid_ny - 1 else math.inf
        distance = min(west, east, south, north)
        if distance == math.inf:
            break  # the rings cover the grid: every building was seen
        if distance >= reach:
            bound = (distance / reach) ** (2.0 * g.flattest)
            if bound > 1.0 and bound - 1.0 > influence_ratio * (lowest - 1.0):
                break
    return count, lowest


@numba.njit(cache=True, error_model="python", _nrt=False)
def select_influential(gammas, candidates, count, lowest, influence_ratio, active, shifted):
    """Of the ``count`` buildings ``candidates`` (Gamma in ``gammas``, the smallest of all
    ``lowest``), those with Gamma - 1 <= ratio (lowest - 1): their number n, their indices
    in ``active[:n]`` and their Gamma - 1 in ``shifted[:n]``.

    A building left out has Gamma_j - 1 > R (Gamma_k - 1) for the nearest k, so its
    unnormalised weight of eq. 20 is below 1 / (1 + R) of that building's factor.
    """
    limit = influence_ratio * (lowest - 1.0)
    n = 0
    for c in range(count):
        k = candidates[c]
        excess = gammas[k] - 1.0
        if excess <= limit:
            active[n] = k
            shifted[n] = excess
            n += 1
    return n


# The numpy error model, whoever compiles it first: with the python one the kernel is 7 %
# slower (every ratio tests for a zero divisor), and a point on a building's surface
# (Gamma - 1 = 0) gets its weights instead of a ZeroDivisionError from the unused 0 / 0 of
# i = k.
@numba.njit(cache=True, error_model="numpy", _nrt=False)
def weights_into(shifted, n, weights):
    """Weights omega of eq. 20 from Gamma - 1 of n buildings (``shifted[:n]``), normalised
    to sum 1, written to ``weights[:n]``."""
    # omega_k = prod_{i != k} s_i / (s_i + s_k), the factors taken in the order of i; the
    # loop over k runs innermost so that it vectorises (a factor 1 stands for i = k, and
    # multiplying by 1 is exact: the same numbers as the product over i != k).
    for k in range(n):
        weights[k] = 1.0
    for i in range(n):
        s_i = shifted[i]
        for k in range(n):
            ratio = s_i / (s_i + shifted[k])
            weights[k] *= 1.0 if k == i else ratio
    total = 0.0
    for k in range(n):
        total += weights[k]
    for k in range(n):
        weights[k] = weights[k] / total


@numba.njit(cache=True, inline="always")
def modulated_flow(x, y, z, ux, uy, uz, params, g: Geometry, influence_ratio, ws: Workspace):
    """M_bar u at (x, y, z) [m] for the flow u [m/s] (eqs. 19-25).

    M_k = I - n n^T / (Gamma^(1/rho) n^T n) + t n^T / (Gamma^(1/sigma) |t| |n|), summed with
    the weights of eq. 20 over the buildings whose influence is not negligible here (see
    :func:`select_influential`; all of them with ``influence_ratio`` = inf). ``params``
    holds (rho_k, sigma_k, theta_k) per building. ``ws`` must hold the Gamma values at
    (x, y, z) (:func:`gammas_near` with the same ratio). With no buildings the flow is u.
    """
    return _bent_flow(x, y, z, ux, uy, uz, params, False, g, influence_ratio, ws)


#: Rows of :func:`reaction_terms_into`'s terms: rho, sigma, cos theta, sin theta, then the
#: factors of :func:`~suav_sitl.buildings.gradient_terms`; a row holds one term of every
#: building, so that the loop over buildings reads each term contiguously.
TERMS = 7


@numba.njit(cache=True, error_model="python", _nrt=False)
def reaction_terms_into(params, z, g: Geometry, out) -> None:
    """(rho_k, sigma_k, cos theta_k, sin theta_k) and the gradient factors at height z [m]
    (:func:`~suav_sitl.buildings.gradient_terms`) of every building, (:data:`TERMS`, K),
    from a path's ``params`` (3K,): what :func:`prepared_flow` takes, computed once per path.
    """
    center, axes, exponents = g.center, g.axes, g.exponents
    for k in range(out.shape[1]):
        theta = params[3 * k + 2]
        out[0, k] = params[3 * k]
        out[1, k] = params[3 * k + 1]
        out[2, k] = math.cos(theta)
        out[3, k] = math.sin(theta)
        out[4, k], out[5, k], out[6, k] = gradient_terms(
            axes[k, 0],
            axes[k, 1],
            axes[k, 2],
            exponents[k, 0],
            exponents[k, 1],
            exponents[k, 2],
            z - center[k, 2],
        )


@numba.njit(cache=True, inline="always")
def prepared_flow(x, y, z, ux, uy, uz, terms, g: Geometry, influence_ratio, ws: Workspace):
    """:func:`modulated_flow` with the reaction given as :func:`reaction_terms_into`'s
    ``terms`` (for the height z) and the normals from the pieces of Gamma in ``ws.parts``:
    the same numbers, without a cosine, a sine and seven divisions per building and step."""
    return _bent_flow(x, y, z, ux, uy, uz, terms, True, g, influence_ratio, ws)


@numba.njit(cache=True, inline="always")
def _bent_flow(x, y, z, ux, uy, uz, reaction, prepared, g: Geometry, influence_ratio, ws):
    """The body of :func:`modulated_flow` (``reaction`` its params, ``prepared`` False) and
    of :func:`prepared_flow` (``reaction`` its (TERMS, K) terms, ``prepared`` True)."""
    K = g.center.shape[0]
    if K == 0:
        return ux, uy, uz
    gammas, shifted = ws.gammas, ws.shifted
    if influence_ratio == math.inf:  # the paper's sum over every building
        n = K
        for k in range(K):
            shifted[k] = gammas[k] - 1.0
    else:
        n = select_influential(
            gammas, ws.candidates, ws.count[0], ws.lowest[0], influence_ratio, ws.active, shifted
        )
    weights_into(shifted, n, ws.weights)
    if prepared:
        bent = ws.bent
        every = influence_ratio == math.inf
        prepared_terms_into(
            ux, uy, uz, reaction, ws.parts, gammas, g.cos_yaw, g.sin_yaw, ws.active, n, every, bent
        )
        return weighted_sum(ws.weights, bent, n)
    center, axes, exponents = g.center, g.axes, g.exponents
    flow_x, flow_y, flow_z = 0.0, 0.0, 0.0
    for j in range(n):
        k = j if influence_ratio == math.inf else ws.active[j]
        # buildings.gradient_at(x, y, z, k, g) written out: a compiled call that passes the
        # arrays costs more than the gradient itself (tools/results/bench_planner.md).
        cos_yaw, sin_yaw = g.cos_yaw[k], g.sin_yaw[k]
        u, v = turned_offsets(x - center[k, 0], y - center[k, 1], cos_yaw, sin_yaw)
        nx, ny, nz = gradient_of(
            u,
            v,
            z - center[k, 2],
            axes[k, 0],
            axes[k, 1],
            axes[k, 2],
            exponents[k, 0],
            exponents[k, 1],
            exponents[k, 2],
            cos_yaw,
            sin_yaw,
        )
        rho, sigma, theta = reaction[3 * k], reaction[3 * k + 1], reaction[3 * k + 2]
        fx, fy, fz = _modulation_term(
            nx, ny, nz, ux, uy, uz, gammas[k], rho, sigma, math.cos(theta), math.sin(theta)
        )
        w = ws.weights[j]
        flow_x += w * fx
        flow_y += w * fy
        flow_z += w * fz
    return flow_x, flow_y, flow_z


@numba.njit(cache=True, inline="always")
def weighted_sum(weights, bent, n):
    """M_bar u = sum_j omega_j M_j u (eqs. 19 and 25) [m/s] from n buildings' terms
    ``bent[:, :n]`` and their weights, added in order."""
    flow_x, flow_y, flow_z = 0.0, 0.0, 0.0
    for j in range(n):
        w = weights[j]
        flow_x += w * bent[0, j]
        flow_y += w * bent[1, j]
        flow_z += w * bent[2, j]
    return flow_x, flow_y, flow_z


@numba.njit(cache=True, inline="always")
def prepared_terms_into(ux, uy, uz, terms, parts, gammas, cos_yaw, sin_yaw, active, n, every, out):
    """M_k u (eq. 21) of n buildings into the columns of ``out`` (3, K): buildings 0..n-1
    if ``every``, else ``active[:n]``; from :func:`reaction_terms_into`'s ``terms`` and the
    pieces of Gamma in ``parts`` (see :func:`prepared_flow`).

    A loop of its own, ahead of the weighted sum: the same operations in the same order as
    :func:`modulated_flow`'s loop, which interleaves them with the sum, and in the rollout
    kernel about 15 % faster (tools/results/bench_planner.md): the buildings' chains of
    roots, divisions, log and exps no longer wait on the running sum.
    """
    if every:
        for k in range(n):
            _prepared_term_into(ux, uy, uz, terms, parts, gammas, cos_yaw, sin_yaw, k, k, out)
    else:
        for j in range(n):
            k = active[j]
            _prepared_term_into(ux, uy, uz, terms, parts, gammas, cos_yaw, sin_yaw, k, j, out)


@numba.njit(cache=True, inline="always")
def _prepared_term_into(ux, uy, uz, terms, parts, gammas, cos_yaw, sin_yaw, k, j, out):
    """M_k u of building k into column j of ``out``."""
    nx, ny, nz = gradient_of_parts(
        parts[0, k],
        parts[1, k],
        parts[2, k],
        parts[3, k],
        terms[4, k],
        terms[5, k],
        terms[6, k],
        cos_yaw[k],
        sin_yaw[k],
    )
    out[0, j], out[1, j], out[2, j] = _modulation_term(
        nx, ny, nz, ux, uy, uz, gammas[k], terms[0, k], terms[1, k], terms[2, k], terms[3, k]
    )


@numba.njit(cache=True, inline="always")
def modulation_term(nx, ny, nz, ux, uy, uz, gamma, rho, sigma, theta):
    """M_k u for one building (eq. 21) from its normal n_k, Gamma_k and (rho, sigma, theta)."""
    return _modulation_term(
        nx, ny, nz, ux, uy, uz, gamma, rho, sigma, math.cos(theta), math.sin(theta)
    )


@numba.njit(cache=True, inline="always")
def _modulation_term(nx, ny, nz, ux, uy, uz, gamma, rho, sigma, cos_theta, sin_theta):
    """:func:`modulation_term` from cos(theta) and sin(theta)."""
    n_sq = nx * nx + ny * ny + nz * nz
    n_norm = math.sqrt(n_sq)
    tx, ty, tz = tangent_of(nx, ny, nz, cos_theta, sin_theta)
    t_norm = math.sqrt(tx * tx + ty * ty + tz * tz)
    # Gamma^(1/rho) as exp(log(Gamma) / rho): one log for both powers.
    log_gamma = math.log(gamma)
    n_dot_u = nx * ux + ny * uy + nz * uz
    repulse = n_dot_u / (math.exp(log_gamma / rho) * n_sq)
    # No tangent, no tangential term (a vertical normal: see tangent_of).
    tangent = 0.0 if t_norm == 0.0 else n_dot_u / (math.exp(log_gamma / sigma) * t_norm * n_norm)
    return (
        ux - nx * repulse + tx * tangent,
        uy - ny * repulse + ty * tangent,
        (uz - nz * repulse + tz * tangent),
    )


@numba.njit(cache=True, inline="always")
def level_heading(flow_x, flow_y):
    """Heading command psi_c = atan2(u_y, u_x) of a flow with u_z forced to 0 (eq. 27) [rad]."""
    return math.atan2(flow_y, flow_x)


@numba.njit(cache=True, inline="always")
def flow_heading(
    x, y, z, goal_x, goal_y, goal_z, speed, params, g: Geometry, influence_ratio, ws: Workspace
):
    """Heading command psi_c = atan2(u_y, u_x) of the level disturbed flow (eq. 27) [rad]."""
    ux, uy, uz = goal_flow_at(x, y, z, goal_x, goal_y, goal_z, speed)
    flow_x, flow_y, _ = modulated_flow(x, y, z, ux, uy, uz, params, g, influence_ratio, ws)
    return level_heading(flow_x, flow_y)


@numba.njit(cache=True, inline="always")
def prepared_heading(
    x, y, z, goal_x, goal_y, goal_z, speed, terms, g: Geometry, influence_ratio, ws: Workspace
):
    """:func:`flow_heading` with the reaction as :func:`reaction_terms_into`'s ``terms``."""
    ux, uy, uz = goal_flow_at(x, y, z, goal_x, goal_y, goal_z, speed)
    flow_x, flow_y, _ = prepared_flow(x, y, z, ux, uy, uz, terms, g, influence_ratio, ws)
    return level_heading(flow_x, flow_y)


@numba.njit(cache=True, inline="always")
def goal_distance(x, y, goal_x, goal_y):
    """Horizontal distance to the goal [m] (the arrival test of Remark 5)."""
    return math.sqrt((goal_x - x) ** 2 + (goal_y - y) ** 2)


# ---------------------------------------------------------------------------------------------
# The flow for numpy callers
# ---------------------------------------------------------------------------------------------


def goal_flow(point: np.ndarray, goal: np.ndarray, speed: float) -> np.ndarray:
    """Original fluid speed u = -V (xi - xi_d) / d (eq. 18) [m/s], shape (3,)."""
    x, y, z = (float(v) for v in point)
    gx, gy, gz = (float(v) for v in goal)
    return np.array(goal_flow_at(x, y, z, gx, gy, gz, float(speed)))


def tangent_vector(normal: np.ndarray, theta: float) -> np.ndarray:
    """Tangent t_k = Omega [cos theta, sin theta, 0]^T of eqs. 22-24, frame columns normalised."""
    nx, ny, nz = (float(v) for v in normal)
    return np.array(tangent_at(nx, ny, nz, float(theta)))


def obstacle_weights(gammas: np.ndarray) -> np.ndarray:
    """Weights omega_k of eq. 20, normalised to sum 1."""
    shifted = np.asarray(gammas, dtype=float) - 1.0
    weights = np.empty_like(shifted)
    weights_into(shifted, len(shifted), weights)
    return weights


def modulation_matrix(point: np.ndarray, buildings: BuildingArrays, params) -> np.ndarray:
    """Total interfered modulation matrix M_bar = sum_k omega_k M_k (eqs. 19-24), (3, 3).

    Column j is M_bar applied to the unit vector e_j (see :func:`modulated_flow`).
    """
    arrays = as_arrays(buildings)
    params = np.ascontiguousarray(params, dtype=float).ravel()
    x, y, z = (float(v) for v in point)
    ws = workspace(len(arrays))
    vertical_terms_into(z, arrays.geometry, ws.vertical)
    gammas_near(x, y, ws.vertical, arrays.geometry, math.inf, ws)
    columns = [
        modulated_flow(x, y, z, *unit, params, arrays.geometry, math.inf, ws) for unit in np.eye(3)
    ]
    return np.array(columns).T


def disturbed_flow(
    point, goal, speed: float, buildings: BuildingArrays, params, influence_ratio: float = math.inf
) -> np.ndarray:
    """Disturbed fluid speed u_bar = M_bar u (eq. 25) [m/s]; u itself with no buildings.

    ``influence_ratio`` as the scenario's planner setting (see :func:`select_influential`).
    """
    arrays = as_arrays(buildings)
    u = goal_flow(point, goal, speed)
    x, y, z = (float(v) for v in point)
    params = np.ascontiguousarray(params, dtype=float).ravel()
    ws = workspace(len(arrays))
    vertical_terms_into(z, arrays.geometry, ws.vertical)
    gammas_near(x, y, ws.vertical, arrays.geometry, influence_ratio, ws)
    flow = modulated_flow(x, y, z, *u, params, arrays.geometry, influence_ratio, ws)
    return np.array(flow)
