"""suav-sitl: energy-aware path planning for solar-powered UAVs among buildings.

Wu et al. 2018 (RIFDS streamlines, IWOA, ASHRAE clear sky, building shadows), flown on a
MAVLink SITL vehicle and recorded to MCAP for replay in rerun.
"""


def __getattr__(name: str) -> str:
    """``__version__``, read from the installed metadata when first asked for (importing
    ``importlib.metadata`` takes a tenth of a second, which ``suav-sitl --help`` need not pay)."""
    if name != "__version__":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        found = version("suav-sitl")
    except PackageNotFoundError:  # running from a source tree that is not installed
        found = "0.0.0+unknown"
    globals()["__version__"] = found
    return found
