"""An analysed flight's saturation count and its lost outputs, at their limits (literals)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hovercraft_codegen.verification.analysed_flight import AnalysedFlight, check_outputs


def _flight(limits=(-1.0, 2.0, 0.5)) -> AnalysedFlight:
    return AnalysedFlight("sampled", 1, np.zeros(1), 0.1, lambda t: t, np.zeros(3), 0.0, limits)


def test_a_command_at_its_limit_is_not_clipped_and_one_beyond_is():
    eps = 1e-9
    thrust = np.array([-1.0, 2.0, 0.0, 0.0, -1.0 - eps, 2.0 + eps, 0.0, 0.0])
    torque = np.array([0.0, 0.0, 0.5, -0.5, 0.0, 0.0, 0.5 + eps, -0.5 - eps])
    out = np.vstack([np.zeros(8), thrust, torque])
    flight = _flight()
    assert flight.saturated(out[:, :4]) == 0.0
    assert flight.saturated(out[:, 4:]) == 1.0
    assert flight.saturated(out) == 0.5
    assert flight.saturated(np.zeros((3, 0))) == 0.0
    assert _flight((-math.inf, math.inf, math.inf)).saturated(out) == 0.0


def test_outputs_are_lost_beyond_the_bound_or_not_finite():
    out = np.vstack([[0.1, 1.0], [0.0, 0.0], [0.0, 0.0]])
    assert check_outputs(out, 3.0, 1.0) is None
    assert check_outputs(out, 3.0, 1.0 - 1e-9) == "‖z1‖ reaches 1 m by t = 3 s (bound 1 m)"
    for bad in (math.nan, math.inf):
        broken = out.copy()
        broken[2, 0] = bad
        assert check_outputs(broken, 2.5, 10.0) == "non-finite values by t = 2.5 s"


def test_a_flight_keeps_its_time_and_size():
    flight = _flight()
    assert flight.size == 3 and flight.t == pytest.approx(0.0)
