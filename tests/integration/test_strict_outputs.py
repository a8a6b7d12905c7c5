"""Strict JSON outputs and numerical warnings as findings, never leaks."""

from __future__ import annotations

import warnings

import numpy as np

from hovercraft_codegen import cli
from hovercraft_codegen.cli import main
from hovercraft_codegen.outputs import strict_json
from tests.running import run, strict_loads


def test_strict_json_replaces_non_finite_numbers_and_flags_them():
    text = strict_json({"a": float("inf"), "b": [1.0, float("nan")], "c": {"d": np.float64("-inf")},
                        "e": 2.5})
    data = strict_loads(text)
    assert data == {"a": None, "b": [1.0, None], "c": {"d": None}, "e": 2.5,
                    "non_finite": ["a", "b[1]", "c.d"]}


def test_summary_json_is_strict_and_says_when_a_flight_is_not_finite(tmp_path, monkeypatch):
    from hovercraft_codegen.simulation import sim

    original = sim.summarise

    def with_an_infinite_peak(*args, **kwargs):
        commands = args[4]
        commands[0, 0, 0] = np.inf  # as an unlimited command once gave
        return original(*args, **kwargs)

    monkeypatch.setattr(sim, "summarise", with_an_infinite_peak)
    assert main(["simulate", "--duration", "2", "--out", str(tmp_path / "sim")]) == 1
    summary = strict_loads((tmp_path / "sim" / "summary.json").read_text())
    assert summary["finite"] is False and summary["peak_thrust"] is None
    assert summary["non_finite"] == ["peak_thrust"]


def test_verify_json_is_strict(capsys):
    code, out, _ = run(capsys, "verify", "--json")
    data = strict_loads(out)
    assert code == 1 and data["warnings"] == [] and "non_finite" in data


def test_numpy_warnings_are_findings_not_leaks(capsys, monkeypatch, recwarn):
    from hovercraft_codegen.verification import report

    original = report.certify

    def noisy(*args, **kwargs):
        np.float64(1e308) * 10  # an overflow inside the computation
        return original(*args, **kwargs)

    monkeypatch.setattr(report, "certify", noisy)
    code, out, err = run(capsys, "verify", "--json")
    data = strict_loads(out)
    assert code == 1 and any("overflow" in w for w in data["warnings"])
    numerics = next(c for c in data["checks"] if c["name"] == "numerics")
    assert numerics["passed"] is False
    assert "RuntimeWarning" not in err and len(recwarn) == 0


def test_warnings_outside_a_report_are_one_line_each(capsys, monkeypatch):
    def warns(args):
        for _ in range(3):
            warnings.warn("something odd", RuntimeWarning, stacklevel=1)
        return 0

    monkeypatch.setitem(cli.COMMANDS, "verify", warns)
    code, _, err = run(capsys, "verify")
    assert code == 0 and err == "hovercraft-codegen: warning: RuntimeWarning: something odd (3 times)\n"
