"""Where the quasi-periodic flight's torus cannot be fitted in the phase (a reference that
is no formula in t), the torus fit is the step not proved, saying why."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("flint")

from hovercraft_codegen.design import load_design  # noqa: E402
from hovercraft_codegen.verification.proof import graph  # noqa: E402
from hovercraft_codegen.verification.proof.result import Step  # noqa: E402
from hovercraft_codegen.verification.sampled import nominal_flight  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "design" / "examples"


def test_a_waypoint_lap_of_no_whole_ticks_is_not_a_formula_in_t():
    """The waypoint lap closed at 28.01 s is 1260.45 ticks at 45 Hz: quasi-periodic, and its
    reference (minimum-snap pieces) has no phase function: the torus fit is refused before
    any tick is needed (tick None), no cell checked."""
    design = load_design(EXAMPLES / "waypoints.toml").replace(
        reference={"times": [0.0, 6.0, 11.0, 17.0, 22.0, 28.01]})
    flight = nominal_flight(design)
    assert flight.period_ticks is None
    steps, cells = graph.torus_steps(design, None, flight, 28.01, bits=64)
    assert steps == [Step("torus fit", False, "the reference is not a formula in t")]
    assert cells == 0
