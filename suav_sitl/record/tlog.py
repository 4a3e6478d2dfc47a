"""Telemetry logs as ground stations write them (MAVProxy's and QGroundControl's ``.tlog``).

A tlog is the MAVLink frames one after another, each preceded by its time of receipt as an
8-byte big-endian count of microseconds since the Unix epoch (UTC). ``pymavlink``'s
``mavutil.mavlink_connection(FILE)`` reads it (it takes the extension ``.tlog`` as the sign),
and so do MAVExplorer and QGroundControl's log replay.

- :class:`TlogWriter` writes frames as they pass; as a ground-link observer
  (``on_mavlink``) it stamps each with the wall clock, as MAVProxy does.
- :func:`export_tlog` writes the ``/mavlink`` channel of an MCAP flight log, stamped at the
  flight's departure in UTC (:func:`departure_utc`) plus its time from departure.
"""

from __future__ import annotations

import datetime as dt
import math
import struct
import time
from pathlib import Path

from suav_sitl.errors import UserError
from suav_sitl.record.metadata import departure_utc

__all__ = ["TlogWriter", "departure_utc", "export_tlog", "unix_us"]

_STAMP = struct.Struct(">Q")


def unix_us(when: dt.datetime) -> int:
    """Microseconds since the Unix epoch of an aware datetime."""
    return round(when.timestamp() * 1e6)


class TlogWriter:
    """Appends stamped MAVLink frames to a tlog file; ``with`` closes it."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("wb")
        self.frames = 0

    def write(self, frame: bytes, stamp_us: int) -> None:
        """One frame, received at ``stamp_us`` [us since the epoch]."""
        self._file.write(_STAMP.pack(int(stamp_us)))
        self._file.write(bytes(frame))
        self.frames += 1

    def on_mavlink(self, event) -> None:
        """Ground-link hook: every frame sent or received, stamped now (wall clock)."""
        self.write(event.raw, round(time.time() * 1e6))

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def export_tlog(log, out: str | Path) -> int:
    """Write the ``/mavlink`` frames of a :class:`~suav_sitl.record.reader.FlightLog` to the
    tlog ``out``, stamped at the departure in UTC plus ``t``; the number of frames."""
    frames = log.mavlink
    try:
        start = unix_us(departure_utc(log.scenario))
    except OverflowError:  # a date near year 1 or 9999, shifted by the longitude
        raise UserError(
            f"{log.path}: its departure {log.scenario.site.departure} cannot be stamped in UTC "
            "for a tlog"
        ) from None
    with TlogWriter(out) as writer:
        for t, data in zip(frames.get("t", ()), frames.get("data", ()), strict=True):
            offset = 0 if math.isnan(t) else round(float(t) * 1e6)
            writer.write(bytes(data), start + offset)
        return writer.frames
