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

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from ..design import Design
from ..symbolic.backstepping import control_law
from ..symbolic.derived import derived
from ..symbolic.model import plant_rhs, symbols
from .trajectory import reference_trajectory
from .values import symbol_values

__all__ = ["Demand", "reference_demand"]

MAX_STEPS = 200_000  # steps of the demand's flight at most: a longer span is cut (reported)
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


@derived
def _nominal_source() -> tuple[tuple[str, ...], str]:
    """Python source of the nominal loop's numeric functions, for every design (the law's
    and the plant's parameters are the argument `k`, named by the first element): the law
    (T, τ) with exact estimates (v̂ = v, f̂ = 0), the plant's rates given (T, τ), and the
    yaw rate that makes z3 = 0 (z3 is affine in ω: ω = −z3|ω=0 / ∂z3/∂ω). Derived once per
    version of the code; each process compiles the text once (`_nominal_loop`)."""
    from sympy.printing.pycode import pycode

    x, law = symbols(), control_law()
    exact = dict(zip(x.v_hat, x.v)) | dict(zip(x.f_v_hat, (0, 0))) | {x.f_w_hat: 0}
    trig = {x.c: sp.cos(x.psi), x.s: sp.sin(x.psi)}
    state = [*x.p, *x.v, x.psi, x.w]
    reference = [c for k in range(4) for c in x.pd[k]]
    gains = [x.m, x.J, x.k1, x.k2, x.k3, *x.delta]

    def compact(e: sp.Expr) -> sp.Expr:  # c (…) + s (…) + …, each factored over the gains
        parts = sp.collect(sp.expand(e.xreplace(exact)), [x.c, x.s], evaluate=False)
        return sum(k * sp.factor_terms(sp.collect(v, gains)) for k, v in parts.items())

    T, tau, z3 = (compact(e) for e in (law.T, law.tau, law.z3))
    slope = sp.diff(z3, x.w)
    if sp.diff(slope, x.w) != 0:
        raise AssertionError("z3 is not affine in the yaw rate")
    T, tau, omega = (e.xreplace(trig) for e in (T, tau, -z3.xreplace({x.w: 0}) / slope))
    field = plant_rhs(x)
    still = dict(zip(x.f_v, (0, 0))) | {x.f_w: 0} | trig
    rates = [field[v].xreplace(still) for v in state]
    known = set(state) | set(reference) | {x.T, x.tau}
    constants = sorted({s for e in (T, tau, omega, *rates) for s in e.free_symbols} - known,
                       key=lambda s: s.name)
    names = {s: sp.Symbol(f"_{i}") for i, s in enumerate([*constants, *state, *reference])}
    k, z, r = (", ".join(names[s].name for s in group) + ","
               for group in (constants, state, reference))

    def body(name: str, arguments: str, exprs: list[sp.Expr]) -> str:
        shared, reduced = sp.cse([e.xreplace(names) for e in exprs], optimizations=None)
        lines = [f"def {name}({arguments}):", f"    {k} = k"]
        lines += [f"    {a} = {pycode(b)}" for a, b in shared]
        return "\n".join(lines + [f"    return ({', '.join(pycode(e) for e in reduced)},)"])

    plant = [e.xreplace({x.T: sp.Symbol("_T"), x.tau: sp.Symbol("_tau")}) for e in rates]
    source = "\n\n".join([
        body("commands", f"k, {z} {r}", [T, tau]),
        body("plant", f"k, {z} _T, _tau", plant),
        body("omega", f"k, {z} {r}", [omega])])
    return tuple(s.name for s in constants), source


@cache
def _nominal_loop(design: Design):
    """Numeric functions of the design's nominal loop, of (state, p_d to p_d⁽³⁾): the law
    (T, τ), the plant's rates given (T, τ), and the yaw rate that makes z3 = 0."""
    names, source = _nominal_source()
    values = {s.name: float(v) for s, v in symbol_values(design).items()}
    k = tuple(values[name] for name in names)
    namespace: dict = {"math": math}
    exec(compile(source, "<nominal loop>", "exec"), namespace)  # our own derived text
    commands, plant, omega = (namespace[f] for f in ("commands", "plant", "omega"))
    return (lambda *a: commands(k, *a)), (lambda *a: plant(k, *a)), (lambda *a: omega(k, *a))


def _fly(rates, state0: np.ndarray, refs: np.ndarray, h: float) -> np.ndarray:
    """Classical RK4 with step h, in Python floats; refs holds the reference at every half
    step. A loop that diverges leaves NaN from there on."""
    states = np.full(((len(refs) - 1) // 2 + 1, len(state0)), np.nan)
    states[0] = state0
    z, rows, half, sixth = tuple(float(v) for v in state0), refs.tolist(), 0.5 * h, h / 6
    for n in range(1, len(states)):
        r0, r_half, r1 = rows[2 * n - 2], rows[2 * n - 1], rows[2 * n]
        try:
            k1 = rates(z, r0)
            k2 = rates([a + half * b for a, b in zip(z, k1)], r_half)
            k3 = rates([a + half * b for a, b in zip(z, k2)], r_half)
            k4 = rates([a + h * b for a, b in zip(z, k3)], r1)
        except (ValueError, OverflowError):  # math.cos(inf): the loop has diverged
            break
        z = tuple(a + sixth * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(z, k1, k2, k3, k4))
        if not all(abs(v) < DIVERGED for v in z):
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
    if steps > MAX_STEPS:  # too long a span at this step: no lead-in, and the span cut
        start, steps = 0.0, MAX_STEPS
    half_steps = start + np.arange(2 * steps + 1) * (h / 2)
    refs = trajectory.evaluate(half_steps)

    def rates(z, r):
        return plant(*z, *commands(*z, *r))

    r0 = refs[0]  # on the reference, heading 0: z1 = 0, z2 = 0 (v = ṗ_d + δ), z3 = 0
    state0 = np.array([*r0[0:2], *(r0[2:4] + c.delta), 0.0, 0.0])
    state0[5] = omega(*state0, *r0[:8])[0]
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
    return Demand((0.0, float(times[-1])), speed, acceleration,
                  (float(u[:, 0].min()), float(u[:, 0].max())), float(np.abs(u[:, 1]).max()),
                  float(at[np.argmax(excess)]), float(at[np.argmax(np.abs(u[:, 1]))]), lost_at)
