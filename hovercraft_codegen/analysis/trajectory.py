"""The design's reference trajectory: the one entry point for every consumer (the C
emission, the simulations, verification and tuning)."""

from __future__ import annotations

from functools import cache

from ..design import Design, WaypointsReference
from ..symbolic.reference import Trajectory, check_finite, common_period, expression_trajectory
from .minsnap import waypoints_trajectory

__all__ = ["reference_trajectory", "CHECKS_PER_TICK"]

CHECKS_PER_TICK = 4  # finiteness is checked on a grid this much finer than the loop's


@cache
def reference_trajectory(design: Design) -> Trajectory:
    """p_d and its derivatives up to the fourth, for [reference]'s kind. An expression
    whose value or a derivative is not finite on the flight's time span
    ([0, [simulation] duration]; one period of a periodic one) is a DesignError."""
    ref = design.reference
    if isinstance(ref, WaypointsReference):
        return waypoints_trajectory(ref)
    trajectory = expression_trajectory(ref, design.source)
    step = design.loop.period / CHECKS_PER_TICK
    period = common_period(trajectory)
    end = design.simulation.duration if period is None else \
        min(design.simulation.duration, period + step)
    check_finite(trajectory, (0.0, end), step, design.source)
    return trajectory
