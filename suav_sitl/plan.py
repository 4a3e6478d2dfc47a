"""The Plan: a planned flight, its per-step record, and its JSON file.

A plan file is JSON with these keys (format ``suav-sitl.plan``, version 1):

- ``format``, ``version``, ``package_version``
- ``scenario``: the scenario's TOML text and ``scenario_source``, the file it came from
- ``method``, ``objective``, ``seed``, ``pop_size``, ``max_iter``
- ``params``: one ``{"building", "rho", "sigma", "theta"}`` per building (theta [rad])
- ``history``: best-so-far cost after each optimiser iteration
- scalars ``flight_time`` [s], ``energy_total`` [J], ``energy_min`` [J], ``cost``,
  ``feasible``, ``infeasible_reason``
- ``samples``: one array per field of the flight record (:mod:`suav_sitl.flight_record`),
  all of the same length
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from suav_sitl import flight_record, limits
from suav_sitl.errors import UserError
from suav_sitl.inputs import MAX_NESTING, Reader, check_nesting

PLAN_FORMAT = "suav-sitl.plan"
PLAN_VERSION = 1

#: Per-step fields of a flight record, with their units (see :mod:`suav_sitl.flight_record`).
SAMPLE_FIELDS = flight_record.UNITS


@dataclass
class Plan:
    """A planned path with everything needed to fly, export and report it.

    The arrays hold one entry per step k at t_k = k dT. ``bank[k]`` is the bank flown from
    t_k to t_k+1 (the last entry, at arrival, is 0), and ``energy[k]`` is E_total(t_k).
    """

    samples: dict[str, np.ndarray]
    params: np.ndarray  # (K, 3): rho, sigma, theta [rad] per building
    building_names: tuple[str, ...]
    history: np.ndarray
    cost: float
    feasible: bool
    infeasible_reason: str
    scenario_text: str
    scenario_source: str
    method: str
    objective: str
    seed: int | None
    pop_size: int
    max_iter: int
    extra: dict = field(default_factory=dict)

    def __getattr__(self, name: str) -> np.ndarray:
        samples = self.__dict__.get("samples")
        if samples is not None and name in samples:
            return samples[name]
        raise AttributeError(name)

    @property
    def flight_time(self) -> float:
        """Time from departure to arrival (or to the end of the rollout) [s]."""
        return float(self.samples["t"][-1])

    @property
    def energy_total(self) -> float:
        """Final stored energy E_total [J]."""
        return float(self.samples["energy"][-1])

    @property
    def energy_min(self) -> float:
        """Lowest stored energy along the path [J]."""
        return float(np.min(self.samples["energy"]))

    @property
    def shadow_time(self) -> float:
        """Time spent in building shadow [s]."""
        dt = float(np.diff(self.samples["t"][:2])[0]) if len(self.samples["t"]) > 1 else 0.0
        return float(np.count_nonzero(self.samples["shadow"][:-1]) * dt)

    @property
    def scenario(self):
        """The scenario the plan was made for, parsed from the stored TOML text."""
        from suav_sitl.scenario import parse_scenario

        return parse_scenario(self.scenario_text, self.scenario_source)

    def to_dict(self) -> dict:
        from suav_sitl import __version__

        return {
            "format": PLAN_FORMAT,
            "version": PLAN_VERSION,
            "package_version": __version__,
            "scenario_source": self.scenario_source,
            "scenario": self.scenario_text,
            "method": self.method,
            "objective": self.objective,
            "seed": self.seed,
            "pop_size": self.pop_size,
            "max_iter": self.max_iter,
            "params": [
                {"building": name, "rho": float(p[0]), "sigma": float(p[1]), "theta": float(p[2])}
                for name, p in zip(self.building_names, self.params, strict=True)
            ],
            "history": [_json_number(v) for v in np.asarray(self.history, dtype=float)],
            "flight_time": self.flight_time,
            "energy_total": self.energy_total,
            "energy_min": self.energy_min,
            "shadow_time": self.shadow_time,
            "cost": _json_number(self.cost),
            "feasible": bool(self.feasible),
            "infeasible_reason": self.infeasible_reason,
            "extra": self.extra,
            "samples": flight_record.to_json(self.samples),
        }

    def save(self, path: str | Path) -> Path:
        """Write the plan as JSON (see the module docstring for the format)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=1))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Plan:
        """Read a plan JSON file. Raises :class:`UserError` on a file that is not a plan."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as error:
            raise UserError(f"{path}: cannot read plan: {error}") from None
        return cls.from_text(text, str(path))

    @classmethod
    def from_text(cls, text: str, source: str = "<plan>") -> Plan:
        """A plan from the JSON text of a plan file; every field is checked (types, lengths,
        finiteness, nesting) and errors name ``source`` and the field."""
        path = source
        try:
            data = json.loads(text)
        except RecursionError:
            raise UserError(f"{path}: nested more than {MAX_NESTING} deep") from None
        except ValueError as error:
            raise UserError(f"{path}: cannot read plan: {error}") from None
        if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
            raise UserError(f"{path}: not a suav-sitl plan file")
        check_nesting(data, path)
        reader = Reader(data, path)
        if "version" in data and reader.integer("version", minimum=1) != PLAN_VERSION:
            reader.fail(f"must be {PLAN_VERSION} (a plan file this version can read)", "version")
        plan = cls(**_read_fields(reader))
        _check_summaries(plan, reader)
        return plan


def _read_fields(plan: Reader) -> dict:
    """The constructor's arguments from a plan file's top-level table, all checked."""
    params = [_read_param(p) for p in plan.tables("params")]
    seed = plan.raw("seed")
    if seed is not None:
        seed = plan.integer("seed", minimum=0)
    return {
        "samples": _read_samples(plan.table("samples")),
        "params": np.array([p[1:] for p in params], dtype=float).reshape(-1, 3),
        "building_names": tuple(p[0] for p in params),
        "history": np.asarray(_numbers(plan, "history"), dtype=float),
        "cost": _read_json_number(plan, "cost", plan.raw("cost")),
        "feasible": plan.boolean("feasible"),
        "infeasible_reason": plan.text("infeasible_reason", ""),
        "scenario_text": plan.text("scenario"),
        "scenario_source": plan.text("scenario_source", "<plan>"),
        "method": plan.text("method"),
        "objective": plan.text("objective"),
        "seed": seed,
        "pop_size": plan.integer("pop_size", minimum=0),
        "max_iter": plan.integer("max_iter", minimum=0),
        "extra": plan.table("extra", {}).data,
    }


#: The summaries a plan file states besides its samples, which must agree with them.
_SUMMARIES = ("flight_time", "energy_total", "energy_min", "shadow_time")


def _check_summaries(plan: Plan, reader: Reader) -> None:
    """Refuse a file whose stated flight time, final or lowest energy or shadow time
    disagrees with its own samples (each is recomputed from them, so a disagreement is a
    damaged or edited file)."""
    for key in _SUMMARIES:
        if not reader.has(key):
            continue  # a file from before the summary was written
        stated = _read_json_number(reader, key, reader.raw(key))
        actual = getattr(plan, key)
        if not math.isclose(stated, actual, rel_tol=1e-9, abs_tol=1e-9):
            reader.fail(f"is {stated!r}, but the samples give {actual!r}", key)


def _read_param(entry: Reader) -> tuple:
    values = (entry.text("building"), *(entry.number(k) for k in ("rho", "sigma", "theta")))
    entry.done()
    return values


def _numbers(plan: Reader, key: str) -> list[float]:
    values = plan.raw(key)
    if not isinstance(values, list):
        plan.fail("must be a list of numbers", key)
    return [_read_json_number(plan, f"{key}[{i}]", v) for i, v in enumerate(values)]


def _read_json_number(plan: Reader, key: str, value) -> float:
    """A number, or one of the strings ``_json_number`` writes for inf and NaN."""
    if isinstance(value, str) and value in ("inf", "-inf", "nan"):
        return float(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        plan.fail(f"must be a number, got {type(value).__name__}", key)
    return float(value)


def _read_samples(samples: Reader) -> dict[str, np.ndarray]:
    """The per-step arrays: each a list of one length (at least 1), floats finite, ``shadow``
    true or false, ``shadow_caster`` an integer of at least -1, ``t`` increasing."""
    t = samples.raw("t")
    if not isinstance(t, list) or not t:
        samples.fail("must be a non-empty list of numbers", "t")
    arrays = {}
    for f in flight_record.FIELDS:
        if not samples.has(f.name) and f.default is not None:
            arrays[f.name] = np.full(len(t), f.default, dtype=f.dtype)
            continue
        values = samples.raw(f.name)
        if not isinstance(values, list) or len(values) != len(t):
            samples.fail(f"must be a list of {len(t)} entries, as long as t", f.name)
        arrays[f.name] = _sample_array(samples, f, values)
    samples.done()
    if len(t) > 1 and not np.all(np.diff(arrays["t"]) > 0):
        samples.fail("must increase from step to step", "t")
    return arrays


def _sample_array(samples: Reader, f: flight_record.Field, values: list) -> np.ndarray:
    if f.dtype is bool:
        bad = next((i for i, v in enumerate(values) if not isinstance(v, bool)), None)
        if bad is not None:
            samples.fail("must be true or false", f"{f.name}[{bad}]")
        return np.asarray(values, dtype=bool)
    number = int if f.dtype is int else int | float
    bad = next(
        (i for i, v in enumerate(values) if isinstance(v, bool) or not isinstance(v, number)),
        None,
    )
    if bad is not None:
        kind = "an integer" if f.dtype is int else "a number"
        samples.fail(f"must be {kind}", f"{f.name}[{bad}]")
    if f.dtype is int:
        if min(values) < -1 or max(values) > np.iinfo(np.int32).max:
            samples.fail("must be a building index or -1", f.name)
        return np.asarray(values, dtype=int)
    array = np.asarray(values, dtype=float)
    limit = _SAMPLE_LIMITS.get(f.name, math.inf)
    bad = np.flatnonzero(~(np.isfinite(array) & (np.abs(array) <= limit)))
    if bad.size:
        i = int(bad[0])
        problem = f"must be finite, got {array[i]}"
        if math.isfinite(array[i]):
            problem = f"must lie in [-{limit:g}, {limit:g}], got {array[i]:g}"
        samples.fail(problem, f"{f.name}[{i}]")
    return array


#: Bounds on the magnitude of sample fields: the scenario's frame and height limits [m] and
#: a bank within +-90 deg [rad].
_SAMPLE_LIMITS = {
    "x": limits.MAX_COORDINATE,
    "y": limits.MAX_COORDINATE,
    "z": limits.MAX_HEIGHT,
    "bank": math.pi / 2,
}


def _json_number(value: float):
    value = float(value)
    return (
        value if math.isfinite(value) else ("inf" if value > 0 else "-inf" if value < 0 else "nan")
    )


def _from_json_number(value) -> float:
    return float(value)
