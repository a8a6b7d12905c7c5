"""The exit-code contract (0 holds, 1 a verdict, 2 unusable input, 3 internal) and each
breakage of the command line as one line naming the value."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from hovercraft_codegen import cli
from hovercraft_codegen.design import DesignError
from hovercraft_codegen.errors import BuildError, OutputError, VerdictError
from tests.running import design_with, leftovers, one_line, run


def test_an_unexpected_exception_exits_3_with_one_line(capsys, monkeypatch):
    def crash(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setitem(cli.COMMANDS, "verify", crash)
    code, out, err = run(capsys, "verify")
    line = one_line(err)
    assert code == 3 and "internal error" in line and "ZeroDivisionError" in line
    assert "report" in line and "--debug" in line


def test_debug_shows_the_traceback(capsys, monkeypatch):
    def crash(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setitem(cli.COMMANDS, "verify", crash)
    for argv in (["--debug", "verify"], ["verify", "--debug"]):
        code, _, err = run(capsys, *argv)
        assert code == 3 and "Traceback" in err and "ZeroDivisionError" in err


@pytest.mark.parametrize("error, code", [
    (DesignError("k1 = 0: must be positive"), 2),
    (BuildError("gcc failed: hovercraft.c:1: error: x\nmore diagnostics"), 2),
    (OutputError("/x: is a file", path=Path("/x")), 2),
    (VerdictError("no candidate is eligible"), 1),
    (KeyboardInterrupt(), 130),
])
def test_each_kind_of_error_has_its_code(capsys, monkeypatch, error, code):
    def fail(args):
        raise error

    monkeypatch.setitem(cli.COMMANDS, "verify", fail)
    got, _, err = run(capsys, "verify")
    assert got == code
    one_line(err)


def test_the_cli_adds_the_flag_to_a_library_message(capsys):
    code, _, err = run(capsys, "verify", "--eps", "-1")
    assert code == 2 and one_line(err) == ("hovercraft-codegen: --eps -1.0: must be a finite "
                                           "number in [1e-09, 1e+09]")


BREAKAGES = {
    # id: (command and arguments, (a line of the design file, its replacement), expected)
    "verify k1 = 1e308 (LinAlgError)":
        (["verify"], ("k1 = 2.0", "k1 = 1e308"), r"\[controller\] k1 = 1e\+308"),
    "verify sigma_v = 1e308 (OverflowError)":
        (["verify"], ("sigma_v = 30.0", "sigma_v = 1e308"), r"\[observer\] sigma_v = 1e\+308"),
    "verify zeta_omega = 5e-324 (LinAlgError)":
        (["verify"], ("zeta_omega = 0.002", "zeta_omega = 5e-324"),
         r"\[observer\] zeta_omega = 5e-324"),
    "verify k1 = 10**400 (int too large)":
        (["verify"], ("k1 = 2.0", "k1 = 1" + "0" * 400), r"\[controller\] k1 = 1000"),
    "simulate dy = 12345678901234567890 (singular matrix)":
        (["simulate", "--duration", "1"], ("dy = 1.2", "dy = 12345678901234567890"),
         r"\[reference\] dy"),
    "generate rate_hz = 1e9 (System not reachable)":
        (["generate"], ("rate_hz = 45.0", "rate_hz = 1e9"),
         r"\[loop\] rate_hz = 1000000000.0: must be .*\[0.1, 2000\] Hz"),
    "generate rate_hz = 1e6 (advice: raise the rate)":
        (["generate"], ("rate_hz = 45.0", "rate_hz = 1e6"), r"\[loop\] rate_hz = 1000000.0"),
    "simulate substeps = 2000 (minutes, no feedback)":
        (["simulate"], ("substeps = 8", "substeps = 2000"),
         r"\[simulation\] substeps = 2000: must be a whole number in \[1, 64\]"),
    "simulate delay = 100000 (accepted)":
        (["simulate"], ("delay = 1", "delay = 100000"), r"\[scenario.experiment\] delay = 100000"),
    "simulate a scenario name that is a path":
        (["simulate"], ("[scenario.offset]", '[scenario."../../x"]'), r"scenario name '\.\./\.\./x'"),
    "a huge string is cut in the message":
        (["verify"], ('kind = "ellipse"', 'kind = "' + "x" * 100000 + '"'),
         r"kind = 'xxx+…: must be one of"),
    "simulate --seed -1 (ValueError)":
        (["simulate", "--seed", "-1"], None, r"--seed -1: must be a whole number"),
    "tune --seed -1 (ValueError)":
        (["tune", "--seed", "-1", "--workers", "0"], None, r"--seed -1: must be"),
    "tune --workers -1 (ZeroDivisionError)":
        (["tune", "--workers", "-1"], None, r"--workers -1: must be"),
    "tune --budget 10**9":
        (["tune", "--budget", "1000000000", "--workers", "0"], None,
         r"--budget 1000000000: must be a whole number in \[4, 10000\]"),
    "simulate --duration 0.001 (IndexError)":
        (["simulate", "--duration", "0.001"], None, r"--duration 0.001: is 0 control period\(s\) at 45 Hz"),
    "compare --duration 0.001 (AttributeError)":
        (["compare", "--duration", "0.001"], None, r"--duration 0.001: is 0 control period"),
    "compare --duration 1e9 (hours of DOP853)":
        (["compare", "--duration", "1e9"], None,
         r"--duration 1000000000.0: must be a finite number in \(0, 3600\] s"),
    "simulate --runs 10**5 --duration 1e5 (memory)":
        (["simulate", "--runs", "100000", "--duration", "100000"], None, r"GiB of time series \(limit"),
    "simulate --runs 0":
        (["simulate", "--runs", "0"], None, r"argument --runs: must be a whole number ≥ 1, found 0"),
    "simulate --runs 10**6":
        (["simulate", "--runs", "1000000"], None, r"--runs 1000000: must be a whole number in \[1, 100000\]"),
    "simulate --duration nan":
        (["simulate", "--duration", "nan"], None, r"argument --duration: must be a finite number > 0"),
    "simulate --scenario unknown":
        (["simulate", "--scenario", "windy"], None, r"--scenario 'windy': no such scenario"),
    "tune --fix unknown":
        (["tune", "--fix", "k9", "--workers", "0"], None, r"--fix 'k9': not a searched gain"),
}


@pytest.mark.parametrize("case", BREAKAGES.values(), ids=BREAKAGES.keys())
def test_breakages_of_main_exit_2_with_one_line(design_path, tmp_path, capsys, monkeypatch, case):
    argv, edit, expected = case
    monkeypatch.chdir(tmp_path)  # every default output lands here, and none should appear
    design = design_with(design_path, tmp_path, *edit) if edit else str(design_path)
    out = tmp_path / ("out.toml" if argv[0] in ("tune", "compare") else "out")
    code, stdout, err = run(capsys, argv[0], design, *argv[1:],
                            *(["--out", out] if argv[0] != "verify" else []))
    assert code == 2, err
    assert re.search(expected, one_line(err)), err
    assert len(one_line(err)) < 400
    assert not out.exists() and leftovers(tmp_path) == []


def test_make_verify_fails_for_unusable_input(root, design_path, tmp_path):
    """`make verify` accepts exit 1 (a finding) only: a crash or exit 2 fails make."""
    bad = design_with(design_path, tmp_path, "k1 = 2.0", "k1 = 1e308")
    result = subprocess.run(["make", "-s", "-o", ".venv/.installed-stamp", "verify", f"DESIGN={bad}"],
                            cwd=root, capture_output=True, text=True, timeout=300)
    assert result.returncode != 0
    assert "Traceback" not in result.stderr and "[controller] k1 = 1e+308" in result.stderr
