"""The closed tick along a torus of the quasi-periodic flight, as one function of the phase.

For the torus X̃(φ) = c₀ + Σ_m (a_m cos mφ + b_m sin mφ) + τφ (τ the whole turns per lap of
each heading) and the reference r(φ/ω) (ω = 2π / lap): the SX of `balls`' closed tick (the
certificate's and the C's) composed with both, giving X̃(φ), the reference row, the defect
d(φ) = F(X̃(φ), φ) − X̃(φ + νh) and its first two derivatives in φ (CasADi's forward
derivatives of the same SX), compiled once into straight-line Python over balls.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np
import sympy as sp
from flint import arb

from ...analysis.trajectory import reference_trajectory
from ...design import Design
from ...symbolic.expression import T
from ..analysed_loops import CORE, LINK, PARAMETERS
from .balls import BALL, _closed, _input_name, compile_balls

__all__ = ["HARMONICS", "PhaseTick", "phase_tick", "basis"]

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
    return ("ω", "νh")[index - PARAMETERS] if index >= PARAMETERS else \
        _input_name(2, index)


@cache
def _phase_function(substeps: int, components: tuple[sp.Expr, ...]) -> ca.Function:
    """(φ, coefficients ‖ τ, params ‖ (ω, νh)) → (X̃(φ), r, d, d′, d″)."""
    phi, c = ca.SX.sym("phi"), ca.SX.sym("c", COEFFICIENTS + CORE)
    rest = ca.SX.sym("p", PARAMETERS + 2)
    params, omega, step = rest[:PARAMETERS], rest[-2], rest[-1]
    row = ca.vertcat(_reference(components, phi / omega), LINK["measured"])
    here = _torus_sx(phi, c)
    defect = _closed(substeps)[0](here, row, params) - _torus_sx(phi + step, c)
    first = ca.jtimes(defect, phi, ca.SX(1))
    second = ca.jtimes(first, phi, ca.SX(1))
    return ca.Function("phase_tick", [phi, c, rest], [here, row, defect, first, second])


@dataclass(frozen=True)
class PhaseTick:
    """The phase function in balls and in floats (CasADi)."""

    balls: BALL
    centre: BALL
    floats: ca.Function

    def along(self, phi: arb, coefficients: Sequence[arb], rest: Sequence[arb]) -> list[list[arb]]:
        """[X̃(φ), r, d, d′, d″] enclosed over the ball φ."""
        return self.balls([phi], coefficients, rest)

    def at(self, phi: arb, coefficients: Sequence[arb], rest: Sequence[arb]) -> list[list[arb]]:
        """[X̃(φ), r, d, d′] enclosed over the ball φ (without d″: cheaper)."""
        return self.centre([phi], coefficients, rest)


@cache
def _compiled(substeps: int, components: tuple[sp.Expr, ...]) -> PhaseTick:
    function = _phase_function(substeps, components)
    inputs = [ca.SX.sym("phi"), ca.SX.sym("c", function.nnz_in(1)), ca.SX.sym("p", function.nnz_in(2))]
    centre = ca.Function("phase_centre", inputs, function(*inputs)[:4])
    return PhaseTick(compile_balls(function, _names, turns=True),
                     compile_balls(centre, _names, turns=True), function)


def phase_tick(design: Design) -> PhaseTick | None:
    """The design's phase function, compiled once per process; None when its reference is
    not a formula in t (waypoints)."""
    components = getattr(reference_trajectory(design), "components", None)
    if components is None:
        return None
    return _compiled(design.simulation.substeps, tuple(components[:8]))

