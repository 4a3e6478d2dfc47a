"""The ``suav-sitl`` command line: every command is registered by the module it names, every
``--help`` shows its defaults, the parser refuses what is not a choice in one line, the old
spellings still work, and building the parser imports nothing heavy."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from suav_sitl import optim
from suav_sitl.cli import COMMANDS, build_parser, main, with_default_action
from suav_sitl.commands import common
from suav_sitl.cost import OBJECTIVES

#: Modules that take a large part of a second to import; the parser needs none of them.
HEAVY = ("numpy", "numba", "scipy", "matplotlib", "pandas", "pvlib", "pymavlink", "tqdm")


def registered(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    (subparsers,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(subparsers.choices)


def every_parser(parser: argparse.ArgumentParser, name: str = "suav-sitl"):
    """(name, parser) of the parser and of every sub-command under it, depth first."""
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for word, child in action.choices.items():
                yield from every_parser(child, f"{name} {word}")


ALL_PARSERS = list(every_parser(build_parser([])))


def option_help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    """The help text of one option, as ``--help`` prints it (defaults expanded)."""
    return parser._get_formatter()._expand_help(action)


def shown_options(parser: argparse.ArgumentParser):
    for action in parser._actions:
        if action.help is argparse.SUPPRESS or isinstance(action, argparse._SubParsersAction):
            continue
        yield action


def test_all_commands_registered_when_none_is_named():
    assert set(registered(build_parser([]))) == set(COMMANDS)


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_named_command_loads_its_own_module(command):
    assert set(registered(build_parser([command, "--help"]))) == {command}


def test_the_written_out_choices_match_the_library():
    from suav_sitl.front import FRONT_METHODS
    from suav_sitl.record.replay_checks import CHECKS
    from suav_sitl.sitl import mission
    from suav_sitl.wind import TURBULENCE_LEVELS

    assert tuple(optim.METHODS) == common.METHOD_NAMES
    assert tuple(optim.VARIANTS) == common.METHOD_READINGS
    assert OBJECTIVES == common.OBJECTIVE_NAMES
    assert TURBULENCE_LEVELS == common.TURBULENCE_NAMES
    assert FRONT_METHODS == common.FRONT_METHOD_NAMES
    assert mission.FORMATS == common.MISSION_FORMATS
    assert mission.ENDS == common.MISSION_ENDS
    assert mission.DEFAULT_TOLERANCE == common.MISSION_TOLERANCE
    assert tuple(CHECKS) == common.CHECK_NAMES


@pytest.mark.parametrize(("name", "parser"), ALL_PARSERS, ids=[n for n, _ in ALL_PARSERS])
def test_every_default_is_shown_in_the_help(name, parser):
    for action in shown_options(parser):
        text = option_help(parser, action)
        label = f"{name} {'/'.join(action.option_strings) or action.dest}"
        assert text.strip(), f"{label} has no help"
        assert "None" not in text, f"{label}: {text!r}"
        if action.default is None or action.nargs == 0 or action.default is argparse.SUPPRESS:
            continue
        assert f"(default: {action.default})" in text, f"{label}: {text!r}"


def test_an_option_without_a_default_says_what_happens_instead():
    parser = registered(build_parser(["plan"]))["plan"]
    (method,) = (a for a in parser._actions if "--method" in a.option_strings)
    assert "(default: the scenario's [planner] method" in option_help(parser, method)


def test_plan_and_plan_and_fly_describe_the_method_alike():
    texts = set()
    for command in ("plan", "plan-and-fly"):
        parser = registered(build_parser([command]))[command]
        (method,) = (a for a in parser._actions if "--method" in a.option_strings)
        texts.add(option_help(parser, method))
    assert len(texts) == 1


# (command line before the option, option, a bad value, a choice the error must name)
BAD_CHOICES = [
    (["plan"], "--objective", "fastest", "balanced"),
    (["plan"], "--method", "sgd", "iwoa"),
    (["plan"], "--method", "iwoa:best", "iwoa:elite"),
    (["plan"], "--turbulence", "gale", "moderate"),
    (["plan"], "--export", "kml", "waypoints"),
    (["plan-and-fly"], "--guidance", "autopilot", "open-loop"),
    (["plan-and-fly"], "--objective", "cheap", "energy"),
    (["plan-and-fly"], "--method", "adam", "gwo"),
    (["plan-and-fly"], "--speed", "fast", "lockstep"),
    (["sitl"], "--turbulence", "storm", "severe"),
    (["export", "p.json"], "--format", "kml", "waypoints"),
    (["export", "p.json"], "--end", "crash", "loiter"),
    (["compare", "frameworks"], "--method", "sgd", "iwoa"),
    (["compare", "solvers"], "--methods", "iwoa,sgd", "pso"),
    (["compare", "solvers"], "--objective", "fastest", "balanced"),
    (["compare", "front"], "--method", "spea2", "nsga2"),
    (["city", "import", "f.osm", "--start", "1,2", "--goal", "1,3"], "--format", "shp", "osm"),
    (["log", "check", "f.mcap"], "--only", "vibes", "replay"),
    (["scenario", "show"], "--turbulence", "gale", "light"),
]


@pytest.mark.parametrize(
    ("before", "option", "value", "named"),
    BAD_CHOICES,
    ids=[f"{b[0]} {o}" for b, o, *_ in BAD_CHOICES],
)
def test_a_closed_choice_refuses_a_bad_value_in_one_line(before, option, value, named, capsys):
    assert main([*before, option, value]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1, captured.err
    assert captured.err.startswith("suav-sitl: error: argument ")
    refused = value.split(",")[-1]  # a list names its bad item
    assert option in captured.err and repr(refused) in captured.err and named in captured.err


@pytest.mark.parametrize(
    ("argv", "dest", "value"),
    [
        (["plan", "--method", "iwoa:elite"], "method", "iwoa:elite"),
        (["plan", "--method", "gsa:paper", "--objective", "time"], "objective", "time"),
        (["compare", "solvers", "--methods", "iwoa, gsa:paper"], "methods", "iwoa, gsa:paper"),
        (["compare", "front", "--method", "nsga2,mowoa"], "method", "nsga2,mowoa"),
        (["compare", "front", "--method", "NSGA2"], "method", "NSGA2"),
        (["plan-and-fly", "--speed", "20"], "speed", "20"),
        (["plan", "--turbulence", "light"], "wind_turbulence", "light"),
    ],
)
def test_a_good_value_passes_as_given(argv, dest, value):
    assert getattr(build_parser(argv).parse_args(argv), dest) == value


@pytest.mark.parametrize(
    ("argv", "path"),
    [
        (["export", "p.json", "--output", "m.plan"], "m.plan"),
        (["export", "p.json", "--out", "m.plan"], "m.plan"),
        (["export", "p.json", "-o", "m.plan"], "m.plan"),
        (
            ["city", "import", "f.osm", "--start", "1,2", "--goal", "1,3", "--output", "c.toml"],
            "c.toml",
        ),
        (["city", "import", "f.osm", "--start", "1,2", "--goal", "1,3", "-o", "c.toml"], "c.toml"),
        (["view", "f.mcap", "--save", "v.rrd"], "v.rrd"),
        (["view", "f.mcap", "-o", "v.rrd"], "v.rrd"),
        (["log", "export", "f.mcap", "--tlog", "f.tlog"], "f.tlog"),
        (["log", "export", "f.mcap", "-o", "f.tlog"], "f.tlog"),
        (["plan", "-o", "out/x"], "out/x"),
        (["plan", "--out", "out/x"], "out/x"),
        (["compare", "front", "-o", "out/f"], "out/f"),
        (["sweep", "s.toml", "--out", "out/s"], "out/s"),
        (["sweep", "run", "s.toml", "-o", "out/s"], "out/s"),
    ],
)
def test_outputs_are_o_and_out_and_the_old_spellings_still_work(argv, path):
    argv = with_default_action(argv)
    assert build_parser(argv).parse_args(argv).out == path


@pytest.mark.parametrize(("name", "parser"), ALL_PARSERS, ids=[n for n, _ in ALL_PARSERS])
def test_old_spellings_are_hidden_from_the_help(name, parser):
    text = parser.format_help()
    for old in ("--output", "--save"):
        assert old not in text


def test_the_mavlink_out_is_documented_as_such():
    for command in ("sitl", "plan-and-fly"):
        parser = registered(build_parser([command]))[command]
        (out,) = (a for a in parser._actions if "--out" in a.option_strings)
        assert out.option_strings == ["--out"]  # no -o: that is a file everywhere else
        assert "MAVLink out" in option_help(parser, out)
        assert parser.parse_args(["--out", "udp:127.0.0.1:14551"]).out == ["udp:127.0.0.1:14551"]


def test_sweep_with_no_action_runs_the_spec():
    assert with_default_action(["sweep", "s.toml", "-o", "d"]) == [
        "sweep",
        "run",
        "s.toml",
        "-o",
        "d",
    ]
    for argv in (
        ["sweep", "report", "d"],
        ["sweep", "run", "s.toml"],
        ["sweep", "--help"],
        ["plan"],
    ):
        assert with_default_action(argv) == argv


def test_sweep_report_is_a_subcommand_of_its_own(tmp_path, capsys):
    sweep = registered(build_parser(["sweep"]))["sweep"]
    actions = registered(sweep)
    assert set(actions) == {"run", "report"}
    report_options = {s for a in actions["report"]._actions for s in a.option_strings}
    assert "--no-plots" in report_options and "--workers" not in report_options
    assert main(["sweep", "report", str(tmp_path), "--workers", "2"]) == 2
    assert "unrecognized arguments: --workers 2" in capsys.readouterr().err
    assert main(["sweep", "run", "s.toml", "--no-plots"]) == 2
    assert "unrecognized arguments: --no-plots" in capsys.readouterr().err


def test_sweep_report_reports_a_finished_sweep(tmp_path, capsys):
    from fuzz_cases import make_sweep

    folder = make_sweep(tmp_path / "cells")
    capsys.readouterr()
    assert main(["sweep", "report", str(folder), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "cells" in out and "2" in out
    assert not (folder / "report").exists()


def test_unknown_command_is_a_usage_error(capsys):
    assert main(["fly-me-to-the-moon"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "invalid choice: 'fly-me-to-the-moon'" in err


def test_every_user_error_is_one_line_and_its_exit_code(monkeypatch, capsys):
    from suav_sitl.commands import scenario as scenario_command
    from suav_sitl.errors import InfeasiblePlanError, UserError
    from suav_sitl.scenario import ScenarioError
    from suav_sitl.sweep.spec import SpecError

    for error, code in [
        (ScenarioError("s.toml: sky.tau_b: must be positive"), 2),
        (SpecError("spec.toml: seeds: bad"), 2),
        (InfeasiblePlanError("no feasible path"), 1),
    ]:
        assert isinstance(error, UserError) and isinstance(error, ValueError)

        def fail(args, error=error):
            raise error

        monkeypatch.setattr(scenario_command, "_show", fail)
        assert main(["scenario", "show"]) == code
        assert capsys.readouterr().err == f"suav-sitl: error: {error}\n"


def test_version_prints_the_version(capsys):
    from suav_sitl import __version__

    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out == f"suav-sitl {__version__}\n"


def imported_after(code: str) -> list[str]:
    """The heavy modules a fresh interpreter has imported after running ``code``."""
    probe = (
        f"{code}\nimport json, sys\n"
        f"print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True
    )
    return json.loads(result.stdout.splitlines()[-1])


def test_building_the_parser_imports_nothing_heavy():
    assert imported_after("from suav_sitl.cli import build_parser; build_parser([])") == []


@pytest.mark.parametrize("argv", [["--help"], ["plan", "--help"], ["plan-and-fly", "--help"]])
def test_help_imports_nothing_heavy(argv):
    code = (
        "import contextlib, io\nfrom suav_sitl.cli import main\n"
        f"with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):\n"
        f"    main({argv!r})"
    )
    assert imported_after(code) == []


def test_the_program_exits_with_the_commands_status_and_skips_the_last_collections(
    monkeypatch,
):
    """``suav-sitl`` (the console script, and ``python -m suav_sitl``) runs ``cli.entry``:
    main's exit status, after ``gc.freeze`` (the interpreter's last collections over the
    loaded libraries took 0.2-0.7 s after each command)."""
    import tomllib

    from suav_sitl import cli

    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    assert pyproject["project"]["scripts"]["suav-sitl"] == "suav_sitl.cli:entry"
    frozen = []
    monkeypatch.setattr(cli, "main", lambda: 3)
    monkeypatch.setattr(cli.gc, "freeze", lambda: frozen.append(True))
    with pytest.raises(SystemExit) as ended:
        cli.entry()
    assert ended.value.code == 3 and frozen == [True]
