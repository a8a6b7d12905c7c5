"""The closed tick along a torus of the quasi-periodic flight, as one function of the phase.

For the torus X̃(φ) = c₀ + Σ_m (a_m cos mφ + b_m sin mφ) + τφ (τ the whole turns per lap of
each heading) and the reference r(φ/ω) (ω = 2π / lap): the SX of `balls`' closed tick and
its Jacobian (the certificate's and the C's) composed with both, at an offset δ from the
torus, giving X̃(φ), the reference row, d(φ, δ) = F(X̃(φ) + δ, φ) − X̃(φ + νh) (the defect
at δ = 0) and ∂F/∂x (X̃(φ) + δ, φ), compiled once into straight-line Python over balls.
Walked over Taylor series in φ (arb_series), it gives their Taylor coefficients in φ,
enclosed over a ball of phases and of offsets.
"""

from __future__ import annotations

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

__all__ = ["HARMONICS", "PhaseTick", "phase_tick", "basis", "coefficients"]

HARMONICS = 20  # of the phase, per component of the torus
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


def _reference(components: Sequence[sp.Expr], t: ca.SX) -> ca.SX:
    """(p_d, ṗ_d, p̈_d, p⃛_d) of the trajectory's expressions in CasADi, at t."""
    function = sp.lambdify([T], list(components), modules=[_CASADI])
    return ca.vertcat(*(ca.SX(v) if isinstance(v, (int, float)) else v for v in function(t)))


def _torus_sx(phi: ca.SX, c: ca.SX) -> ca.SX:
    coefficients = ca.reshape(c[:COEFFICIENTS], 2 * HARMONICS + 1, CORE)
    return (ca.mtimes(basis(phi), coefficients) + phi * c[COEFFICIENTS:].T).T


def _names(which: int, index: int) -> str:
    if which == 0:
        return "φ"
    if which == 1:
        return f"the torus's coefficient {index}"
    if index >= PARAMETERS + 2:
        return f"the offset δ of core[{index - PARAMETERS - 2}]"
    return ("ω", "νh")[index - PARAMETERS] if index >= PARAMETERS else _input_name(2, index)


@cache
def _phase_function(substeps: int, components: tuple[sp.Expr, ...]) -> ca.Function:
    """(φ, coefficients ‖ τ, params ‖ (ω, νh) ‖ δ) → (X̃(φ), r, d(φ, δ), ∂F/∂x column-major)."""
    phi, c = ca.SX.sym("phi"), ca.SX.sym("c", COEFFICIENTS + CORE)
    rest = ca.SX.sym("p", PARAMETERS + 2 + CORE)
    params, omega, step = rest[:PARAMETERS], rest[PARAMETERS], rest[PARAMETERS + 1]
    row = ca.vertcat(_reference(components, phi / omega), LINK["measured"])
    here = _torus_sx(phi, c)
    after, jacobian = _closed(substeps)[1](here + rest[PARAMETERS + 2:], row, params)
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
    """The phase function in balls and in floats (CasADi)."""

    balls: BALL
    floats: ca.Function

    def taylor(self, phi: arb, torus: Sequence[arb], rest: Sequence[arb], offset: Sequence[arb],
               n: int) -> tuple[list[list[arb]], list[list[arb]]]:
        """The first n Taylor coefficients in φ of d and of ∂F/∂x (column-major), entry by
        entry, about every phase of the ball φ and every offset of the balls δ (so that the
        n-th, over a cell, bounds the Taylor remainder)."""
        with terms(n):
            out = self.balls([arb_series([phi, 1])], torus, [*rest, *offset])
        return ([coefficients(v, n) for v in out[2]], [coefficients(v, n) for v in out[3]])


@cache
def _compiled(substeps: int, components: tuple[sp.Expr, ...], turns: bool) -> PhaseTick:
    function = _phase_function(substeps, components)
    return PhaseTick(compile_balls(function, _names, turns=turns), function)


def phase_tick(design: Design, turns: bool = True) -> PhaseTick | None:
    """The design's phase function, compiled once per process (with `turns`, its heading
    wraps taken modulo 2π, `balls._turn`); None when its reference is not a formula in t
    (waypoints)."""
    components = getattr(reference_trajectory(design), "components", None)
    if components is None:
        return None
    return _compiled(design.simulation.substeps, tuple(components[:8]), turns)

