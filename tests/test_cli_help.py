"""The command line's conventions: ``--help`` is light and shows defaults, one progress
option and one format option spelled the same everywhere, and the parser's light copies of
library constants agree with the library."""

from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys
from typing import get_args

import pytest

from missionsim.cli import options
from missionsim.cli import reproduce as cli_reproduce
from missionsim.cli import study as cli_study
from missionsim.cli import sweep as cli_sweep

cli_main = importlib.import_module("missionsim.cli.main")  # the package exports main()
HEAVY = ("numpy", "pandas", "simpy", "scipy", "pydantic", "pyarrow", "yaml", "matplotlib",
         "tqdm")


def _commands(parser=None, prefix=()):
    """Every (command path, parser) of the CLI, the top level included."""
    parser = parser or cli_main.build_parser()
    yield prefix, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _commands(sub, (*prefix, name))


COMMANDS = [" ".join(path) for path, _ in _commands()]


def test_help_of_every_command_imports_nothing_heavy():
    script = (
        "import io, json, sys, contextlib\n"
        "from missionsim.cli.main import main\n"
        f"for cmd in {COMMANDS!r}:\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        try:\n"
        "            main(cmd.split() + ['--help'])\n"
        "        except SystemExit:\n"
        "            pass\n"
        f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          check=True)
    assert json.loads(done.stdout) == []
    assert len(COMMANDS) >= 15  # every subcommand was asked for its help


def _options(parser):
    return [a for a in parser._actions if a.option_strings and not isinstance(
        a, argparse._HelpAction | argparse._VersionAction | argparse._SubParsersAction)]


@pytest.mark.parametrize("command", COMMANDS)
def test_help_shows_every_default(command):
    parser = dict((" ".join(p), q) for p, q in _commands())[command]
    text = parser.format_help()
    for action in _options(parser):
        if action.required or action.default in (None, False, []) or action.nargs == 0:
            continue
        helped = options.HelpFormatter("x")._get_help_string(action)
        assert "default" in helped, (command, action.option_strings)
    assert "%(default)" not in text


def test_one_progress_option_on_every_long_command():
    with_progress = {" ".join(p) for p, q in _commands()
                     if any("--progress" in a.option_strings for a in q._actions)}
    # every command that can take more than a few seconds: a run (a mission simulates up
    # to hours), a figure of a long log, one DPIP solve of thousands of nodes, and the rest
    assert with_progress == {"run", "plot", "plan", "plot-manoeuvre", "sweep", "timing-map",
                             "study latency", "study channel", "study dose",
                             "reproduce robustness", "reproduce planning",
                             "reproduce chapter8"}
    for path, parser in _commands():
        flags = {s for a in parser._actions for s in a.option_strings}
        assert not {"--no-progress", "--quiet"} & flags or " ".join(path) in with_progress
        if " ".join(path) in with_progress:
            args = parser.parse_args(_required(parser))
            assert args.progress is None  # auto: a bar when stderr is a terminal
            assert parser.parse_args([*_required(parser), "--quiet"]).progress is False
            assert parser.parse_args([*_required(parser), "--no-progress"]).progress is False
            assert parser.parse_args([*_required(parser), "--progress"]).progress is True


def _required(parser):
    out = []
    for a in parser._actions:
        if a.required and a.option_strings:
            out += [a.option_strings[0], "0,0,1,1,0" if a.dest == "final" else "x"]
        elif not a.option_strings and not isinstance(a, argparse._SubParsersAction):
            out += ["x"] * (1 if a.nargs in (None, 1) else 1)
    return out


def test_one_format_option_on_every_command_writing_tables():
    with_format = {" ".join(p) for p, q in _commands()
                   if any("--format" in a.option_strings for a in q._actions)}
    assert with_format == {"run", "sweep", "study latency", "study channel", "study dose",
                           "reproduce robustness", "reproduce planning", "reproduce chapter8",
                           "timing-map", "plan"}  # plan: --format text|json, what it prints
    plan = dict((" ".join(p), q) for p, q in _commands())["plan"]
    assert plan.parse_args(["--final", "0,0,1,1,0"]).format == "text"
    assert plan.parse_args(["--final", "0,0,1,1,0", "--json"]).format == "json"
    assert plan.parse_args(["--final", "0,0,1,1,0", "--format", "json"]).format == "json"
    assert options.formats(argparse.Namespace(format="CSV, parquet,csv")) == ("csv", "parquet")
    for bad in ("", "xlsx", "csv,json"):
        with pytest.raises(options.UsageError, match="--format"):
            options.formats(argparse.Namespace(format=bad))


def test_a_bad_format_is_exit_2_with_a_message(capsys):
    assert cli_main.main(["run", "scenarios/thesis/corner.yaml", "--out", "unused",
                          "--format", "xlsx"]) == 2
    assert "missionsim run: --format 'xlsx'" in capsys.readouterr().err


def test_the_parsers_light_copies_equal_the_library():
    from missionsim import bundled
    from missionsim.batch.executors import EXECUTORS
    from missionsim.reproduce import chapter8, planning_tables, robustness
    from missionsim.scenario import ErrorSpec
    from missionsim.studies import latency

    assert cli_sweep.EXECUTORS == EXECUTORS
    assert set(cli_reproduce.METHODS) == set(robustness.METHODS)
    assert set(cli_reproduce.READINGS) == set(robustness.READINGS)
    assert cli_reproduce.GEOMETRY == robustness.Reading.geometry
    assert cli_reproduce.TEAM_SIZE == robustness.TEAM_SIZE
    assert cli_reproduce.POSITION_MODEL == robustness.POSITION_MODEL
    assert cli_reproduce.POSITION_AXES == robustness.POSITION_AXES
    fields = ErrorSpec.model_fields
    assert cli_reproduce.POSITION_MODELS == get_args(fields["position_model"].annotation)
    assert cli_reproduce.AXES == get_args(fields["position_axes"].annotation)
    assert cli_reproduce.TABLES == planning_tables.TABLES
    assert bundled.path(cli_reproduce.CHAPTER8_SCENARIO) == chapter8.SCENARIO
    assert cli_reproduce.CHAPTER8_RUNS == chapter8.RUNS
    assert bundled.path(cli_study.LATENCY_SCENARIO) == latency.BASE
    assert options.TABLE_FORMATS == ("parquet", "csv")


@pytest.mark.parametrize("scenario,unit", [("thesis/pool_light_round_robin", "s"),
                                           ("thesis/corner", "update")])
def test_run_draws_progress_on_stderr_and_the_log_stays_the_same(tmp_path, capsys, scenario,
                                                                  unit):
    import pandas as pd

    tables = {}
    for flag in ("--progress", "--quiet"):
        out = tmp_path / flag.strip("-")
        assert cli_main.main(["run", scenario, "--out", str(out), "--set",
                              "stop.max_time_s=120", flag]) == 0
        err = capsys.readouterr().err
        total = 120 if unit == "s" else 500  # simulated seconds, or the update limit
        assert (f"/{total} {unit}" in err) == (flag == "--progress"), err
        tables[flag] = pd.read_parquet(out / "events.parquet")
    pd.testing.assert_frame_equal(tables["--progress"], tables["--quiet"])


def test_work_with_nothing_to_count_shows_elapsed_time(capsys):
    import time

    with options.working("solving", True, interval_s=0.05):
        time.sleep(0.2)
    assert "solving: 00:00" in capsys.readouterr().err
    with options.working("solving", False):
        pass
    assert capsys.readouterr().err == ""
