"""What a reference asks of the vehicle: the thrust and torque of the nominal closed loop
flown along it.

The nominal loop is the plant (1)-(2) without disturbance under the derived law (11), (14)
with exact estimates, started on the reference (z1 = z2 = z3 = 0, heading 0) and integrated
over the flight's time span. It is flown in C as the continuous-time loop of `analysed_loops`
(true plant = model, observers (6)-(7) started exact: without disturbance their errors
stay zero). Its unsaturated T and τ are what the path demands: a path too fast or too tight
for the actuator limits shows here, before any simulation. Where the reference is defined
before t = 0 (a periodic path continued backwards, waypoints at rest at their first point),
the loop starts LEAD_IN earlier, so that its own start-up transient is not counted as the
path's demand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from ..analysis.trajectory import reference_trajectory
from ..analysis.values import symbol_values
from ..design import Design
from ..symbolic.backstepping import control_law
from ..symbolic.derived import derived
from ..symbolic.model import symbols
from .analysed_loops import fly, parameters
from .sampled import continuous_step

__all__ = ["Demand", "reference_demand", "demand_step"]

MAX_STEPS = 200_000  # steps of the demand's flight at most: a longer span is cut (reported)
STEPS_PER_RATE = 5  # RK4 steps per unit of the loop's fastest rate (1/s), and at least 20/s
DIVERGED = 1e6  # a state this large (m, m/s, rad, rad/s) means the nominal loop is lost
CHUNK = 256  # steps flown per call between checks of the state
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


@derived
def _heading_rate_source() -> tuple[tuple[str, ...], str]:
    """Python source of the yaw rate that makes z3 = 0 with exact estimates (v̂ = v,
    f̂ = 0), for every design (the parameters are the argument `k`, named by the first
    element): z3 is affine in ω, so ω = −z3|ω=0 / ∂z3/∂ω."""
    from sympy.printing.pycode import pycode

    x, law = symbols(), control_law()
    exact = dict(zip(x.v_hat, x.v)) | dict(zip(x.f_v_hat, (0, 0))) | {x.f_w_hat: 0}
    z3 = law.z3.xreplace(exact)
    slope = sp.diff(z3, x.w)
    if sp.diff(slope, x.w) != 0:
        raise AssertionError("z3 is not affine in the yaw rate")
    omega = (-z3.xreplace({x.w: 0}) / slope).xreplace({x.c: sp.cos(x.psi), x.s: sp.sin(x.psi)})
    state = [*x.p, *x.v, x.psi, x.w]
    reference = [c for k in range(4) for c in x.pd[k]]
    constants = sorted(omega.free_symbols - set(state) - set(reference), key=lambda s: s.name)
    names = {s: sp.Symbol(f"_{i}") for i, s in enumerate([*constants, *state, *reference])}
    arguments = ", ".join(names[s].name for s in (*state, *reference))
    shared, (reduced,) = sp.cse([omega.xreplace(names)], optimizations=None)
    lines = [f"def omega(k, {arguments}):",
             f"    {', '.join(names[s].name for s in constants)}, = k"]
    lines += [f"    {a} = {pycode(b)}" for a, b in shared]
    return tuple(s.name for s in constants), "\n".join(lines + [f"    return {pycode(reduced)}"])


@cache
def _heading_rate(design: Design):
    """The design's yaw rate that makes z3 = 0, of (state, p_d to p_d⁽³⁾)."""
    names, source = _heading_rate_source()
    values = {s.name: float(v) for s, v in symbol_values(design).items()}
    k = tuple(values[name] for name in names)
    namespace: dict = {"math": math}
    exec(compile(source, "<heading rate>", "exec"), namespace)  # our own derived text
    return lambda *a: namespace["omega"](k, *a)


def demand_step(design: Design) -> float:
    """The nominal loop's RK4 step: STEPS_PER_RATE per unit of the fastest gain (at least
    20/s), and no longer than the continuous-time loop's step (`continuous_step`): its
    observers are flown too, and an observer pole outside RK4's stability region would
    turn the rounding of their zero errors into a loss."""
    c = design.controller
    return min(1.0 / (STEPS_PER_RATE * max(4.0, c.k1, c.k2, c.k3)), continuous_step(design))


def _flying(state: np.ndarray) -> bool:
    plant = state[:6]
    return bool(np.all(np.isfinite(plant)) and np.all(np.abs(plant) < DIVERGED))


def _fly_checked(substeps: int, state: np.ndarray, reference: np.ndarray,
                 params: np.ndarray) -> np.ndarray:
    """(T, τ) at the start of each RK4 step of the continuous loop, NaN from the first
    state that is not finite or beyond DIVERGED: flown CHUNK steps per call, the chunk in
    which the loop is lost again step by step."""
    commands = np.full((len(reference), 2), np.nan)
    for first in range(0, len(reference), CHUNK):
        chunk = reference[first:first + CHUNK]
        after, outputs, _, _ = fly(substeps, "continuous", state, chunk, params)
        if not _flying(after):
            for i in range(len(chunk)):
                commands[first + i] = outputs[i, 1:]
                state = fly(substeps, "continuous", state, chunk[i:i + 1], params)[0]
                if not _flying(state):
                    return commands
        commands[first:first + len(chunk)] = outputs[:, 1:]
        state = after
    return commands


def _nominal_flight(design: Design, lead_in: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, commands T and τ, references) of the nominal loop, from LEAD_IN before t = 0
    (whole steps, so that t = 0 is on the grid) when `lead_in`, on [0, duration]; a loop
    that diverges leaves NaN commands from there on."""
    trajectory = reference_trajectory(design)
    c = design.controller
    h = demand_step(design)
    lead = math.ceil(LEAD_IN / h) if lead_in else 0
    steps = lead + math.ceil(design.simulation.duration / h)
    if steps > MAX_STEPS:  # too long a span at this step: no lead-in, and the span cut
        lead, steps = 0, MAX_STEPS
    half_steps = (np.arange(2 * steps + 3) - 2 * lead) * (h / 2)  # one step more: its command
    refs = trajectory.evaluate(half_steps)[:, :8]
    r0 = refs[0]  # on the reference, heading 0: z1 = 0, z2 = 0 (v = ṗ_d + δ), z3 = 0
    x = np.array([*r0[0:2], *(r0[2:4] + c.delta), 0.0, 0.0])
    x[5] = _heading_rate(design)(*x, *r0)
    exact = [x[0], x[1], x[2], x[3], 0.0, 0.0, x[4], x[5], 0.0]
    at_steps = np.hstack([refs[0:-1:2], refs[1::2], refs[2::2]])  # r at t, t + h/2, t + h
    commands = _fly_checked(design.simulation.substeps, np.concatenate([x, exact]), at_steps,
                            parameters(design, h))
    keep = half_steps[:-2:2] >= 0.0
    return half_steps[:-2:2][keep], commands[keep], refs[:-2:2][keep]


def reference_demand(design: Design) -> Demand:
    """The nominal loop's T and τ along the design's reference over [0, duration]."""
    lead_in = getattr(reference_trajectory(design), "phased", True) is not None
    times, u, refs = _nominal_flight(design, lead_in)
    if lead_in and not np.isfinite(u[0]).all():  # lost before t = 0: from t = 0 instead
        times, u, refs = _nominal_flight(design, False)
    flown = np.isfinite(u).all(axis=1)
    lost_at = None if flown.all() else float(times[np.argmin(flown)])
    speed, acceleration = (float(np.hypot(*refs[:, k:k + 2].T).max()) for k in (2, 4))
    if not flown.any():  # lost at once: no command to report
        return Demand((0.0, float(times[-1])), speed, acceleration, (math.nan, math.nan),
                      math.nan, 0.0, 0.0, lost_at)
    u, at, limits = u[flown], times[flown], design.limits
    excess = np.maximum(u[:, 0] - limits.thrust_max, limits.thrust_min - u[:, 0])
    return Demand((0.0, float(times[-1])), speed, acceleration,
                  (float(u[:, 0].min()), float(u[:, 0].max())), float(np.abs(u[:, 1]).max()),
                  float(at[np.argmax(excess)]), float(at[np.argmax(np.abs(u[:, 1]))]), lost_at)
