"""The scenarios shipped with the package, ``<name>.toml``; :mod:`suav_sitl.scenario` reads
them. Listing them needs nothing else, for the command line's help."""

from __future__ import annotations

from importlib import resources

EMBEDDED_PACKAGE = __name__


def embedded_scenario_names() -> tuple[str, ...]:
    """Names of the scenarios shipped with the package, sorted (``"default"``, ...)."""
    folder = resources.files(EMBEDDED_PACKAGE)
    return tuple(
        sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))
    )
