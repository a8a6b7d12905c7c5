"""The closed tick along a torus of the quasi-periodic flight, as one function of the phase.

For the torus X̃(φ) = c₀ + Σ_m (a_m cos mφ + b_m sin mφ) + τφ (τ the whole turns per lap of
each heading) and the reference r(φ/ω₀) (ω₀ its exact base frequency, t = φ/ω₀ substituted
symbolically, so that it is 2π-periodic in φ): the SX of `balls`' closed tick and
its Jacobian (the certificate's and the C's) composed with both, at an offset δ from the
torus, giving X̃(φ), the reference row, d(φ, δ) = F(X̃(φ) + δ, φ) − X̃(φ + νh) (the defect
at δ = 0) and ∂F/∂x (X̃(φ) + δ, φ), compiled once into straight-line Python over balls.
Walked over Taylor series in φ (arb_series), it gives their Taylor coefficients in φ,
enclosed over a ball of phases and of offsets.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np
import sympy as sp
from flint import arb, arb_series

from ...analysis.trajectory import reference_trajectory
from ...design import Design
from ...symbolic.expression import T
from ..analysed_loops import CORE, LINK, PARAMETERS
from .balls import BALL, _closed, _input_name, compile_balls, terms

__all__ = ["HARMONICS", "PhaseTick", "phase_tick", "base_frequency", "in_phase", "PHI", "basis",
           "coefficients"]

HARMONICS = 20  # of the phase, per component of the torus
MAX_RATIO = 64  # the largest denominator of a frequency's ratio to the slowest
COEFFICIENTS = (2 * HARMONICS + 1) * CORE  # column-major (2H+1 × n), then the turns τ
_CASADI = {"sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "exp": ca.exp, "log": ca.log,
           "sqrt": ca.sqrt, "atan": ca.atan, "asin": ca.asin, "acos": ca.acos,
           "sinh": ca.sinh, "cosh": ca.cosh, "tanh": ca.tanh, "pi": ca.pi, "Abs": ca.fabs}


def basis(phases: np.ndarray | ca.SX, harmonics: int = HARMONICS):
    """The Fourier basis (1, cos mφ …, sin mφ …), m = 1 … harmonics, as rows."""
    if isinstance(phases, ca.SX):
        m = range(1, harmonics + 1)
        return ca.horzcat(1, *(ca.cos(k * phases) for k in m), *(ca.sin(k * phases) for k in m))
    m = np.arange(1, harmonics + 1)
    return np.hstack([np.ones((len(phases), 1)), np.cos(np.outer(phases, m)), np.sin(np.outer(phases, m))])


def _exact(value: sp.Expr) -> sp.Expr:
    """The expression with each float replaced by the rational it is (its binary value)."""
    return value.xreplace({f: sp.Rational(float(f)) for f in value.atoms(sp.Float)})


def base_frequency(trajectory) -> sp.Expr | str:
    """ω₀, exact, with every frequency of the reference a whole multiple of it (so that the
    reference, its numbers taken as the exact values they are, is 2π-periodic in φ = ω₀t),
    or why there is none. A float frequency is the rational it is."""
    exact = [_exact(w) for w in getattr(trajectory, "exact_frequencies", ()) if w != 0]
    if not exact:
        return "the reference is not a formula of periodic functions of t"
    slowest = min(exact, key=float)
    ratios = [sp.simplify(w / slowest) for w in exact]
    if not all(r.is_Rational and r.q <= MAX_RATIO for r in ratios):
        shown = ", ".join(f"{float(w):.17g}" for w in exact)
        return (f"the reference's frequencies ({shown}, as the numbers the loop flies) are in no "
                f"whole ratio of denominator ≤ {MAX_RATIO}")
    base = slowest / math.lcm(*(int(r.q) for r in ratios))
    if _ball(base) is None:
        return f"the reference's base frequency {base} is neither rational nor a rational multiple of π"
    return base


def _ball(value: sp.Expr) -> arb | None:
    """A ball of c or c·π, c rational; None for any other number."""
    c, rest = sp.Rational(1), value
    if value.is_Rational:
        c, rest = value, sp.Integer(1)
    elif isinstance(value, sp.Mul):
        c, rest = value.as_coeff_Mul()
    if not c.is_Rational or rest not in (1, sp.pi):
        return None
    ball = arb(int(c.p)) / arb(int(c.q))
    return ball * arb.pi() if rest == sp.pi else ball


PHI = sp.Symbol("phi")


def in_phase(components: Sequence[sp.Expr], base: sp.Expr) -> list[sp.Expr]:
    """The trajectory's expressions at t = φ/ω₀ (φ: PHI), exactly: each periodic function's
    argument a whole multiple of φ plus its offset."""
    return [sp.expand_mul(_exact(c).subs(T, PHI / base)) for c in components]


def _reference(components: Sequence[sp.Expr], base: sp.Expr, phi: ca.SX) -> ca.SX:
    """(p_d, ṗ_d, p̈_d, p⃛_d) of the trajectory's expressions in CasADi at t = φ/ω₀."""
    function = sp.lambdify([PHI], in_phase(components, base), modules=[_CASADI])
    return ca.vertcat(*(ca.SX(v) if isinstance(v, (int, float)) else v for v in function(phi)))


def _torus_sx(phi: ca.SX, c: ca.SX) -> ca.SX:
    coefficients = ca.reshape(c[:COEFFICIENTS], 2 * HARMONICS + 1, CORE)
    return (ca.mtimes(basis(phi), coefficients) + phi * c[COEFFICIENTS:].T).T


def _names(which: int, index: int) -> str:
    if which == 0:
        return "φ"
    if which == 1:
        return f"the torus's coefficient {index}"
    if index > PARAMETERS:
        return f"the offset δ of core[{index - PARAMETERS - 1}]"
    return "νh" if index == PARAMETERS else _input_name(2, index)


@cache
def _phase_function(substeps: int, components: tuple[sp.Expr, ...], base: sp.Expr) -> ca.Function:
    """(φ, coefficients ‖ τ, params ‖ νh ‖ δ) → (X̃(φ), r, d(φ, δ), ∂F/∂x column-major)."""
    phi, c = ca.SX.sym("phi"), ca.SX.sym("c", COEFFICIENTS + CORE)
    rest = ca.SX.sym("p", PARAMETERS + 1 + CORE)
    params, step = rest[:PARAMETERS], rest[PARAMETERS]
    row = ca.vertcat(_reference(components, base, phi), LINK["measured"])
    here = _torus_sx(phi, c)
    after, jacobian = _closed(substeps)[1](here + rest[PARAMETERS + 1:], row, params)
    return ca.Function("phase_tick", [phi, c, rest],
                       [here, row, after - _torus_sx(phi + step, c), jacobian])


def coefficients(value: arb | arb_series, n: int) -> list[arb]:
    """The first n Taylor coefficients of a ball (a constant) or a series."""
    if isinstance(value, arb):
        return [value] + [arb(0)] * (n - 1)
    found = value.coeffs()[:n]
    return found + [arb(0)] * (n - len(found))


@dataclass(frozen=True)
class PhaseTick:
    """The phase function in balls and in floats (CasADi), for the phase φ = ω₀t."""

    balls: BALL
    floats: ca.Function
    base: sp.Expr  # ω₀, exact

    @property
    def omega(self) -> float:
        return float(self.base)

    def step(self, h: float) -> arb:
        """νh = ω₀h, a ball (h the tick's float)."""
        return _ball(self.base) * arb(h)

    def taylor(self, phi: arb, torus: Sequence[arb], rest: Sequence[arb], offset: Sequence[arb],
               n: int) -> tuple[list[list[arb]], list[list[arb]]]:
        """The first n Taylor coefficients in φ of d and of ∂F/∂x (column-major), entry by
        entry, about every phase of the ball φ and every offset of the balls δ (so that the
        n-th, over a cell, bounds the Taylor remainder)."""
        with terms(n):
            out = self.balls([arb_series([phi, 1])], torus, [*rest, *offset])
        return ([coefficients(v, n) for v in out[2]], [coefficients(v, n) for v in out[3]])


@cache
def _compiled(substeps: int, components: tuple[sp.Expr, ...], base: sp.Expr, turns: bool) -> PhaseTick:
    function = _phase_function(substeps, components, base)
    return PhaseTick(compile_balls(function, _names, turns=turns), function, base)


def phase_tick(design: Design, turns: bool = True) -> PhaseTick | str:
    """The design's phase function, compiled once per process (with `turns`, its heading
    wraps taken modulo 2π, `balls._turn`), or why its reference has none (not a formula in
    t, or of frequencies in no whole ratios)."""
    trajectory = reference_trajectory(design)
    base = base_frequency(trajectory)
    if isinstance(base, str):
        return base
    return _compiled(design.simulation.substeps, tuple(trajectory.components[:8]), base, turns)

