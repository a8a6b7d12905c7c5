"""The command line explains itself: defaults, scenario names, version, examples, progress."""

import argparse
import io

import pytest

from hovercraft_codegen import __version__
from hovercraft_codegen.cli import COMMANDS, build_parser, main
from hovercraft_codegen.cli.parser import subcommands
from hovercraft_codegen.reports.progress import Progress


def test_top_level_help_lists_every_command_with_examples(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    for command in COMMANDS:
        assert f"\n    {command} " in text  # in the command list
        assert f"hovercraft-codegen {command}" in text  # and in an example
    assert "examples:" in text


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_argument_shows_its_default(command):
    sub = subcommands(build_parser(COMMANDS))[command]
    text = sub.format_help()
    for action in sub._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        assert action.help, f"{command} {action.dest} has no help"
        help_line = sub._get_formatter()._get_help_string(action)
        assert "default" in help_line, f"{command} {action.dest}: {help_line}"
    if command != "init":  # init writes a design file: it reads none
        assert "(default: design/hovercraft.toml)" in text


def test_scenario_help_lists_the_names():
    text = subcommands(build_parser(COMMANDS))["simulate"].format_help()
    flat = " ".join(text.split())
    assert "nominal, experiment, constant, random, offset, mismatch" in flat


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip() == f"hovercraft-codegen {__version__}"


@pytest.mark.parametrize("budget", ["1", "3", "-5", "two"])  # the minimum is 4
def test_budget_below_the_minimum_is_refused_at_parse_time(budget, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["tune", "--budget", budget])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "--budget" in err and ("≥ 4" in err or "whole number" in err)


def test_progress_off_a_terminal_is_quiet_unless_asked():
    """compare, tune and pil draw a bar on a terminal only; CI's stderr gets nothing."""
    stream = io.StringIO()
    with Progress("tune", 200, "candidates", stream=stream) as progress:
        for _ in range(200):
            progress.update(1, "a chunk")
    assert stream.getvalue() == ""
    stream = io.StringIO()
    with Progress("tune", 200, "candidates", stream=stream, terminal=True) as progress:
        progress.update(100)
    assert "tune:   0%|" in stream.getvalue()  # tqdm's bar, drawn on the terminal
    stream = io.StringIO()
    with Progress("tune", 200, "candidates", stream=stream, plain=True, terminal=True) as progress:
        progress.update(200)
    assert "tune: 20/200" not in stream.getvalue()  # plain lines are for a log, not a terminal


def test_progress_asked_for_off_a_terminal_prints_coarse_lines():
    stream = io.StringIO()
    with Progress("compare", 15, "flights", stream=stream, steps=15, plain=True) as progress:
        for k in range(15):
            progress.update(1, f"row {k}")
    lines = stream.getvalue().splitlines()
    assert len(lines) == 16 and lines[0] == "compare: 0/15 flights"
    assert lines[-1].startswith("compare: 15/15 flights") and lines[-1].endswith("(row 14)")
    stream = io.StringIO()
    with Progress("tune", 200, "candidates", stream=stream, plain=True) as progress:
        for _ in range(200):
            progress.update(1)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 11 and lines[1].startswith("tune: 20/200 candidates")


def test_simulate_reports_progress_when_asked(tmp_path, capsys):
    assert main(["simulate", "--duration", "2", "--progress", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "simulate nominal: 90/90 ticks" in err


def test_usage_errors_have_the_tools_own_prefix(capsys):
    """argparse's refusals read like every other: `hovercraft-codegen: COMMAND: what`."""
    import pytest

    from hovercraft_codegen.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["verify", "--flights", "some"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.count("\n") == 1
    assert err.startswith("hovercraft-codegen: verify: argument --flights: invalid choice")
    with pytest.raises(SystemExit):
        main(["nope"])
    assert capsys.readouterr().err.startswith("hovercraft-codegen: argument COMMAND")


def test_building_the_parser_reads_no_file(monkeypatch, capsys):
    """--version and a usage error answer without touching the design file; the help that
    names the default design's scenarios reads it then."""
    import hovercraft_codegen.cli.parser as parser_module

    def no_file():
        raise AssertionError("the design file was read")

    monkeypatch.setattr(parser_module, "default_design", no_file)
    build_parser(COMMANDS)
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    with pytest.raises(SystemExit) as exit_:
        main(["simulate", "--runs", "0"])
    assert exit_.value.code == 2 and "--runs" in capsys.readouterr().err
