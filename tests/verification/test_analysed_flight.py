"""An analysed flight's saturation count and its lost outputs, at their limits, and the turn
about the reference's point that tells a hover's neutral directions (literals)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hovercraft_codegen.verification.analysed_flight import (
    AnalysedFlight,
    _rotation,
    _spans,
    check_outputs,
)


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


def test_the_turn_about_the_point_moves_positions_about_it_vectors_and_headings():
    """d/dθ of the loop's state (core, then one delayed measurement) turned by θ about
    c = (1, 0.5): a position q goes to (−(q − c)_y, (q − c)_x), a vector w to (−w_y, w_x),
    a heading by 1, the rates and the torque estimate not at all (worked by hand)."""
    state = np.array([1.5, -0.5, 0.3, 0.2, 0.7, 0.1,             # p, v, ψ, ω
                      1.4, -0.4, 0.25, 0.1, 0.02, -0.03,         # p̂, v̂, f̂_v
                      0.69, 0.12, 0.01,                          # ψ̂, ω̂, f̂_ω
                      1.45, -0.45, 0.68, 0.11])                  # delayed p, ψ, ω
    expected = [1.0, 0.5, -0.2, 0.3, 1.0, 0.0,
                0.9, 0.4, -0.1, 0.25, 0.03, 0.02,
                1.0, 0.0, 0.0,
                0.95, 0.45, 1.0, 0.0]
    assert _rotation(state, np.array([1.0, 0.5])) == pytest.approx(expected, abs=1e-15)


def test_a_direction_is_in_a_span_only_when_it_is_and_never_when_it_is_nan():
    """The check that a hover's eigenspace at 1 holds the turn (`AnalysedFlight.neutral`):
    0.999e-6 of the direction's length out of the span is tolerated and 1.001e-6 not; a NaN
    in the direction or the basis never passes (a comparison with NaN is False either way)."""
    basis = np.eye(3)[:, :2]
    assert _spans(basis, np.array([3.0, -4.0, 0.0])) and _spans(basis, np.zeros(3))  # 0: every span
    assert _spans(basis, np.array([3.0, -4.0, 0.999e-6 * 5]))
    assert not _spans(basis, np.array([3.0, -4.0, 1.001e-6 * 5]))
    assert not _spans(basis, np.array([0.0, 0.0, 1.0]))
    assert not _spans(basis, np.array([3.0, math.nan, 0.0]))
    assert not _spans(np.array([[1.0, 0.0], [0.0, math.nan], [0.0, 0.0]]), np.array([1.0, 0.0, 0.0]))
