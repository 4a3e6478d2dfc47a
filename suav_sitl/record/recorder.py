"""The flight recorder's API, and the two recorders that have it.

- :class:`~suav_sitl.record.writer.FlightRecorder` encodes and writes in this process.
- :class:`~suav_sitl.record.spool.BackgroundRecorder` packs each call into a pipe to a
  child process that runs a ``FlightRecorder``, which pays off where a core is free.

Both satisfy :class:`Recorder`; :func:`open_recorder` makes either one::

    with open_recorder("out/flight.mcap", scenario, plan=plan, background=True) as recorder:
        recorder.record_step(record, command)
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from suav_sitl.flight_record import record_at
from suav_sitl.record.metadata import abort_reason
from suav_sitl.record.signals import SafePointSignals
from suav_sitl.scenario import Scenario

UPLINK = "uplink"  # ground -> vehicle
DOWNLINK = "downlink"  # vehicle -> ground
DIRECTIONS = (UPLINK, DOWNLINK)


@runtime_checkable
class Recorder(Protocol):
    """What a flight recorder does; see :class:`~suav_sitl.record.writer.FlightRecorder`
    for each method. All ``t`` are simulation time since departure [s]."""

    path: Path
    scenario: Scenario
    step_count: int
    mavlink_count: int

    @property
    def closed(self) -> bool: ...

    def __enter__(self) -> Recorder: ...

    def __exit__(self, *exc_info) -> None: ...

    def close(self) -> None: ...

    def mark_aborted(self, reason: str) -> None: ...

    def drain(self) -> None: ...

    def flush(self) -> None: ...

    def record_step(
        self,
        record: Mapping[str, Any],
        bank_command: float | None = None,
        *,
        bank_limit: float | None = None,
        latitude: float | None = None,
        longitude: float | None = None,
        altitude: float | None = None,
    ) -> None: ...

    def record_samples(self, samples: Mapping[str, np.ndarray], bank_commands=None) -> None: ...

    def record_mavlink(
        self,
        t: float,
        data: bytes,
        direction: str,
        *,
        name: str | None = None,
        msg_id: int | None = None,
        system_id: int | None = None,
        component_id: int | None = None,
    ) -> None: ...

    def record_frames(self, frames: Iterable[tuple]) -> None: ...

    def record_mavlink_message(self, t: float, message, direction: str) -> None: ...

    def write_message(self, topic: str, message, t: float) -> None: ...

    def write_encoded(
        self, topic: str, schema_name: str, schema_data: bytes, data: bytes, t: float
    ) -> None: ...

    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None: ...

    def event(self, t: float, text: str, level: str = "info", name: str = "suav-sitl") -> None: ...

    def record_plan(self, plan, t: float = 0.0) -> None: ...

    def record_buildings(self, t: float = 0.0) -> None: ...


def open_recorder(
    path: str | Path, scenario: Scenario, *, background: bool = False, **options: Any
) -> Recorder:
    """A recorder of one flight to ``path``: in this process, or with ``background=True``
    in a child process. ``options`` are :class:`~suav_sitl.record.writer.FlightRecorder`'s."""
    if background:
        from suav_sitl.record.spool import BackgroundRecorder

        return BackgroundRecorder(path, scenario, **options)
    from suav_sitl.record.writer import FlightRecorder

    return FlightRecorder(path, scenario, **options)


class RecorderBase(SafePointSignals):
    """What both recorders share: the context manager, the run's status, and the calls made
    of other calls (the subclass has ``close``, ``record_step`` and ``record_mavlink``).

    The run's status: ``close`` ends the log with a ``status`` record
    (:mod:`suav_sitl.record.metadata`), ``aborted`` when :meth:`mark_aborted` was called or
    when ``close`` runs while an exception propagates (a ``with`` block or a ``finally``
    clause left by an exception, Ctrl-C or SIGTERM), else ``completed``.
    """

    _closed: bool
    _abort_reason: str = ""

    def __enter__(self):
        return self

    def __exit__(self, exc_type, error, traceback) -> None:
        self.mark_aborted(abort_reason(error))
        self.close()

    def mark_aborted(self, reason: str) -> None:
        """Have the log say the run was aborted, for ``reason`` (one line; "" does nothing).

        The first reason given stands. It only sets an attribute, so a signal handler may
        call it; the ``status`` record is written by ``close``."""
        if reason and not self._abort_reason:
            self._abort_reason = str(reason)

    def _closing_reason(self) -> str:
        """Why the run was aborted, for ``close``: :meth:`mark_aborted`'s reason, else the
        exception propagating through the caller of ``close``; "" for a completed run."""
        return self._abort_reason or abort_reason(sys.exc_info()[1])

    @property
    def closed(self) -> bool:
        return self._closed

    def record_samples(self, samples: Mapping[str, np.ndarray], bank_commands=None) -> None:
        """Every step of a flight record held as arrays (``suav_sitl.flight_record``);
        ``bank_commands`` default to the flown bank."""
        commands = samples["bank"] if bank_commands is None else np.asarray(bank_commands)
        for k in range(len(samples["t"])):
            self.record_step(record_at(samples, k), commands[k])

    def record_frames(self, frames: Iterable[tuple]) -> None:
        """Many MAVLink frames, in order; each a tuple of :meth:`record_mavlink`'s arguments,
        ``(t, data, direction, name, msg_id, system_id, component_id)``, with None for a
        name or id to be read from the frame. One call instead of one per frame, which a
        link with a batch of frames in hand makes to spare its calls."""
        for t, data, direction, name, msg_id, system_id, component_id in frames:
            self.record_mavlink(
                t,
                data,
                direction,
                name=name,
                msg_id=msg_id,
                system_id=system_id,
                component_id=component_id,
            )

    def record_mavlink_message(self, t: float, message, direction: str) -> None:
        """A pymavlink message object, after it was packed or parsed (uses its buffer)."""
        self.record_mavlink(
            t,
            message.get_msgbuf(),
            direction,
            name=message.get_type(),
            msg_id=message.get_msgId(),
            system_id=message.get_srcSystem(),
            component_id=message.get_srcComponent(),
        )

    @staticmethod
    def _check_direction(direction: str) -> None:
        if direction != UPLINK and direction != DOWNLINK:
            raise ValueError(f"direction must be one of {DIRECTIONS}, got {direction!r}")
