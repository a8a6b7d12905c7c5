"""What a reference asks of the vehicle: the thrust and torque of the nominal closed loop
flown along it.

The nominal loop is the plant (1)-(2) without disturbance under the derived law (11), (14)
with exact estimates, started on the reference (z1 = z2 = z3 = 0, heading 0) and integrated
over the flight's time span. Its unsaturated T and τ are what the path demands: a path too
fast or too tight for the actuator limits shows here, before any simulation. Where the
reference is defined before t = 0 (a periodic path continued backwards, waypoints at rest
at their first point), the loop starts LEAD_IN earlier, so that its own start-up transient
is not counted as the path's demand.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from ..design import Design
from ..symbolic.backstepping import control_law
from ..symbolic.model import plant_rhs, symbols
from .trajectory import reference_trajectory
from .values import symbol_values

__all__ = ["Demand", "reference_demand"]

STEPS_PER_RATE = 5  # RK4 steps per unit of the loop's fastest rate (1/s), and at least 20/s
DIVERGED = 1e6  # a state this large (m, m/s, rad, rad/s) means the nominal loop is lost
LEAD_IN = 30.0  # s, several times the slowest tracking time constant of the paper's gains


@dataclass(frozen=True)
class Demand:
    """Peaks along the flight's time span, and when they occur."""

    span: tuple[float, float]
    peak_speed: float         # ‖ṗ_d‖, m/s
    peak_acceleration: float  # ‖p̈_d‖, m/s²
    thrust_range: tuple[float, float]  # min and max T of the nominal loop, N
    peak_torque: float        # max |τ|, N m
    thrust_at: float          # s, where T is furthest outside its limits (or largest)
    torque_at: float          # s
    lost_at: float | None = None  # s, where the nominal loop diverged (peaks up to there)

    def within(self, thrust_min: float, thrust_max: float, torque_max: float) -> tuple[bool, bool]:
        """(thrust within limits, torque within limits)."""
        low, high = self.thrust_range
        flown = self.lost_at is None
        return (flown and bool(low >= thrust_min and high <= thrust_max),
                flown and bool(self.peak_torque <= torque_max))


@cache
def _nominal_loop(design: Design):
    """Numeric functions of the design's nominal loop, of (state, p_d to p_d⁽³⁾): the law
    (T, τ) with exact estimates (v̂ = v, f̂ = 0), the plant's rates given (T, τ), and the yaw
    rate that makes z3 = 0."""
    x, law = symbols(), control_law()
    values = {k: sp.Float(v) for k, v in symbol_values(design).items()}
    exact = values | dict(zip(x.v_hat, x.v)) | dict(zip(x.f_v_hat, (0, 0))) | {x.f_w_hat: 0}
    trig = {x.c: sp.cos(x.psi), x.s: sp.sin(x.psi)}
    state = [*x.p, *x.v, x.psi, x.w]
    inputs = [*state, *(c for k in range(4) for c in x.pd[k])]
    law_of = lambda e: sp.expand(e.xreplace(exact)).xreplace(trig)  # noqa: E731
    commands = sp.lambdify(inputs, [law_of(law.T), law_of(law.tau)], modules="math", cse=True)
    field = plant_rhs(x)
    still = values | dict(zip(x.f_v, (0, 0))) | {x.f_w: 0} | trig
    plant = sp.lambdify([*state, x.T, x.tau], [field[v].xreplace(still) for v in state],
                        modules="math")
    omega = sp.lambdify(inputs, sp.solve(law_of(law.z3), x.w)[0], modules="math")
    return commands, plant, omega


def _fly(rates, state0: np.ndarray, refs: np.ndarray, h: float) -> np.ndarray:
    """Classical RK4 with step h; refs holds the reference at every half step. A loop that
    diverges leaves NaN from there on."""
    states = np.full(((len(refs) - 1) // 2 + 1, len(state0)), np.nan)
    states[0] = z = state0
    for n in range(1, len(states)):
        r0, r_half, r1 = refs[2 * n - 2], refs[2 * n - 1], refs[2 * n]
        try:
            k1 = rates(z, r0)
            k2 = rates(z + 0.5 * h * k1, r_half)
            k3 = rates(z + 0.5 * h * k2, r_half)
            k4 = rates(z + h * k3, r1)
        except (ValueError, OverflowError):  # math.cos(inf): the loop has diverged
            break
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if not np.all(np.abs(z) < DIVERGED):
            break
        states[n] = z
    return states


def _nominal_flight(design: Design, start: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, states, references) of the nominal loop from `start`, on [0, duration]."""
    trajectory = reference_trajectory(design)
    commands, plant, omega = _nominal_loop(design)
    c = design.controller
    h = 1.0 / (STEPS_PER_RATE * max(4.0, c.k1, c.k2, c.k3))
    steps = int(np.ceil((design.simulation.duration - start) / h))
    half_steps = start + np.arange(2 * steps + 1) * (h / 2)
    refs = trajectory.evaluate(half_steps)

    def rates(z: np.ndarray, r: np.ndarray) -> np.ndarray:
        return np.array(plant(*z, *commands(*z, *r)))

    r0 = refs[0]  # on the reference, heading 0: z1 = 0, z2 = 0 (v = ṗ_d + δ), z3 = 0
    state0 = np.array([*r0[0:2], *(r0[2:4] + c.delta), 0.0, 0.0])
    state0[5] = omega(*state0, *r0[:8])
    states = _fly(rates, state0, refs[:, :8], h)
    keep = half_steps[::2] >= 0.0
    return half_steps[::2][keep], states[keep], refs[::2][keep]


def reference_demand(design: Design) -> Demand:
    """The nominal loop's T and τ along the design's reference over [0, duration]."""
    lead_in = getattr(reference_trajectory(design), "phased", True) is not None
    times, states, refs = _nominal_flight(design, -LEAD_IN if lead_in else 0.0)
    if lead_in and not np.isfinite(states[0]).all():  # lost before t = 0: from t = 0 instead
        times, states, refs = _nominal_flight(design, 0.0)
    flown = np.isfinite(states).all(axis=1)
    lost_at = None if flown.all() else float(times[np.argmin(flown)])
    speed, acceleration = (float(np.hypot(*refs[:, k:k + 2].T).max()) for k in (2, 4))
    commands = _nominal_loop(design)[0]
    u = np.array([commands(*z, *r) for z, r in zip(states[flown], refs[flown, :8])])
    at, limits = times[flown], design.limits
    excess = np.maximum(u[:, 0] - limits.thrust_max, limits.thrust_min - u[:, 0])
    return Demand((0.0, design.simulation.duration), speed, acceleration,
                  (float(u[:, 0].min()), float(u[:, 0].max())), float(np.abs(u[:, 1]).max()),
                  float(at[np.argmax(excess)]), float(at[np.argmax(np.abs(u[:, 1]))]), lost_at)
