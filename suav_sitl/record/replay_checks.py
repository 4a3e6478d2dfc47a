"""Checks of a logged flight against the physics, run on the log alone.

Each check reads a :class:`~suav_sitl.record.FlightLog` (the record of truth, not the
process that wrote it) and recomputes what it can from the logged pose, sun and commands
with the project's own physics:

``run_completed``
    The run that wrote the log ended normally: it fails for a log whose ``status`` record
    says the run was aborted, and does not apply to a file cut short (its writer killed)
    that cannot say how the run ended.
``no_building_entered``
    Gamma > 1 (eq. 1) at every logged position and between consecutive positions (sampled
    :data:`PATH_SPACING` apart); and, for an imported city, none of those points lies in an
    obstacle's real footprint (outside its courtyards) below its roof.
``bank_within_limit``
    |bank| <= phi_max, for the flown bank and for the roll of the logged attitude.
``energy_non_negative``
    E_total >= 0 throughout, when the logged plan is feasible (not applicable otherwise).
``shadow_flag``
    The shadow flag and its caster agree with ``shadow.shadow_caster`` recomputed from the
    logged position and the logged sun.
``energy_integral``
    E_total starts at the scenario's initial storage and each step adds
    (P_in - P_out) dT (eq. 16).
``replay``
    Flying the logged bank commands (clamped to the logged limit) through
    ``dynamics.fly_step`` from the first logged state reproduces every
    logged state: position (with its height), heading, bank, energy, power, the sun
    (elevation and azimuth, the ones ``shadow_flag`` reads) and shadow.

A lockstep flight records every step. A flight in real time over UDP may miss a record; the
two step-by-step checks then restart after each gap and report the gaps in their detail.

Run them with ``suav-sitl log check FILE.mcap`` or ``pytest tests/test_replay.py --log FILE``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from suav_sitl import dynamics
from suav_sitl.buildings import as_arrays, gamma
from suav_sitl.city.geometry import points_in_polygon
from suav_sitl.flight_record import WIND_NAMES
from suav_sitl.record.reader import FlightLog
from suav_sitl.scenario import Building, Footprint
from suav_sitl.shadow import shadow_caster
from suav_sitl.sun import SunPosition
from suav_sitl.wind import WindSample

#: Slack for comparisons of quantities that are recomputed exactly [same units].
ABS_TOL = 1e-6
REL_TOL = 1e-9
#: Slack of a logged time: log times are whole nanoseconds [s].
TIME_TOL = 2e-9
#: Largest distance between the points at which the path is tested against buildings [m].
PATH_SPACING = 0.5


@dataclass(frozen=True)
class CheckResult:
    """Outcome of one check: ``passed`` is None when the check does not apply to the log."""

    name: str
    passed: bool | None
    detail: str

    @property
    def status(self) -> str:
        return "n/a" if self.passed is None else "ok" if self.passed else "FAIL"


def _at(t: np.ndarray, k: int) -> str:
    return f"step {k} (t = {t[k]:.3f} s)"


def _step_kinds(t: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each pair of consecutive records: one step dT apart, a gap of two or more whole
    steps, or irregular (time that stands still or goes back, or a step that is not a whole
    number of dT), each within TIME_TOL.

    A log flown in real time over a lossy link can miss a record; the checks that follow the
    flight step by step cannot see through a gap and restart after it, and say so. The
    vehicle's time is its step count times dT, so no record of a flight falls between steps.
    """
    elapsed = np.diff(t)
    steps = np.round(elapsed / dt)
    # The same test for one step and for a gap, so that the three kinds never overlap.
    whole = np.abs(elapsed - steps * dt) <= TIME_TOL
    regular = whole & (steps == 1)
    gap = whole & (steps >= 2)
    irregular = ~regular & ~gap
    return regular, gap, irregular


def _irregular_note(irregular: np.ndarray, t: np.ndarray, dt: float) -> str:
    """Where time first breaks its steps of dT, and how."""
    k = int(np.flatnonzero(irregular)[0])
    elapsed = t[k + 1] - t[k]
    if not elapsed > TIME_TOL:  # a record again, to within the slack of a logged time
        return f"time does not advance after {_at(t, k)}"
    return f"time steps by {elapsed:.9g} s after {_at(t, k)}, not a whole number of dT = {dt:g} s"


def _gap_note(gap: np.ndarray, t: np.ndarray, dt: float) -> str:
    if not np.any(gap):
        return ""
    missing = int(np.sum(np.round(np.diff(t)[gap] / dt) - 1))
    first = int(np.flatnonzero(gap)[0])
    return (
        f"; {int(np.count_nonzero(gap))} gaps ({missing} records missing, first after "
        f"{_at(t, first)}) not checked across"
    )


def path_samples(points: np.ndarray, spacing: float = PATH_SPACING) -> np.ndarray:
    """The logged positions and points between them, at most ``spacing`` [m] apart, in order.

    Returns (M, 4): x, y, z [m] and where each lies along the log, k + s for a point the
    fraction s of the way from record k to record k + 1 (on the chord, which a step at
    phi_max bulges from by s^2 / 8R, millimetres).
    """
    if len(points) < 2:
        return np.column_stack([points, np.arange(len(points), dtype=float)])
    lengths = np.linalg.norm(np.diff(points[:, :3], axis=0), axis=1)
    pieces = np.maximum(np.ceil(lengths / spacing), 1).astype(int)
    step = np.repeat(np.arange(len(pieces)), pieces)
    fraction = np.arange(len(step)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    fraction = fraction / np.repeat(pieces, pieces)
    along = points[step] + fraction[:, None] * (points[step + 1] - points[step])
    along = np.vstack([along, points[-1:]])
    return np.column_stack([along, np.append(step + fraction, len(points) - 1.0)])


def _along(t: np.ndarray, where: float) -> str:
    k = int(where)
    return _at(t, k) if where == k else f"between steps {k} and {k + 1}"


def check_run_completed(log: FlightLog) -> CheckResult:
    name = "run_completed"
    if log.aborted:
        return CheckResult(name, False, f"aborted: {log.abort_reason}")
    if log.truncated:
        return CheckResult(name, None, f"unknown: the file was cut short ({log.problem})")
    if "status" not in log.metadata:
        return CheckResult(name, True, "the file is whole (an older log, without a status)")
    return CheckResult(name, True, "completed")


def check_no_building_entered(log: FlightLog) -> CheckResult:
    name = "no_building_entered"
    samples, scenario = log.samples, log.scenario
    obstacles = [f for f in scenario.footprints if f.obstacle]
    if not scenario.buildings and not obstacles:
        return CheckResult(name, True, "no buildings in the scenario")
    points = np.column_stack([samples["x"], samples["y"], samples["z"]])
    path = path_samples(points)
    details, passed = [], True
    if scenario.buildings:
        low, worst, building = lowest_gamma(path[:, :3], scenario.buildings)
        where = _along(samples["t"], path[worst, 3])
        passed = low > 1.0
        verdict = "outside every building" if passed else "inside"
        details.append(f"min Gamma {low:.4g} ({building.name}, {where}): {verdict}")
    if obstacles:
        entered = first_footprint_entered(path[:, :3], obstacles)
        if entered is None:
            details.append(f"outside the {len(obstacles)} obstacle footprints")
        else:
            footprint, k = entered
            passed = False
            details.append(
                f"inside footprint {footprint.name} (roof {footprint.height:g} m) at "
                f"z = {path[k, 2]:.1f} m, {_along(samples['t'], path[k, 3])}"
            )
    return CheckResult(name, passed, "; ".join(details))


def lowest_gamma(
    points: np.ndarray, buildings: Sequence[Building], block: int = 4096
) -> tuple[float, int, Building]:
    """The smallest Gamma (eq. 1) over ``points`` (N, 3) [m] and ``buildings``, the point's
    index and the building; computed ``block`` points at a time, to bound the memory that
    a long flight in a big city needs."""
    best = (math.inf, 0, buildings[0])
    arrays = as_arrays(buildings)
    for first in range(0, len(points), block):
        values = gamma(points[first : first + block], arrays)
        k, j = np.unravel_index(int(np.argmin(values)), values.shape)
        if values[k, j] < best[0]:
            best = (float(values[k, j]), first + int(k), buildings[int(j)])
    return best


def first_footprint_entered(
    points: np.ndarray, footprints: Sequence[Footprint]
) -> tuple[Footprint, int] | None:
    """The first of ``points`` (N, 3) [m] inside a footprint's prism (in its outline, out of
    its holes, below its roof), and that footprint; None when no point is."""
    first: tuple[Footprint, int] | None = None
    for footprint in footprints:
        outline = np.asarray(footprint.polygon, dtype=float)
        (x_min, y_min), (x_max, y_max) = outline.min(axis=0), outline.max(axis=0)
        near = np.flatnonzero(
            (points[:, 2] < footprint.height)
            & (points[:, 0] >= x_min)
            & (points[:, 0] <= x_max)
            & (points[:, 1] >= y_min)
            & (points[:, 1] <= y_max)
        )
        if first is not None:
            near = near[near < first[1]]
        if len(near) == 0:
            continue
        holes = tuple(np.asarray(h, dtype=float) for h in footprint.holes)
        inside = near[points_in_polygon(points[near, :2], outline, holes)]
        if len(inside):
            first = (footprint, int(inside[0]))
    return first


def check_bank_within_limit(log: FlightLog) -> CheckResult:
    name = "bank_within_limit"
    samples, limit = log.samples, log.scenario.aircraft.max_bank
    attitude = log.attitude["bank"][: len(samples["t"])]
    flown = np.abs(samples["bank"])
    rolled = np.abs(attitude)
    worst = int(np.argmax(np.maximum(flown, rolled)))
    peak = max(flown[worst], rolled[worst])
    passed = bool(np.all(flown <= limit + 1e-12) and np.all(rolled <= limit + 1e-9))
    return CheckResult(
        name,
        passed,
        f"max |bank| {math.degrees(peak):.4f} deg at {_at(samples['t'], worst)}; "
        f"phi_max {math.degrees(limit):g} deg",
    )


def check_energy_non_negative(log: FlightLog) -> CheckResult:
    name = "energy_non_negative"
    info = log.plan_info
    samples = log.samples
    k = int(np.argmin(samples["energy"]))
    lowest = float(samples["energy"][k])
    if "feasible" not in info:
        return CheckResult(name, None, f"no plan in the log (min E_total {lowest:.3f} J)")
    if not info["feasible"]:
        return CheckResult(name, None, f"the plan is infeasible (min E_total {lowest:.3f} J)")
    passed = bool(lowest >= -ABS_TOL)
    return CheckResult(name, passed, f"min E_total {lowest:.3f} J at {_at(samples['t'], k)}")


def check_shadow_flag(log: FlightLog) -> CheckResult:
    name = "shadow_flag"
    samples, scenario = log.samples, log.scenario
    arrays = as_arrays(scenario.buildings)
    points = np.column_stack([samples["x"], samples["y"], samples["z"]])
    elevation, azimuth = samples["sun_elevation"], samples["sun_azimuth"]
    caster = np.empty(len(points), dtype=int)
    for k in range(len(points)):
        sun = SunPosition(elevation[k], azimuth[k])
        caster[k] = shadow_caster(points[k], sun, arrays)
    flag_bad = np.flatnonzero((caster >= 0) != samples["shadow"])
    caster_bad = np.flatnonzero(caster != samples["shadow_caster"])
    shaded = int(np.count_nonzero(caster >= 0))
    if len(flag_bad) or len(caster_bad):
        k = int(flag_bad[0] if len(flag_bad) else caster_bad[0])
        return CheckResult(
            name,
            False,
            f"{len(flag_bad)} flags and {len(caster_bad)} casters disagree; first at "
            f"{_at(samples['t'], k)}: logged {bool(samples['shadow'][k])}/"
            f"{samples['shadow_caster'][k]}, recomputed {bool(caster[k] >= 0)}/{caster[k]}",
        )
    return CheckResult(name, True, f"{len(points)} steps agree ({shaded} in shadow)")


def check_energy_integral(log: FlightLog) -> CheckResult:
    name = "energy_integral"
    samples, scenario = log.samples, log.scenario
    t, energy = samples["t"], samples["energy"]
    net = samples["p_in"] - samples["p_out"]
    dt = scenario.flight.dt
    regular, gap, irregular = _step_kinds(t, dt)
    # Logged times are whole nanoseconds: a regular step is dT exactly (eq. 16).
    gain = net[:-1] * dt
    step_error = np.diff(energy) - gain
    slack = ABS_TOL + REL_TOL * np.abs(energy[1:])
    problems = []
    initial = scenario.aircraft.initial_energy
    # Comparisons are written so that a NaN fails them: a corrupt value is never "close".
    if abs(t[0]) <= TIME_TOL and not abs(energy[0] - initial) <= ABS_TOL:
        problems.append(f"E_total(0) = {energy[0]:.6f} J, not the initial {initial:g} J")
    if np.any(irregular):
        problems.append(_irregular_note(irregular, t, dt))
    bad = np.flatnonzero(regular & ~(np.abs(step_error) <= slack))
    if len(bad):
        k = int(bad[0])
        problems.append(
            f"{len(bad)} steps break E(k+1) = E(k) + (P_in - P_out) dT; first at "
            f"{_at(t, k)}: off by {step_error[k]:+.6g} J"
        )
    if problems:
        return CheckResult(name, False, "; ".join(problems))
    if not np.any(regular):
        return CheckResult(name, None, "no two consecutive records one step apart")
    integral = float(np.sum(gain[regular]))
    change = float(np.sum(np.diff(energy)[regular]))
    return CheckResult(
        name,
        True,
        f"E_total {energy[0]:.3f} -> {energy[-1]:.3f} J; over {int(np.count_nonzero(regular))}"
        f" steps integral {integral:+.6f} J, change {change:+.6f} J" + _gap_note(gap, t, dt),
    )


REPLAY_FIELDS = (
    "x",
    "y",
    "z",
    "heading",
    "bank",
    "energy",
    "p_in",
    "p_out",
    "beam",
    "diffuse",
    "reflected",
    "cos_incidence",
    "sun_elevation",
    "sun_azimuth",
    "shadow_caster",
)


def check_replay(log: FlightLog) -> CheckResult:
    name = "replay"
    samples, scenario = log.samples, log.scenario
    t = samples["t"]
    n = len(t)
    dt_s = scenario.flight.dt
    regular, gap, irregular = _step_kinds(t, dt_s)
    if np.any(irregular):
        return CheckResult(name, False, _irregular_note(irregular, t, dt_s))
    # The replay starts from the first logged state, and again after every gap.
    restart = np.concatenate([[True], ~regular])
    sun, sky = dynamics.sun_and_sky(scenario, t)
    arrays = as_arrays(scenario.buildings)
    replayed = {field: np.empty(n) for field in REPLAY_FIELDS}
    state = None
    for k in range(n):
        if restart[k]:
            state = dynamics.AircraftState(
                int(round(t[k] / dt_s)),
                float(samples["x"][k]),
                float(samples["y"][k]),
                float(samples["heading"][k]),
                float(samples["energy"][k]),
            )
        bank = dynamics.clamp_bank(samples["bank_command"][k], samples["bank_limit"][k])
        wind = WindSample(*(float(samples[name][k]) for name in WIND_NAMES))
        record, state = dynamics.fly_step(scenario, state, bank, sun[k], sky[k], arrays, wind)
        for field in REPLAY_FIELDS:
            replayed[field][k] = record[field]
    worst_ratio, worst_field, worst_error = -1.0, "", 0.0
    failed = []
    for field in REPLAY_FIELDS:
        logged = np.asarray(samples[field], dtype=float)
        error = np.abs(replayed[field] - logged)
        ratio = error / (ABS_TOL + REL_TOL * np.abs(logged))
        beyond = ~(ratio <= 1)  # a NaN, logged or replayed, is beyond any tolerance
        if np.any(beyond):
            failed.append((field, int(np.flatnonzero(beyond)[0])))
        k = int(np.argmax(ratio))
        if ratio[k] > worst_ratio:
            worst_ratio, worst_field, worst_error = float(ratio[k]), field, float(error[k])
    if failed:
        first_field, first_k = min(failed, key=lambda item: item[1])
        return CheckResult(
            name,
            False,
            f"{', '.join(f for f, _ in failed)} differ; first: {first_field} at "
            f"{_at(samples['t'], first_k)}: logged {samples[first_field][first_k]:.9g}, "
            f"replayed {replayed[first_field][first_k]:.9g}",
        )
    return CheckResult(
        name,
        True,
        f"{n} steps reproduced; largest difference {worst_error:.3g} ({worst_field})"
        + _gap_note(gap, t, dt_s),
    )


CHECKS: dict[str, Callable[[FlightLog], CheckResult]] = {
    "run_completed": check_run_completed,
    "no_building_entered": check_no_building_entered,
    "bank_within_limit": check_bank_within_limit,
    "energy_non_negative": check_energy_non_negative,
    "shadow_flag": check_shadow_flag,
    "energy_integral": check_energy_integral,
    "replay": check_replay,
}


def run_checks(log: FlightLog, names: Iterable[str] | None = None) -> list[CheckResult]:
    """Run the named checks (all by default) on a log, in the order of :data:`CHECKS`."""
    wanted = list(CHECKS) if names is None else list(names)
    unknown = [n for n in wanted if n not in CHECKS]
    if unknown:
        raise KeyError(f"unknown check {unknown[0]!r}; use one of {', '.join(CHECKS)}")
    return [CHECKS[n](log) for n in CHECKS if n in wanted]
