"""PNG figures of plans: a top view over buildings and shadows, and stored energy over time."""

from __future__ import annotations

from collections.abc import Mapping
from itertools import cycle
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Patch, PathPatch  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402

from suav_sitl import dynamics, solar  # noqa: E402
from suav_sitl.buildings import footprint_outline  # noqa: E402
from suav_sitl.city.geometry import ring_area  # noqa: E402
from suav_sitl.plan import Plan  # noqa: E402
from suav_sitl.record.scene import superquadric_surface  # noqa: E402
from suav_sitl.scenario import Footprint, Scenario  # noqa: E402
from suav_sitl.shadow import shadow_outline  # noqa: E402

SUNLIT, SHADED = "#f2a900", "#3b4cc0"
SHADOW_FILL = "#b0b7c9"  # shadow regions at flight height, seen from above
#: How a path's steps in building shadow are marked (top and 3-D views), and their legend text.
SHADED_STEP = {"ls": "none", "marker": "o", "ms": 3, "mec": "black", "mew": 0.4}
SHADED_STEP_LABEL = "dark-edged: steps in building shadow"
#: The thick translucent line over the shaded spans of Fig. 8, and its legend text.
SHADED_SPAN = {"lw": 5, "alpha": 0.35}
SHADED_SPAN_LABEL = "thick: in building shadow"
FOOTPRINT, CONTEXT = "#8c7a6b", "#e3ddd2"  # real outlines: obstacles, low context buildings
FRAMEWORK_COLOURS = (
    "#d62728",
    "#2ca02c",
    "#1f77b4",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#ff7f0e",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
)


def draw_city(ax, scenario: Scenario, t: float = 0.0) -> None:
    """Buildings (tall ones dark) and their shadow regions at flight height at time ``t``.

    An imported city's real footprints are drawn under its superquadrics: the obstacles in
    brown, the low context buildings lighter.
    """
    sun, _ = dynamics.sun_and_sky(scenario, [t])
    sun = sun[0]
    height = scenario.flight.height
    for building in scenario.buildings:
        region = shadow_outline(building, sun, height)
        if len(region):
            ax.fill(region[:, 1], region[:, 0], color=SHADOW_FILL, alpha=0.55, lw=0, zorder=1)
    for footprint in scenario.footprints:
        ax.add_patch(_footprint_patch(footprint))
    # Over real outlines the superquadrics are see-through, so both can be seen.
    alpha = 0.5 if scenario.footprints else None
    for building in scenario.buildings:
        outline = footprint_outline(building)
        tall = building.top > height
        ax.fill(
            outline[:, 1],
            outline[:, 0],
            color="#4d4d4d" if tall else "#bdbdbd",
            ec="black",
            lw=0.6,
            alpha=alpha,
            zorder=2,
        )
        if not scenario.footprints:  # a city's many pieces are labelled by footprint below
            _label(ax, building.center[:2], f"{building.name}\n{building.top:.0f} m", tall)
    for footprint in scenario.footprints:
        if footprint.obstacle:
            centre = np.asarray(footprint.polygon, dtype=float).mean(axis=0)
            _label(ax, centre, f"{footprint.height:.0f} m", True)
    flight = scenario.flight
    ax.plot(flight.start[1], flight.start[0], "o", color="black", ms=7, zorder=5)
    ax.plot(flight.goal[1], flight.goal[0], "*", color="black", ms=12, zorder=5)
    ax.annotate("start", (flight.start[1], flight.start[0]), (8, -12), textcoords="offset points")
    ax.annotate("goal", (flight.goal[1], flight.goal[0]), (8, 4), textcoords="offset points")
    ax.set_aspect("equal")
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    az = np.degrees(float(sun.azimuth))
    el = np.degrees(float(sun.elevation))
    ax.set_title(f"shadows at {height:g} m: sun azimuth {az:.1f} deg, elevation {el:.1f} deg")


def _label(ax, xy, text: str, dark: bool) -> None:
    """A small label at local (x north, y east) [m]."""
    colour = "white" if dark else "black"
    ax.text(xy[1], xy[0], text, ha="center", va="center", fontsize=6.5, color=colour, zorder=3)


def _footprint_patch(footprint: Footprint) -> PathPatch:
    """A footprint's outline and courtyards (east across, north up) as one filled patch."""
    rings = [footprint.polygon, *footprint.holes]
    vertices, codes = [], []
    for k, ring in enumerate(rings):
        points = np.asarray(ring, dtype=float)[:, ::-1]
        clockwise = ring_area(points) < 0
        if clockwise != (k > 0):  # outer ring one way, holes the other: filled either rule
            points = points[::-1]
        vertices += [*points, points[0]]
        codes += [MplPath.MOVETO] + [MplPath.LINETO] * (len(points) - 1) + [MplPath.CLOSEPOLY]
    colour = FOOTPRINT if footprint.obstacle else CONTEXT
    return PathPatch(MplPath(vertices, codes), fc=colour, ec="#5a4a3c", lw=0.4, zorder=1.5)


def _shadow_coloured_path(ax, plan: Plan, width: float = 2.5) -> None:
    points = np.column_stack([plan.y, plan.x])
    segments = np.stack([points[:-1], points[1:]], axis=1)
    colours = np.where(plan.shadow[:-1], SHADED, SUNLIT)
    ax.add_collection(LineCollection(segments, colors=colours, linewidths=width, zorder=4))


def plot_top_view(scenario: Scenario, plans: Mapping[str, Plan], path: str | Path) -> Path:
    """Top view: buildings, shadow regions at flight height, and each path (``top_view_figure``)."""
    return _save(top_view_figure(scenario, plans), path)


def top_view_figure(scenario: Scenario, plans: Mapping[str, Plan]) -> Figure:
    """The top view of ``plot_top_view`` as a figure (Fig. 7's top view).

    A single plan is coloured by sunlit and shaded steps; several plans (Fig. 7) get one
    colour each, with their steps in building shadow marked by dots, and the legend names the
    marks and the shadow regions.
    """
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    draw_city(ax, scenario)
    if len(plans) == 1:
        ((label, plan),) = plans.items()
        _shadow_coloured_path(ax, plan)
        ax.plot([], [], color=SUNLIT, lw=2.5, label=f"{label}: sunlit")
        ax.plot([], [], color=SHADED, lw=2.5, label=f"{label}: in shadow")
        ax.legend(loc="lower right", fontsize=8)
    else:
        for colour, (label, plan) in zip(cycle(FRAMEWORK_COLOURS), plans.items()):
            ax.plot(plan.y, plan.x, color=colour, lw=2, label=label, zorder=4)
            shaded = plan.shadow.astype(bool)
            ax.plot(plan.y[shaded], plan.x[shaded], color=colour, zorder=4, **SHADED_STEP)
        ax.plot([], [], color="#bbbbbb", label=SHADED_STEP_LABEL, **SHADED_STEP)
        _legend_with_shadow_region(ax, scenario, SHADOW_FILL, 0.55, loc="lower right")
    return fig


def plot_energy(plans: Mapping[str, Plan], path: str | Path) -> Path:
    """Stored energy E_total over time for each plan, shaded spans marked (Fig. 8)."""
    return _save(energy_figure(plans), path)


def energy_figure(plans: Mapping[str, Plan]) -> Figure:
    """The figure of ``plot_energy``: E_total [J] against t [s], a thick translucent line over
    the steps in building shadow (named in the legend)."""
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for colour, (label, plan) in zip(cycle(FRAMEWORK_COLOURS), plans.items()):
        ax.plot(plan.t, plan.energy, color=colour, lw=1.8, label=label)
        shaded = np.ma.masked_where(~plan.shadow.astype(bool), plan.energy)
        ax.plot(plan.t, shaded, color=colour, **SHADED_SPAN)
    ax.plot([], [], color="grey", label=SHADED_SPAN_LABEL, **SHADED_SPAN)
    ax.axhline(0.0, color="black", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("stored energy E_total [J]")
    ax.set_title("stored energy over the flight")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _legend_with_shadow_region(ax, scenario: Scenario, colour: str, alpha: float, loc: str):
    """The axes' legend with one more entry: the shadow regions at flight height."""
    handles, labels = ax.get_legend_handles_labels()
    region = Patch(color=colour, alpha=alpha, lw=0)
    label = f"building shadow at {scenario.flight.height:g} m"
    ax.legend([*handles, region], [*labels, label], loc=loc, fontsize=8)


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def _superquadric_surface(building, n: int = 28):
    """Surface points of a building's superquadric Gamma = 1 (eq. 1), turned by its yaw, as
    (x, y, z) grids for a 3-D plot, cut at the ground."""
    lat = np.linspace(-np.pi / 2, np.pi / 2, n)[:, None]
    lon = np.linspace(-np.pi, np.pi, 2 * n)[None, :]
    points, _ = superquadric_surface(building, lat, lon)
    return points[..., 0], points[..., 1], np.maximum(points[..., 2], 0.0)


def plot_3d_view(scenario: Scenario, plans: Mapping[str, Plan], path: str | Path) -> Path:
    """3-D view of the buildings, the shadows at flight height, the paths and the direction
    toward the sun (Fig. 7a, ``view_3d_figure``)."""
    return _save(view_3d_figure(scenario, plans), path)


#: The 3-D view's camera: elevation and azimuth [deg] as matplotlib's ``view_init`` takes them
#: (azimuth about the up axis from the plot's x axis, which is east).
VIEW_3D_CAMERA = (32.0, -125.0)


def view_3d_figure(scenario: Scenario, plans: Mapping[str, Plan]) -> Figure:
    """The figure of ``plot_3d_view``: axes east, north, up [m] (the local frame of
    ``docs/paper-corrections.md#frames-and-units`` drawn east across, north up).

    The buildings are their superquadrics, the shadows (in blue) and the sun line are at
    departure, and each path's steps in building shadow are marked by dots. The buildings are
    drawn far to near as the camera sees them, and the paths, the sun line and the start and
    goal over them, so that none of these hides behind a building.
    """
    fig = plt.figure(figsize=(8.5, 7.5))
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    height = scenario.flight.height
    sun = dynamics.sun_and_sky(scenario, [0.0])[0][0]
    _draw_buildings_3d(ax, scenario, sun)
    for colour, (label, plan) in zip(cycle(FRAMEWORK_COLOURS), plans.items()):
        ax.plot(plan.y, plan.x, plan.z, color=colour, lw=2, label=label, zorder=3)
        shaded = plan.shadow.astype(bool)
        xyz = plan.y[shaded], plan.x[shaded], plan.z[shaded]
        ax.plot(*xyz, color=colour, zorder=3.5, **SHADED_STEP)
    ax.plot([], [], [], color="#bbbbbb", label=SHADED_STEP_LABEL, **SHADED_STEP)
    _draw_sun_line(ax, sun, scenario)
    flight = scenario.flight
    ax.scatter([flight.start[1]], [flight.start[0]], [height], color="black", s=25, zorder=5)
    ax.scatter(
        [flight.goal[1]], [flight.goal[0]], [height], color="black", marker="*", s=80, zorder=5
    )
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.set_zlabel("height z [m]")
    ax.set_box_aspect((1, 1, 0.45))
    ax.view_init(*VIEW_3D_CAMERA)
    ax.set_title(f"paths at {height:g} m among superquadric buildings")
    _legend_with_shadow_region(ax, scenario, SHADED, 0.18, loc="upper left")
    return fig


def _draw_buildings_3d(ax, scenario: Scenario, sun: solar.SunPosition) -> None:
    """Each building's superquadric (tall ones dark), far to near, and its shadow region at
    flight height over them."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    azimuth = np.radians(VIEW_3D_CAMERA[1])
    toward_camera = np.array([np.sin(azimuth), np.cos(azimuth)])  # (north, east) on the ground
    height = scenario.flight.height
    for building in sorted(scenario.buildings, key=lambda b: toward_camera @ b.center[:2]):
        x, y, z = _superquadric_surface(building)
        colour = "#555555" if building.top > height else "#aaaaaa"
        ax.plot_surface(y, x, z, color=colour, alpha=0.55, lw=0, zorder=1)
    for building in scenario.buildings:
        region = shadow_outline(building, sun, height)
        if len(region):
            polygon = np.column_stack([region[:, 1], region[:, 0], np.full(len(region), height)])
            ax.add_collection3d(Poly3DCollection([polygon], color=SHADED, alpha=0.18, zorder=2))


def _draw_sun_line(ax, sun: solar.SunPosition, scenario: Scenario) -> None:
    """A line toward the sun, ending in a sun symbol, from the middle of the flight at flight
    height: half the start-goal distance long, or shorter so that it ends no higher than a
    quarter above the tallest building."""
    flight = scenario.flight
    start = (flight.start_point + flight.goal_point) / 2  # (north, east, up) [m]
    reach = float(np.linalg.norm(flight.goal_point - flight.start_point)) / 2
    ceiling = 1.25 * max([flight.height, *(b.top for b in scenario.buildings)])
    rise = float(np.sin(sun.elevation))
    if rise * reach > ceiling - flight.height > 0:
        reach = (ceiling - flight.height) / rise
    end = start + reach * sun.direction
    az, el = np.degrees(float(sun.azimuth)), np.degrees(float(sun.elevation))
    ax.plot(
        [start[1], end[1]],
        [start[0], end[0]],
        [start[2], end[2]],
        color=SUNLIT,
        lw=2.5,
        marker="o",
        markevery=[1],
        ms=12,
        mec="#b37400",
        zorder=4,
        label=f"toward the sun at departure: azimuth {az:.1f} deg, elevation {el:.1f} deg",
    )


def plot_fitness_curves(runs, path: str | Path) -> Path:
    """Median best-so-far fitness per iteration for each method, with its interquartile band
    (Fig. 9, ``fitness_figure``)."""
    return _save(fitness_figure(runs), path)


def fitness_figure(runs) -> Figure:
    """The figure of ``plot_fitness_curves``: per method the median over runs of the best cost
    J so far at each iteration, and a band from its 25th to its 75th percentile.

    ``runs`` are ``suav_sitl.compare.SolverRun``s; a run shorter than the longest keeps its
    last value. Runs whose best is still an infeasibility penalty at an iteration are left
    out of that iteration's statistics; the label gives the method's feasible-run count at
    the end.
    """
    fig, ax = plt.subplots(figsize=(8, 4.6))
    methods = list(dict.fromkeys(r.method for r in runs))
    for colour, method in zip(cycle(FRAMEWORK_COLOURS), methods):
        curves = feasible_curves([r.history for r in runs if r.method == method])
        low, median, high = _nan_percentiles(curves, (25, 50, 75))
        iterations = np.arange(curves.shape[1])
        feasible = int(np.sum(np.isfinite(curves[:, -1])))
        label = f"{method.upper()} ({feasible}/{len(curves)} feasible)"
        ax.plot(iterations, median, color=colour, lw=1.8, label=label)
        ax.fill_between(iterations, low, high, color=colour, alpha=0.15, lw=0)
    ax.set_xlabel("iteration")
    ax.set_ylabel("cost J")
    ax.set_title("best cost so far: median over runs (band: 25-75 %)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def feasible_curves(histories) -> np.ndarray:
    """Best-so-far curves (runs, iterations), each padded with its last value to the longest,
    NaN where the value is still an infeasibility penalty (``suav_sitl.cost.ENERGY_PENALTY``
    or more)."""
    from suav_sitl.cost import ENERGY_PENALTY

    length = max(len(h) for h in histories)
    curves = np.array([list(h) + [h[-1]] * (length - len(h)) for h in histories], dtype=float)
    curves[curves >= ENERGY_PENALTY] = np.nan
    return curves


def _nan_percentiles(curves: np.ndarray, qs) -> np.ndarray:
    """Percentiles ``qs`` [%] over the runs (axis 0) of the finite values, NaN at an
    iteration with none; shape (len(qs), iterations)."""
    out = np.full((len(qs), curves.shape[1]), np.nan)
    some = np.any(np.isfinite(curves), axis=0)
    if np.any(some):
        out[:, some] = np.nanpercentile(curves[:, some], qs, axis=0)
    return out


def plot_front(fronts: Mapping[str, object], frameworks: Mapping[str, Plan], path) -> Path:
    """Flight time against final stored energy: each front (a ``suav_sitl.front.Front``, as a
    stepped line through its plans) and the Table 2 frameworks as single points. An
    infeasible framework is drawn hollow, at the foot of the axis if its energy lies below
    every feasible one (its numbers are in the legend)."""
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for colour, (label, front) in zip(cycle(FRAMEWORK_COLOURS[3:]), fronts.items()):
        ax.step(front.flight_time, front.energy_final, where="post", color=colour, lw=1, alpha=0.6)
        ax.plot(
            front.flight_time,
            front.energy_final,
            "o",
            color=colour,
            ms=3.5,
            label=f"{label} front ({len(front)} plans)",
        )
    feasible = [f.energy_final for f in fronts.values()] + [
        [p.energy_total] for p in frameworks.values() if p.feasible
    ]
    floor = min(0.0, float(np.min(np.concatenate(feasible)))) - 20.0 if feasible else None
    for colour, (label, plan) in zip(cycle(FRAMEWORK_COLOURS), frameworks.items()):
        energy, marker = plan.energy_total, "D"
        name = f"{label} ({plan.flight_time:.1f} s, {energy:.0f} J)"
        if not plan.feasible:
            name = f"{label}, infeasible ({plan.flight_time:.1f} s, {energy:.0f} J)"
            if floor is not None and energy < floor:  # drawn at the axis' foot, pointing down
                energy, marker = floor, "v"
        face = colour if plan.feasible else "none"
        ax.plot(plan.flight_time, energy, marker, ms=8, mfc=face, mec=colour, mew=1.6, label=name)
    if floor is not None:
        ax.set_ylim(bottom=floor - 10.0)
    ax.set_xlabel("flight time t_total [s]")
    ax.set_ylabel("final stored energy E_total [J]")
    ax.set_title("time-energy trade-off (up and left is better)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)
