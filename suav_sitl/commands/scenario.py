"""``suav-sitl scenario show|check``: print or validate a scenario."""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING

from suav_sitl.commands.common import (
    add_scenario_argument,
    add_wind_arguments,
    scenario_from_args,
    scenario_name_from_args,
)

if TYPE_CHECKING:
    from suav_sitl.scenario import Scenario


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("scenario", help="show or check a scenario file")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    show = actions.add_parser(
        "show",
        help="print a scenario's buildings, sun, sky and power",
        description="Print a scenario: its site, the sun and the clear sky at departure, the "
        "level-flight power balance and which buildings shade the flight height. Give the "
        "scenario as --scenario FILE or as FILE.",
    )
    add_scenario_argument(show, positional=True)
    add_wind_arguments(show)
    show.set_defaults(func=_show)
    check = actions.add_parser(
        "check",
        help="validate a scenario file",
        description="Read a scenario as every command does and report the first problem in one "
        "line (exit status 2), or ok. Give the scenario as --scenario FILE or as FILE.",
    )
    add_scenario_argument(check, positional=True, required=True)
    check.set_defaults(func=_check)


def _check(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    _print_warnings(scenario)
    name = scenario_name_from_args(args)
    print(f"{name}: ok ({scenario.name}, {len(scenario.buildings)} buildings)")
    return 0


def _show(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    _print_warnings(scenario)
    print(describe(scenario))
    return 0


def _print_warnings(scenario: Scenario) -> None:
    for warning in scenario_warnings(scenario):
        print(f"suav-sitl: warning: {warning}", file=sys.stderr)


def scenario_warnings(scenario: Scenario) -> list[str]:
    """Conditions that are legal but worth a word, one line each (e.g. a sun below the horizon).

    Needs no compiled code: ``scenario check`` calls it."""
    from suav_sitl.sun import sun_position

    site = scenario.site
    sun = sun_position(site.departure, site.latitude_deg, site.longitude_deg, model=site.clock)
    elevation = math.degrees(float(sun.elevation))
    if elevation <= 0:
        return [
            f"{scenario.source}: the sun is below the horizon at departure "
            f"(elevation {elevation:.1f} deg): the aircraft flies on its battery"
        ]
    return []


def describe(scenario: Scenario) -> str:
    """A one-screen text summary of a scenario at departure."""
    import numpy as np

    from suav_sitl import dynamics, wind
    from suav_sitl.shadow import shadow_outline

    site, flight, aircraft = scenario.site, scenario.flight, scenario.aircraft
    sun, sky = dynamics.sun_and_sky(scenario, [0.0])
    sun, sky = sun[0], sky[0]
    below = "  (below the horizon: no sunlight)" if float(sun.elevation) <= 0 else ""
    level = dynamics.power_state(scenario, sun, sky, flight.start_point, flight.heading0, 0.0)
    width = max([10, *(len(b.name) for b in scenario.buildings)])
    lines = [
        f"scenario  {scenario.name}  ({scenario.source})",
        f"site      {site.latitude_deg:.2f} N  {site.longitude_deg:.2f} E  "
        f"{site.departure.isoformat()}  clock={site.clock}",
        f"sun       elevation {math.degrees(float(sun.elevation)):.2f} deg  "
        f"azimuth {math.degrees(float(sun.azimuth)):.2f} deg{below}",
        f"sky       {scenario.sky.model}: beam normal {float(sky.beam_normal):.1f}  "
        f"diffuse {float(sky.diffuse_horizontal):.1f}  "
        f"global {float(sky.global_horizontal):.1f} W/m^2"
        f"  (tau_b {scenario.sky.tau_b}, tau_d {scenario.sky.tau_d}, "
        f"albedo {scenario.sky.albedo})",
        f"flight    {_point(flight.start)} -> {_point(flight.goal)} at {flight.height:g} m, "
        f"{aircraft.speed:g} m/s, dT {flight.dt:g} s, "
        f"phi_max {math.degrees(aircraft.max_bank):g} deg",
        f"wind      {wind.describe(scenario.wind)}",
        f"power     level, heading to goal: in {float(level.p_in):.2f} W, "
        f"out {float(level.p_out):.2f} W, net {float(level.p_in - level.p_out):+.2f} W; "
        f"stored {aircraft.initial_energy:g} J",
        "",
        f"{'building':{width}s} {'kind':12s} {'center (x, y, z) m':24s} "
        f"{'axes (a, b, c) m':22s} {'exponents':12s} {'yaw deg':>7s} {'top m':>6s}  "
        f"shades {flight.height:g} m",
    ]
    for building in scenario.buildings:
        outline = shadow_outline(building, sun, flight.height)
        if len(outline):
            reach = np.ptp(outline, axis=0)
            shade = f"yes (shadow {reach[0]:.0f} x {reach[1]:.0f} m)"
        else:
            shade = "no"
        lines.append(
            f"{building.name:{width}s} {building.kind:12s} "
            f"{_point(building.center):24s} {_point(building.axes):22s} "
            f"{_point(building.exponents):12s} {math.degrees(building.yaw):7.1f} "
            f"{building.top:6.0f}  {shade}"
        )
    return "\n".join(lines)


def _point(values) -> str:
    """(x, y, ...) to 0.1."""
    return "(" + ", ".join(f"{round(float(v), 1):g}" for v in values) + ")"
