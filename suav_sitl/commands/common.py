"""Argument helpers shared by the sub-commands.

Building the parser imports nothing heavy (no NumPy, numba, scipy, pandas or matplotlib):
``suav-sitl --help`` answers at once. The closed sets of choices are therefore written out
here; the tests hold each one equal to the library's.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from suav_sitl.errors import UserError
from suav_sitl.scenarios import embedded_scenario_names

if TYPE_CHECKING:
    from suav_sitl.scenario import Scenario

#: ``suav_sitl.optim.METHODS``.
METHOD_NAMES = ("iwoa", "woa", "gwo", "gsa", "pso", "de")
#: ``suav_sitl.optim.VARIANTS``: named readings of a method.
METHOD_READINGS = ("iwoa:paper", "iwoa:elite", "gsa:paper")
#: ``suav_sitl.cost.OBJECTIVES``.
OBJECTIVE_NAMES = ("balanced", "time", "energy")
#: ``suav_sitl.wind.TURBULENCE_LEVELS``.
TURBULENCE_NAMES = ("none", "light", "moderate", "severe")
#: ``suav_sitl.front.FRONT_METHODS``.
FRONT_METHOD_NAMES = ("nsga2", "mowoa")
#: ``suav_sitl.sitl.mission.FORMATS``, ``ENDS`` and ``DEFAULT_TOLERANCE`` [m].
MISSION_FORMATS = ("waypoints", "plan")
MISSION_ENDS = ("loiter", "rtl", "land")
MISSION_TOLERANCE = 2.0
#: ``suav_sitl.record.replay_checks.CHECKS``.
CHECK_NAMES = (
    "run_completed",
    "no_building_entered",
    "bank_within_limit",
    "energy_non_negative",
    "shadow_flag",
    "energy_integral",
    "replay",
)


class UsageError(UserError):
    """A command line the parser refuses: one line and exit status 2, as every user error."""


class HelpFormatter(argparse.HelpFormatter):
    """Adds ``(default: X)`` to every option whose default means something: not None, not
    a flag's False, and not where the help already says what the default is."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            "(default:" in text
            or action.default is None
            or action.default is argparse.SUPPRESS
            or action.nargs == 0  # flags: store_true, store_const, help, version
        ):
            return text
        return f"{text} (default: %(default)s)".lstrip()


class Parser(argparse.ArgumentParser):
    """An argument parser whose help shows the defaults and whose errors are one line
    (raised as :class:`UsageError`, not printed with the usage); its sub-parsers are of the
    same kind."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        command = self.prog.removeprefix("suav-sitl").strip()
        where = f"; see suav-sitl {command} --help" if command else "; see suav-sitl --help"
        raise UsageError(f"{message}{where}")


def choice(
    kind: str, names: Sequence[str], also: Sequence[str] = (), any_case: bool = False
) -> Callable[[str], str]:
    """An argparse ``type`` that accepts one of ``names`` (or of ``also``, spellings not
    listed, such as ``iwoa:elite``; in any case with ``any_case``) and refuses anything else
    in one line naming them."""
    accepted = frozenset((*names, *also))
    listed = ", ".join(names) + (f" (or {', '.join(also)})" if also else "")

    def parse(text: str) -> str:
        if (text.lower() if any_case else text) not in accepted:
            raise argparse.ArgumentTypeError(f"unknown {kind} {text!r}; use one of {listed}")
        return text

    parse.__name__ = kind
    return parse


def choice_list(
    kind: str, names: Sequence[str], also: Sequence[str] = (), any_case: bool = False
) -> Callable[[str], str]:
    """Like :func:`choice`, for a comma-separated list of them (returned as given)."""
    one = choice(kind, names, also, any_case)

    def parse(text: str) -> str:
        items = [item.strip() for item in text.split(",") if item.strip()]
        if not items:
            raise argparse.ArgumentTypeError(f"no {kind} in {text!r}")
        for item in items:
            one(item)
        return text

    parse.__name__ = f"{kind} list"
    return parse


def method_argument(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--method``: an optimiser or a named reading of one; ``default`` None means the
    scenario's ``[planner] method``."""
    parser.add_argument(
        "--method",
        type=choice("method", METHOD_NAMES, METHOD_READINGS),
        default=default,
        metavar="METHOD",
        help=f"optimiser: {', '.join(METHOD_NAMES)}, or a reading such as iwoa:elite"
        + (
            ""
            if default
            else " (default: the scenario's [planner] method, iwoa in the embedded ones)"
        ),
    )


def objective_argument(parser: argparse.ArgumentParser) -> None:
    """``--objective``: the paper's three frameworks (Table 2)."""
    parser.add_argument(
        "--objective",
        type=choice("objective", OBJECTIVE_NAMES),
        default="balanced",
        metavar="|".join(OBJECTIVE_NAMES),
        help="balanced: the paper's proposed framework; time or energy: its time- or "
        "energy-optimal one",
    )


def add_budget_arguments(parser: argparse.ArgumentParser) -> None:
    """``--pop N`` and ``--iters N``: the optimiser's budget, the scenario's by default."""
    parser.add_argument(
        "--pop",
        type=int,
        default=None,
        metavar="N",
        help="population size (default: the scenario's [planner] pop_size)",
    )
    parser.add_argument(
        "--iters",
        type=int,
        default=None,
        metavar="N",
        help="iterations (default: the scenario's [planner] iterations)",
    )


def out_argument(
    parser: argparse.ArgumentParser,
    what: str,
    default: str | None,
    metavar: str,
    old: str | None = None,
    **kwargs,
) -> None:
    """``-o/--out``: where a command writes its output (a file or a folder). ``old``, an
    earlier spelling such as ``--output``, keeps working, hidden from the help."""
    parser.add_argument("-o", "--out", default=default, metavar=metavar, help=what, **kwargs)
    if old:
        parser.add_argument(old, dest="out", default=default, help=argparse.SUPPRESS)


def add_scenario_argument(
    parser: argparse.ArgumentParser, positional: bool = False, required: bool = False
) -> None:
    """``--scenario FILE|NAME``: a scenario file or the name of an embedded scenario; the
    embedded default when omitted (unless ``required``). With ``positional``, a positional
    FILE does the same (the older spelling of ``scenario show|check``)."""
    names = ", ".join(embedded_scenario_names())
    help_text = f"a scenario TOML file, or an embedded scenario's name: {names}"
    if not required:
        help_text += " (default: the embedded default)"
    parser.add_argument("--scenario", default=None, metavar="FILE", help=help_text)
    if positional:
        parser.add_argument(
            "scenario_file", nargs="?", default=None, metavar="FILE", help="the same as --scenario"
        )
    parser.set_defaults(scenario_required=required)


def scenario_name_from_args(args: argparse.Namespace) -> str | None:
    """The ``--scenario`` (or positional FILE) text, None for the default; a
    :class:`UsageError` for both, or for neither where one is required."""
    given = [v for v in (args.scenario, getattr(args, "scenario_file", None)) if v is not None]
    if len(given) > 1:
        raise UsageError(f"give the scenario once: FILE or --scenario FILE, not both ({given})")
    if not given and getattr(args, "scenario_required", False):
        raise UsageError("a scenario is needed: FILE or --scenario FILE")
    return given[0] if given else None


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario ``--scenario`` names: a file that exists, else an embedded scenario; with
    the wind options (:func:`add_wind_arguments`) in place of its ``[wind]`` fields."""
    from suav_sitl.scenario import default_scenario, find_scenario

    name = scenario_name_from_args(args)
    scenario = default_scenario() if name is None else find_scenario(name)
    return with_wind_arguments(scenario, args)


#: The wind options: (flag, the scenario's [wind] field, type, metavar, help).
WIND_OPTIONS = (
    ("--wind", "speed", float, "M/S", "steady wind speed [m/s]"),
    ("--wind-from", "from", float, "DEG", "where the wind blows from [deg], clockwise from north"),
    (
        "--turbulence",
        "turbulence",
        choice("turbulence level", TURBULENCE_NAMES),
        "|".join(TURBULENCE_NAMES),
        "Dryden turbulence (MIL-F-8785C low altitude)",
    ),
    ("--wind-seed", "seed", int, "N", "the turbulence's seed"),
)


def add_wind_arguments(parser: argparse.ArgumentParser) -> None:
    """``--wind``, ``--wind-from``, ``--turbulence``, ``--wind-seed``: set the scenario's
    ``[wind]`` fields from the command line (each defaults to the scenario's)."""
    group = parser.add_argument_group("wind (each in place of the scenario's [wind] field)")
    for flag, key, kind, metavar, help_text in WIND_OPTIONS:
        group.add_argument(
            flag,
            dest=f"wind_{key}",
            type=kind,
            metavar=metavar,
            help=f"{help_text} (default: the scenario's)",
        )


def with_wind_arguments(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """``scenario`` with the wind options given on the command line (validated like the
    file: a bad value is a one-line :class:`~suav_sitl.scenario.ScenarioError`)."""
    from suav_sitl.scenario import with_overrides

    overrides = {
        f"wind.{key}": getattr(args, f"wind_{key}")
        for _, key, *_ in WIND_OPTIONS
        if getattr(args, f"wind_{key}", None) is not None
    }
    return with_overrides(scenario, overrides)
