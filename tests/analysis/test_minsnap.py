"""Minimum-snap waypoint pieces against closed forms: the rest-to-rest piece is the degree-7
smootherstep, its snap integral is known exactly, and free interior waypoints join with six
continuous derivatives (the optimality conditions of a degree-7 minimum-snap problem)."""

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from hovercraft_codegen.analysis.minsnap import minimum_snap, snap_cost

SMOOTHERSTEP = np.array([0, 0, 0, 0, 35, -84, 70, -20], float)  # s(τ), τ in [0, 1]


def test_two_points_at_rest_give_the_smootherstep():
    """An open path of two points starts and ends at rest (velocity, acceleration and jerk
    zero): its minimum-snap piece is p0 + (p1 - p0) s(t / T)."""
    start, end, T = np.array([0.5, -1.0]), np.array([2.0, 3.0]), 4.0
    trajectory = minimum_snap(np.array([start, end]), np.array([0.0, T]))
    t = np.linspace(0.0, T, 41)
    rows = trajectory.evaluate(t)
    for derivative, columns in enumerate((slice(0, 2), slice(2, 4), slice(4, 6), slice(6, 8))):
        shape = P.polyval(t / T, P.polyder(SMOOTHERSTEP, derivative)) / T**derivative
        expected = (start if derivative == 0 else 0) + np.outer(shape, end - start)
        assert rows[:, columns] == pytest.approx(expected, abs=1e-9), derivative


def test_the_snap_cost_is_the_integral_of_the_squared_snap():
    """∫ ‖p⁽⁴⁾‖² dt of the smootherstep piece: ‖Δp‖² / T⁷ ∫₀¹ s⁗(τ)² dτ, integrated here."""
    delta, T = np.array([3.0, -4.0]), 2.5
    trajectory = minimum_snap(np.array([[0.0, 0.0], delta]), np.array([0.0, T]))
    snap = P.polyder(SMOOTHERSTEP, 4)
    integral = P.polyval(1.0, P.polyint(P.polymul(snap, snap)))
    assert snap_cost(trajectory) == pytest.approx(delta @ delta * integral / T**7, rel=1e-9)


def test_free_interior_waypoints_join_with_six_continuous_derivatives():
    """Derivatives 0 to 6 agree on both sides of each interior knot; the 7th does not."""
    points = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], float)
    trajectory = minimum_snap(points, np.array([0.0, 2.0, 5.0, 6.0, 9.0]))
    coefficients, knots = trajectory.coefficients, trajectory.knots
    jumps = []
    for k in range(1, len(knots) - 1):
        h = knots[k] - knots[k - 1]
        for order in range(8):
            left = [P.polyval(h, P.polyder(coefficients[k - 1, axis], order)) for axis in range(2)]
            right = [P.polyval(0.0, P.polyder(coefficients[k, axis], order)) for axis in range(2)]
            jumps.append((order, float(np.abs(np.subtract(left, right)).max())))
    assert all(jump < 1e-6 for order, jump in jumps if order <= 6), jumps
    assert max(jump for order, jump in jumps if order == 7) > 1e-3
