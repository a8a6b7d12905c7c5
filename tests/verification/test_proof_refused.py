"""Where the proof of the steady flight stops before its first enclosure, it says which step
and why: a nominal scenario with a measurement delay (the prover flies none), and a
quasi-periodic flight whose reference is no formula in t (no phase to fit its torus in)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

pytest.importorskip("flint")

from hovercraft_codegen.design import load_design, parse_design  # noqa: E402
from hovercraft_codegen.verification import proof  # noqa: E402
from hovercraft_codegen.verification.proof.result import Step  # noqa: E402
from hovercraft_codegen.verification.sampled import nominal_flight  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "design" / "examples"


def test_a_delayed_nominal_scenario_is_not_proved_at_the_steady_flight():
    """The hover of point.toml with one tick of measurement delay in its nominal scenario:
    its loop state carries the delayed measurement (19, not 15), which the prover does not
    fly; it stops at the steady flight, no cell checked."""
    data = tomllib.loads((EXAMPLES / "point.toml").read_text())
    data["scenario"]["nominal"]["delay"] = 1
    result = proof.prove(parse_design(data, "point.toml, delayed"))
    assert result.flight == "fixed point" and result.cells == 0
    assert result.steps == (Step("steady flight", False, "the prover flies no measurement delay "
                                 "(the nominal scenario has one)"),)
    assert result.verdict == ("not proved: steady flight: the prover flies no measurement delay "
                              "(the nominal scenario has one)")


def test_a_waypoint_lap_of_no_whole_ticks_is_not_a_formula_in_t():
    """The waypoint lap closed at 28.01 s is 1260.45 ticks at 45 Hz: quasi-periodic, and its
    reference (minimum-snap pieces) is no formula in t, so it has no phase: the proof stops
    at the torus fit, saying so, no cell checked."""
    design = load_design(EXAMPLES / "waypoints.toml").replace(
        reference={"times": [0.0, 6.0, 11.0, 17.0, 22.0, 28.01]})
    assert nominal_flight(design).period_ticks is None
    result = proof.prove(design)
    (fit,) = result.steps
    assert result.flight == "quasi-periodic" and result.cells == 0
    assert fit.name == "torus fit" and fit.proved is False
    assert fit.statement.startswith("the reference is not a formula")
    assert result.verdict == f"not proved: torus fit: {fit.statement}"
