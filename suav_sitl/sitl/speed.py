"""The vehicle's ``--speed``: lockstep, real time or N times real time (see
:mod:`suav_sitl.sitl.clock`, which flies it). Apart from the clock, so that a command line
can read it without loading the vehicle and its compiled physics."""

from __future__ import annotations

import math


def parse_speed(text: str | float | None) -> float | None:
    """``"lockstep"`` -> None, ``"realtime"`` -> 1.0, ``"N"`` -> N (> 0). Raises ValueError."""
    if text is None:
        return None
    if isinstance(text, int | float):
        value = float(text)
    else:
        word = str(text).strip().lower()
        if word == "lockstep":
            return None
        if word == "realtime":
            return 1.0
        value = float(word.rstrip("x"))
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"speed must be lockstep, realtime or a number > 0, got {text!r}")
    return value


def speed_label(speed: float | None) -> str:
    """A speed as the command line writes it: lockstep, realtime or Nx."""
    return "lockstep" if speed is None else "realtime" if speed == 1.0 else f"{speed:g}x"
