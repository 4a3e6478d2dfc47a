"""The metadata records of a flight log: ``recording``, ``scenario``, ``plan``, ``versions``
and, last before the footer, ``status``.

Every value is a string; lists and dicts are JSON (see ``FlightRecorder.add_metadata``).

``status`` says how the run that wrote the log ended: ``completed``, or ``aborted`` with a
one-line ``reason`` (the exception that ended it, or the signal that interrupted it). It is
written as the recorder closes, so an aborted run's log is still a whole MCAP file with its
footer. A log cut short (the writer killed) has no footer and, as a rule, no ``status``; logs
written before the record existed have none either.
"""

from __future__ import annotations

import datetime as dt
import math
import platform
import signal
import time
from collections.abc import Mapping
from importlib import metadata as importlib_metadata
from typing import Any

from suav_sitl.record import scene
from suav_sitl.scenario import Scenario

LOG_FORMAT = "suav-sitl.flight-log"
LOG_VERSION = 1
#: The values of the ``status`` record's ``status``.
COMPLETED, ABORTED = "completed", "aborted"
STATUSES = (COMPLETED, ABORTED)
_REASON_LENGTH = 300

_VERSIONED = (
    "suav-sitl",
    "numpy",
    "scipy",
    "pandas",
    "pvlib",
    "numba",
    "pymavlink",
    "mcap",
    "mcap-protobuf-support",
    "foxglove-schemas-protobuf",
    "protobuf",
    "rerun-sdk",
)


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a flight depends on."""
    versions = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            versions[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


#: The log times a departure may be stamped at [ns since the Unix epoch]: from 1970 to
#: about 2200, leaving room for any flight before MCAP's unsigned 64-bit times (and numpy's
#: int64) run out.
_LOG_TIME_ORIGINS = range(0, 2**63 - 2**61)
_EPOCH = dt.datetime(1970, 1, 1, tzinfo=dt.UTC)


def departure_utc(scenario: Scenario) -> dt.datetime:
    """The flight's departure as an aware UTC datetime.

    A ``spa`` scenario's departure is civil time in its timezone; a ``paper`` scenario's is
    local solar time, taken as mean solar time: UTC = t_solar - longitude / (15 deg/h) (the
    equation of time, at most about 16 min, is left out).
    """
    site = scenario.site
    when = site.departure
    if when.tzinfo is not None:
        return when.astimezone(dt.UTC)
    offset = dt.timedelta(hours=site.longitude_deg / 15.0)
    return (when - offset).replace(tzinfo=dt.UTC)


def log_time_origin(scenario: Scenario) -> int:
    """The log time of the departure, t = 0: its UTC time in whole nanoseconds since the
    Unix epoch (:func:`departure_utc`, to the microsecond). A departure before 1970 or after
    about 2200, which MCAP's times cannot hold, is stamped at 0 instead (log times are then
    t since departure, as in logs written before the times were UTC)."""
    try:
        origin = (departure_utc(scenario) - _EPOCH) // dt.timedelta(microseconds=1) * 1000
    except OverflowError:  # a date near year 1 or 9999, shifted by the longitude
        return 0
    return origin if origin in _LOG_TIME_ORIGINS else 0


def _departure_utc_text(scenario: Scenario) -> str:
    try:
        return departure_utc(scenario).isoformat()
    except OverflowError:
        return "out of range"


def recording_metadata(
    scenario: Scenario, source: str, seed: int | None, extra: Mapping[str, Any] | None
) -> dict[str, str]:
    """The ``recording`` record: format, source, frame, time base, departure, clock, dT."""
    origin = log_time_origin(scenario)
    recording = {
        "format": LOG_FORMAT,
        "version": str(LOG_VERSION),
        "source": source,
        "frame": f"{scene.FRAME_ID}: x east, y north, z up [m], origin on the ground at "
        "the site; body FLU; local frame of the project is x north, y east, z up",
        "time": "log_time = log_time_origin + t [ns], log_time_origin the departure in UTC "
        "[ns since the Unix epoch]; t [s] since departure is a field of every suav_sitl "
        "message",
        "log_time_origin": str(origin),
        "departure": scenario.site.departure.isoformat(),
        "departure_utc": _departure_utc_text(scenario),
        "clock": scenario.site.clock,
        "dt": repr(float(scenario.flight.dt)),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    if seed is not None:
        recording["seed"] = str(seed)
    recording.update({str(k): str(v) for k, v in (extra or {}).items()})
    return recording


def scenario_metadata(scenario: Scenario) -> dict[str, str]:
    """The ``scenario`` record: its name, its file and its TOML text."""
    return {"name": scenario.name, "source": str(scenario.source), "text": scenario.text}


def plan_metadata(plan) -> dict[str, Any]:
    """The ``plan`` record of a :class:`~suav_sitl.plan.Plan`."""
    params = [
        {"building": name, "rho": float(p[0]), "sigma": float(p[1]), "theta": float(p[2])}
        for name, p in zip(plan.building_names, plan.params, strict=True)
    ]
    return {
        "method": plan.method,
        "objective": plan.objective,
        "seed": "" if plan.seed is None else str(plan.seed),
        "pop_size": str(plan.pop_size),
        "max_iter": str(plan.max_iter),
        "params": params,
        "cost": repr(float(plan.cost)),
        "feasible": "true" if plan.feasible else "false",
        "infeasible_reason": plan.infeasible_reason,
        "flight_time": repr(plan.flight_time),
        "energy_total": repr(plan.energy_total),
        "energy_min": repr(plan.energy_min),
        "history": [float(v) if math.isfinite(v) else str(v) for v in plan.history],
        "extra": plan.extra,
        "scenario_source": plan.scenario_source,
    }


def _one_line(text: str) -> str:
    """The first non-empty line of ``text``, its whitespace collapsed, at most a few hundred
    characters."""
    line = next((line for line in str(text).splitlines() if line.strip()), "")
    line = " ".join(line.split())
    return line if len(line) <= _REASON_LENGTH else line[: _REASON_LENGTH - 3] + "..."


def abort_reason(error: BaseException | None) -> str:
    """Why a run that ended by ``error`` was aborted, in one line; "" when it was not.

    ``None`` and ``SystemExit`` with status 0 (or none) are not aborts. ``SystemExit(128 + N)``
    is how this package ends a run on signal N (see ``suav_sitl.record.signals``), and reads
    "interrupted by SIGTERM"; ``KeyboardInterrupt`` reads "interrupted by SIGINT".
    """
    if error is None:
        return ""
    if isinstance(error, SystemExit):
        code = error.code
        if code is None or code == 0:
            return ""
        if isinstance(code, int) and not isinstance(code, bool):
            try:
                return f"interrupted by {signal.Signals(code - 128).name}"
            except ValueError:
                return f"exit status {code}"
        return _one_line(str(code)) or "SystemExit"
    text = _one_line(str(error))
    if type(error) is KeyboardInterrupt and not text:
        return "interrupted by SIGINT"
    name = type(error).__name__
    return _one_line(f"{name}: {text}") if text else name


def status_metadata(reason: str) -> dict[str, str]:
    """The ``status`` record: ``completed``, or ``aborted`` for ``reason`` (not empty)."""
    reason = _one_line(reason)
    return {"status": ABORTED if reason else COMPLETED, "reason": reason}
