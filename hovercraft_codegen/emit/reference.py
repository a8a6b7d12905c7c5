"""The reference in the generated C: what is reduced exactly, in integers, and what the
tables hold.

The C time is (ticks, offset): t = ticks / rate + offset. A float holds t = 86 400 s only
to 8 ms, so nothing is evaluated at t itself where it can be avoided:

- a phase θ = ω t (mod 2π) is counted in turns as a 64-bit fraction, ticks × (ω / 2π rate)
  in modular integer arithmetic plus the offset's part, so that it is exact to 2⁻⁶⁴ turn
  per tick whatever the time, and only then converted to radians;
- a closed path of waypoints is the same with the loop's period for the turn;
- a piece of waypoints is evaluated in its own local time, counted from the piece's
  midpoint in whole ticks plus an offset: the polynomial's coefficients are expanded about
  that midpoint, where they are smallest.

An expression in which t enters otherwise than through sin, cos, tan of ω t + b is
evaluated at t in the variant's precision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import casadi as ca
import mpmath
import numpy as np

from ..symbolic.expression import T
from ..symbolic.model import REFERENCE_ORDER
from ..symbolic.reference import (
    ExpressionTrajectory,
    PiecewiseTrajectory,
    Trajectory,
    common_period,
    derivative_coefficients,
    phase_symbols,
)
from .casadi_bridge import to_casadi

__all__ = ["ReferenceTables", "reference_tables", "PhaseCount", "turns_per_tick",
           "midpoint_coefficients", "reference_function", "reference_context", "horner_rows",
           "common_period"]

TURN = 2**64  # one turn (or one loop period) as a 64-bit fraction


@dataclass(frozen=True)
class PhaseCount:
    """How one periodic quantity is counted: turns per tick (of 2⁶⁴) and per second."""

    per_tick: int
    per_second: float


def turns_per_tick(turns_per_second: Fraction | mpmath.mpf, rate_hz: float) -> int:
    """round(frac(turns_per_second / rate) · 2⁶⁴), exact for rational inputs."""
    with mpmath.workdps(60):
        value = mpmath.mpf(turns_per_second.numerator) / turns_per_second.denominator \
            if isinstance(turns_per_second, Fraction) else mpmath.mpf(turns_per_second)
        per_tick = value / mpmath.mpf(Fraction(rate_hz).numerator) * Fraction(rate_hz).denominator
        return int(mpmath.nint((per_tick - mpmath.floor(per_tick)) * TURN)) % TURN


def _phase_count(omega: float, rate_hz: float) -> PhaseCount:
    with mpmath.workdps(60):
        per_second = mpmath.mpf(Fraction(omega).numerator) / Fraction(omega).denominator / (2 * mpmath.pi)
        return PhaseCount(turns_per_tick(per_second, rate_hz), float(per_second))


def _split(t: float, rate_hz: float) -> tuple[int, float]:
    """(ticks, offset) with t = ticks / rate + offset and offset in [0, 1 / rate)."""
    exact = Fraction(t) * Fraction(rate_hz)
    ticks = math.floor(exact)
    return ticks, float((exact - ticks) / Fraction(rate_hz))


def midpoint_coefficients(trajectory: PiecewiseTrajectory) -> np.ndarray:
    """(M, 2, 8): each piece's polynomial in σ = t - (its midpoint), where the terms are
    smallest and float32 rounds least."""
    out = np.empty_like(trajectory.coefficients)
    for k, h in enumerate(np.diff(trajectory.knots)):
        shift = np.polynomial.Polynomial([h / 2, 1.0])
        for axis in range(2):
            coefficients = np.polynomial.Polynomial(trajectory.coefficients[k, axis])(shift).coef
            out[k, axis] = np.pad(coefficients, (0, out.shape[2] - len(coefficients)))
    return out


@dataclass(frozen=True)
class ReferenceTables:
    """Everything the C reference needs besides its CasADi kernel."""

    form: str                                 # "phases", "time", "constant" or "pieces"
    phases: tuple[PhaseCount, ...] = ()       # phases: one count per frequency
    closed: bool = False                      # pieces
    loop: PhaseCount | None = None            # closed pieces: the loop's period
    start_turns: int = 0                      # closed: knot 0 in turns of the loop
    knots: tuple[tuple[int, float], ...] = ()    # open: (ticks, offset) of every knot
    middles: tuple[tuple[int, float], ...] = ()  # open: (ticks, offset) of every midpoint
    knot_turns: tuple[int, ...] = ()          # closed: knot k in turns from knot 0
    middle_turns: tuple[int, ...] = ()        # closed: midpoints in turns from knot 0
    seconds_per_turn: float = 0.0             # closed: period / 2⁶⁴
    coefficients: np.ndarray | None = None    # (M, 2, 8) about the midpoints
    first: tuple[float, ...] = (0.0, 0.0)     # open: held before the first knot (constant: all)
    last: tuple[float, float] = (0.0, 0.0)    # open: held after the last knot


def _turns_of(fraction: Fraction) -> int:
    return int(round(fraction * TURN)) % TURN


def _piece_tables(trajectory: PiecewiseTrajectory, rate_hz: float) -> ReferenceTables:
    knots = [float(k) for k in trajectory.knots]
    middles = [0.5 * (a + b) for a, b in zip(knots, knots[1:])]
    coefficients = midpoint_coefficients(trajectory)
    points = trajectory.evaluate([knots[0], knots[-1]])[:, :2]
    if not trajectory.closed:
        return ReferenceTables("pieces", knots=tuple(_split(k, rate_hz) for k in knots),
                               middles=tuple(_split(m, rate_hz) for m in middles),
                               coefficients=coefficients, first=tuple(points[0]),
                               last=tuple(points[1]))
    period = Fraction(knots[-1]) - Fraction(knots[0])
    relative = lambda t: (Fraction(t) - Fraction(knots[0])) / period  # noqa: E731
    return ReferenceTables(
        "pieces", closed=True,
        loop=PhaseCount(turns_per_tick(1 / period, rate_hz), float(1 / period)),
        start_turns=_turns_of(Fraction(knots[0]) / period % 1),
        knot_turns=tuple(_turns_of(relative(k)) for k in knots[:-1]),
        middle_turns=tuple(_turns_of(relative(m)) for m in middles),
        seconds_per_turn=float(period / TURN), coefficients=coefficients)


def reference_tables(trajectory: Trajectory, rate_hz: float) -> ReferenceTables:
    """The exact reductions and tables of `trajectory` for a loop at `rate_hz`."""
    if isinstance(trajectory, PiecewiseTrajectory):
        return _piece_tables(trajectory, rate_hz)
    if trajectory.phased is None:
        return ReferenceTables("time")
    if not trajectory.frequencies:
        return ReferenceTables("constant", first=tuple(trajectory.evaluate([0.0])[0]))
    return ReferenceTables("phases", phases=tuple(_phase_count(w, rate_hz)
                                                  for w in trajectory.frequencies))


def reference_function(trajectory: ExpressionTrajectory) -> ca.Function | None:
    """The CasADi kernel of an expression kind: phases θ (reduced, radians) → p_d .. p_d⁽⁴⁾,
    or t → p_d .. p_d⁽⁴⁾ when t enters otherwise; None for a constant (a table)."""
    if trajectory.phased is None:
        t = ca.SX.sym("t")
        exprs = [to_casadi(e, {T: t}) for e in trajectory.components]
        return ca.Function("reference", [t], [ca.vertcat(*exprs)], ["t"], ["derivatives"])
    n = len(trajectory.frequencies)
    if n == 0:
        return None
    theta = ca.SX.sym("theta", n)
    env = dict(zip(phase_symbols(n), ca.vertsplit(theta)))
    exprs = [to_casadi(e, env) for m in trajectory.phased for e in m]
    return ca.Function("reference", [theta], [ca.vertcat(*exprs)], ["theta"], ["derivatives"])


def _u64(value: int) -> str:
    return f"0x{value:016x}ULL"


def horner_rows(coefficients: np.ndarray) -> tuple[list[list[float]], list[tuple[int, str]]]:
    """The C pieces in Horner form: per piece one row of the power-basis coefficients of
    every derivative d = 0 .. REFERENCE_ORDER - 1 of each axis (derivative_coefficients of the
    midpoint polynomials), and for each output 2 d + axis its Horner expression in the row
    `c` and `sigma`, highest power first."""
    pieces = coefficients.shape[0]
    rows: list[list[float]] = [[] for _ in range(pieces)]
    horner: list[tuple[int, str]] = []
    for order in range(REFERENCE_ORDER):
        scaled = derivative_coefficients(coefficients, order)  # (M, 2, n - order)
        for axis in range(2):
            first = len(rows[0])
            for k in range(pieces):
                rows[k] += [float(c) for c in scaled[k, axis]]
            indices = range(first + scaled.shape[2] - 1, first - 1, -1)
            expression = f"c[{indices[0]}]"
            for index in indices[1:]:
                expression = f"(({expression} * sigma) + c[{index}])"
            horner.append((2 * order + axis, expression))
    return rows, horner


def reference_context(tables: ReferenceTables) -> dict:
    """The values `templates/reference.c.jinja` reads (as `reference`)."""
    context: dict = {"form": tables.form, "closed": tables.closed, "phases": len(tables.phases),
                     "phase_per_tick": [_u64(p.per_tick) for p in tables.phases],
                     "phase_per_second": [p.per_second for p in tables.phases],
                     "values": list(tables.first)}
    if tables.form != "pieces":
        return context
    rows, horner = horner_rows(tables.coefficients)
    context |= {"pieces": len(rows), "row": len(rows[0]), "rows": rows, "horner": horner}
    if tables.closed:
        return context | {
            "period": f"{tables.seconds_per_turn * TURN:g}", "loop_per_tick": _u64(tables.loop.per_tick),
            "loop_per_second": tables.loop.per_second, "start_turns": _u64(tables.start_turns),
            "seconds_per_turn": tables.seconds_per_turn,
            "knot_turns": [_u64(k) for k in tables.knot_turns],
            "middle_turns": [_u64(k) for k in tables.middle_turns]}
    return context | {
        "knot_ticks": [f"{k}L" for k, _ in tables.knots], "knot_offsets": [o for _, o in tables.knots],
        "middle_ticks": [f"{k}L" for k, _ in tables.middles],
        "middle_offsets": [o for _, o in tables.middles], "first": tables.first, "last": tables.last}
