"""Sun position: elevation and azimuth of the sun at a site (eq. 5 [1]_, or NREL's SPA [5]_).

The models and references are those of :mod:`suav_sitl.solar`, which re-exports every name
here; this module needs only NumPy (pandas and pvlib are imported when a model needs them),
so validating a scenario does not pay for the compiled irradiance code.

Frames follow ``docs/paper-corrections.md#frames-and-units``: azimuth clockwise from north,
angles in radians.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

import numpy as np

SUN_MODELS = ("paper", "spa")


@dataclass(frozen=True)
class SunPosition:
    """Sun elevation alpha_e and azimuth alpha_z [rad], azimuth clockwise from north."""

    elevation: np.ndarray
    azimuth: np.ndarray

    @property
    def direction(self) -> np.ndarray:
        """Unit vector toward the sun in (north, east, up), shape (..., 3); minus eq. 6."""
        el, az = np.asarray(self.elevation), np.asarray(self.azimuth)
        return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1)

    def __getitem__(self, index) -> SunPosition:
        return SunPosition(np.asarray(self.elevation)[index], np.asarray(self.azimuth)[index])


def declination(day_of_year: np.ndarray) -> np.ndarray:
    """Solar declination delta [rad] (eq. 5): 0.4093 sin(2 pi (284 + n) / 365)."""
    return 0.4093 * np.sin(2 * np.pi * (284 + np.asarray(day_of_year, dtype=float)) / 365)


def hour_angle(solar_hours: np.ndarray) -> np.ndarray:
    """Hour angle H [rad], positive in the afternoon: 15 deg per hour from solar noon."""
    return np.radians(15.0 * (np.asarray(solar_hours, dtype=float) - 12.0))


def sun_position_solar_time(
    day_of_year: np.ndarray, solar_hours: np.ndarray, lat: float
) -> SunPosition:
    """Sun position of the ``paper`` model (eq. 5, azimuth corrected: docs/paper-corrections.md).

    Parameters
    ----------
    day_of_year : array_like
        n_day, 1 on 1 January.
    solar_hours : array_like
        Local solar time [h].
    lat : float
        Latitude [rad].
    """
    delta = declination(day_of_year)
    h = hour_angle(solar_hours)
    east = -np.cos(delta) * np.sin(h)
    north = np.sin(delta) * np.cos(lat) - np.cos(delta) * np.sin(lat) * np.cos(h)
    up = np.sin(delta) * np.sin(lat) + np.cos(delta) * np.cos(lat) * np.cos(h)
    elevation = np.arcsin(np.clip(up, -1.0, 1.0))
    azimuth = np.mod(np.arctan2(east, north), 2 * np.pi)
    return SunPosition(elevation, azimuth)


def _as_times(when):
    """``when`` as a pandas DatetimeIndex (pandas is imported here: it takes most of a second,
    and one datetime needs none of it)."""
    import pandas as pd

    if isinstance(when, dt.datetime | pd.Timestamp | np.datetime64 | str):
        return pd.DatetimeIndex([pd.Timestamp(when)])
    return pd.DatetimeIndex(when)


def _day_and_hours(when) -> tuple[np.ndarray, np.ndarray]:
    """Day of year (1 on 1 January) and clock time [h] of ``when``, as read on its own clock
    (any time zone is ignored); one datetime without pandas, any other ``when`` through it."""
    if isinstance(when, dt.datetime):
        day, times = np.array([when.timetuple().tm_yday]), when
    else:
        times = _as_times(when)
        day = times.day_of_year.to_numpy()
    hours = times.hour + times.minute / 60 + (times.second + times.microsecond / 1e6) / 3600
    return day, np.atleast_1d(np.asarray(hours, dtype=float))


def sun_position(when, lat_deg: float, lon_deg: float, model: str = "paper") -> SunPosition:
    """Sun elevation and azimuth [rad] at ``when``.

    Parameters
    ----------
    when : datetime or sequence of datetimes
        ``paper``: read as local solar time (any time zone is ignored). ``spa``: must be
        timezone-aware.
    lat_deg, lon_deg : float
        Site latitude and longitude [deg], east positive. ``paper`` ignores the longitude.
    model : {"paper", "spa"}

    Returns
    -------
    SunPosition
        Scalars for a single time, else arrays of the times' shape.
    """
    if model not in SUN_MODELS:
        raise ValueError(f"unknown sun model {model!r}; use one of {', '.join(SUN_MODELS)}")
    scalar = isinstance(when, dt.datetime | np.datetime64 | str)  # a pd.Timestamp is a datetime
    if model == "paper":
        day, hours = _day_and_hours(when)
        sun = sun_position_solar_time(day, hours, np.radians(lat_deg))
    else:
        times = _as_times(when)
        if times.tz is None:
            raise ValueError("the spa sun model needs a timezone-aware time")
        from pvlib import solarposition

        frame = solarposition.get_solarposition(times, lat_deg, lon_deg, method="nrel_numpy")
        sun = SunPosition(
            np.radians(frame["apparent_elevation"].to_numpy()),
            np.radians(frame["azimuth"].to_numpy()),
        )
    return sun[0] if scalar else sun
