"""``suav-sitl scenario show|check``: output, warnings, and bad input as one line and status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from scenario_cases import BAD_CASES, default_text, set_value

from suav_sitl.cli import main
from suav_sitl.scenario import default_scenario

NIGHT = set_value("site", "local_time", "00:30:00")


def write(tmp_path, text, name="scenario.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "suav_sitl", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


# ---------------------------------------------------------------------------------------------
# End to end, in a fresh interpreter
# ---------------------------------------------------------------------------------------------


def test_show_default_end_to_end():
    result = run_cli("scenario", "show")
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    out = result.stdout
    assert "elevation 41.78 deg" in out and "azimuth 180.00 deg" in out
    assert "beam normal" in out and "diffuse" in out and "global" in out
    assert "power" in out and " in " in out and " out " in out
    scenario = default_scenario()
    rows = {line.split()[0]: line for line in out.splitlines() if line.split()}
    for building in scenario.buildings:
        shades = building.top > scenario.flight.height
        assert rows[building.name].endswith("no") is not shades, rows[building.name]
    assert "yes (shadow" in out


@pytest.mark.parametrize("case_id", ["syntax-double-equals", "nan-mass", "start-inside"])
def test_check_bad_file_end_to_end(tmp_path, case_id):
    case = next(c for c in BAD_CASES if c.id == case_id)
    path = write(tmp_path, case.edit(default_text()), f"{case.id}.toml")
    result = run_cli("scenario", "check", str(path))
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("suav-sitl: error: ")
    assert str(path) in lines[0] and case.problem in lines[0]
    assert "Traceback" not in result.stderr


def test_show_at_night_end_to_end(tmp_path):
    path = write(tmp_path, NIGHT(default_text()), "night.toml")
    result = run_cli("scenario", "show", str(path))
    assert result.returncode == 0, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("suav-sitl: warning: ")
    assert "below the horizon" in lines[0]
    assert "below the horizon" in result.stdout
    assert "in 0.00 W" in result.stdout


# ---------------------------------------------------------------------------------------------
# In process
# ---------------------------------------------------------------------------------------------


def test_check_good_file(tmp_path, capsys):
    path = write(tmp_path, default_text(), "good.toml")
    assert main(["scenario", "check", str(path)]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    assert captured.out.strip() == (
        f"{path}: ok ({default_scenario().name}, {len(default_scenario().buildings)} buildings)"
    )


def test_show_file_names_its_source(tmp_path, capsys):
    path = write(tmp_path, default_text(), "mine.toml")
    assert main(["scenario", "show", str(path)]) == 0
    captured = capsys.readouterr()
    assert str(path) in captured.out.splitlines()[0]
    assert captured.err == ""


def test_check_at_night_warns_and_passes(tmp_path, capsys):
    path = write(tmp_path, NIGHT(default_text()), "night.toml")
    assert main(["scenario", "check", str(path)]) == 0
    captured = capsys.readouterr()
    assert len(captured.err.splitlines()) == 1
    assert "warning" in captured.err and "below the horizon" in captured.err
    assert "ok" in captured.out


@pytest.mark.parametrize("case", BAD_CASES, ids=lambda c: c.id)
def test_check_bad_file(tmp_path, capsys, case):
    path = write(tmp_path, case.edit(default_text()), f"{case.id}.toml")
    assert main(["scenario", "check", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.endswith("\n") and captured.err.count("\n") == 1, captured.err
    line = captured.err.rstrip("\n")
    assert line.startswith(f"suav-sitl: error: {path}: ")
    if case.field is not None:
        assert f": {case.field}" in line
    assert case.problem in line


@pytest.mark.parametrize("case_id", ["missing-axes", "bank-ninety", "goal-is-start"])
def test_show_bad_file(tmp_path, capsys, case_id):
    case = next(c for c in BAD_CASES if c.id == case_id)
    path = write(tmp_path, case.edit(default_text()), f"{case.id}.toml")
    assert main(["scenario", "show", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and case.field in captured.err


def test_check_missing_file(tmp_path, capsys):
    assert main(["scenario", "check", str(tmp_path / "absent.toml")]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "cannot read" in captured.err


def test_show_and_check_an_embedded_scenario_by_name(capsys):
    assert main(["scenario", "show", "default"]) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[0] == "scenario  beijing-block  (<default:default.toml>)"
    assert captured.err == ""
    assert main(["scenario", "check", "default"]) == 0
    assert capsys.readouterr().out.startswith("default: ok (beijing-block, ")


def test_a_file_wins_over_an_embedded_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, set_value("", "name", '"local"')(default_text()), "default")
    assert main(["scenario", "show", "default"]) == 0
    assert "scenario  local  (default)" in capsys.readouterr().out


def test_unknown_name_lists_the_embedded_scenarios(capsys):
    assert main(["scenario", "show", "atlantis"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == (
        "suav-sitl: error: atlantis: cannot read: No such file or directory "
        "(embedded scenarios: default, helsinki)\n"
    )


def test_scenario_option_takes_a_name():
    import argparse

    from suav_sitl.commands.common import add_scenario_argument, scenario_from_args

    parser = argparse.ArgumentParser()
    add_scenario_argument(parser)
    assert scenario_from_args(parser.parse_args(["--scenario", "default"])) == default_scenario()
    assert scenario_from_args(parser.parse_args([])) == default_scenario()


# ---------------------------------------------------------------------------------------------
# --scenario and the positional FILE
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("action", ["show", "check"])
def test_the_scenario_option_and_the_positional_file_are_the_same(tmp_path, capsys, action):
    path = write(tmp_path, set_value("", "name", '"mine"')(default_text()), "mine.toml")
    assert main(["scenario", action, "--scenario", str(path)]) == 0
    by_option = capsys.readouterr()
    assert main(["scenario", action, str(path)]) == 0
    assert capsys.readouterr() == by_option
    assert "mine" in by_option.out and by_option.err == ""


@pytest.mark.parametrize(
    ("argv", "problem"),
    [
        (["scenario", "check"], "a scenario is needed: FILE or --scenario FILE"),
        (["scenario", "show", "default", "--scenario", "helsinki"], "give the scenario once"),
    ],
)
def test_no_scenario_or_two_is_one_line(capsys, argv, problem):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and problem in captured.err


# ---------------------------------------------------------------------------------------------
# `scenario check` without compiled code, doing every check
# ---------------------------------------------------------------------------------------------


def test_check_imports_no_compiler_and_no_plotting(tmp_path):
    path = write(tmp_path, default_text(), "good.toml")
    code = (
        "import json, sys\nfrom suav_sitl.cli import main\n"
        f"status = main(['scenario', 'check', {str(path)!r}])\n"
        "heavy = ('numba', 'scipy', 'matplotlib', 'pandas', 'pvlib', 'pymavlink')\n"
        "print(json.dumps([status, sorted(m for m in heavy if m in sys.modules)]))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert json.loads(result.stdout.splitlines()[-1]) == [0, []]


def random_buildings(rng, count):
    from suav_sitl.scenario import Building

    exponents = [1.0, 1.5, 2.0, 3.0, 4.7, 16.0, 17.0, 20.0]
    return tuple(
        Building(
            f"b{i}",
            "superquadric",
            tuple(rng.uniform(0.0, 100.0, 3)),
            tuple(rng.uniform(5.0, 30.0, 3)),
            tuple(rng.choice(exponents, 3)),
            float(rng.choice([0.0, rng.uniform(-3.0, 3.0)])),
        )
        for i in range(count)
    )


@pytest.mark.parametrize("source", ["default", "helsinki", "random"])
def test_the_clearance_check_has_the_kernels_numbers(source):
    import numpy as np

    from suav_sitl.buildings import gamma
    from suav_sitl.scenario import embedded_scenario, gamma_without_compiling

    rng = np.random.default_rng(7)
    if source == "random":
        buildings = random_buildings(rng, 30)
        points = rng.uniform(-20.0, 120.0, (2000, 3))
    else:
        buildings = embedded_scenario(source).buildings
        centres = np.array([b.center for b in buildings])
        points = np.concatenate([centres + rng.normal(0.0, 5.0, centres.shape), centres])
    np.testing.assert_array_equal(
        gamma_without_compiling(points, buildings), gamma(points, buildings)
    )


@pytest.mark.parametrize("source", ["default", "helsinki", "night"])
def test_the_departure_sun_of_the_warning_is_the_flights(tmp_path, source):
    from suav_sitl import dynamics
    from suav_sitl.commands.scenario import scenario_warnings
    from suav_sitl.scenario import embedded_scenario, load_scenario
    from suav_sitl.sun import sun_position

    if source == "night":
        scenario = load_scenario(write(tmp_path, NIGHT(default_text()), "night.toml"))
    else:
        scenario = embedded_scenario(source)
    site = scenario.site
    sun = sun_position(site.departure, site.latitude_deg, site.longitude_deg, model=site.clock)
    flown, _ = dynamics.sun_and_sky(scenario, [0.0])
    assert float(sun.elevation) == float(flown.elevation[0])
    assert float(sun.azimuth) == float(flown.azimuth[0])
    assert bool(scenario_warnings(scenario)) == (float(flown.elevation[0]) <= 0.0)
