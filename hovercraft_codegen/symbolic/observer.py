"""Observer error dynamics, spectra and Lyapunov matrices (Theorems 1-2, Remark 1).

The error dynamics are derived from the plant and observer vector fields of
:mod:`model`; the paper's matrices are only compared against, never used.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import paper
from .derived import derived
from .model import extended_observer_rhs, is_zero, observer_rhs, plant_rhs, symbols, time_derivative

__all__ = ["Channel", "ErrorDynamics", "channel", "error_dynamics", "lyapunov_closed_form",
           "routh_hurwitz_interval", "LAMBDA", "ramp_equilibrium_norm"]

LAMBDA = sp.Symbol("lambda")


@dataclass(frozen=True)
class Channel:
    """One observer: linear (dim 2) or angular (dim 1)."""

    name: str
    dim: int
    estimates: tuple[sp.Matrix, sp.Matrix, sp.Matrix]
    truths: tuple[sp.Matrix, sp.Matrix, sp.Matrix]
    sigma: sp.Symbol
    zeta: sp.Symbol
    gain: sp.Symbol  # a or b of Theorem 1
    f_dot: sp.Matrix


def channel(name: str) -> Channel:
    """The channel "v" (p, v, f_v) or "omega" (ψ, ω, f_ω)."""
    x = symbols()
    if name == "v":
        return Channel("v", 2, (x.p_hat, x.v_hat, x.f_v_hat), (x.p, x.v, x.f_v),
                       x.sigma_v, x.zeta_v, x.a, x.f_v_dot)
    if name == "omega":
        m = sp.Matrix
        return Channel("omega", 1, (m([x.psi_hat]), m([x.w_hat]), m([x.f_w_hat])),
                       (m([x.psi]), m([x.w]), m([x.f_w])), x.sigma_w, x.zeta_w, x.b,
                       m([x.f_w_dot]))
    raise ValueError(f"unknown observer channel {name!r}; expected 'v' or 'omega'")


@dataclass(frozen=True)
class ErrorDynamics:
    """ż = drift z + input ḟ with z = [σ² x̃1; σ x̃2; x̃3]."""

    drift: sp.Matrix
    input: sp.Matrix
    affine: bool  # the derived ż has no other term


def _scaled_errors(ch: Channel) -> list[sp.Matrix]:
    sigma = ch.sigma
    return [sigma**2 * (ch.estimates[0] - ch.truths[0]), sigma * (ch.estimates[1] - ch.truths[1]),
            ch.estimates[2] - ch.truths[2]]


@derived
def error_dynamics(name: str, theorem: int) -> ErrorDynamics:
    """Derive the error dynamics of observer (3)-(4) (theorem 1) or (6)-(7) (theorem 2)."""
    x = symbols()
    ch = channel(name)
    observers = (observer_rhs(x, a=x.a, b=x.b, zeta_v=1, zeta_w=1) if theorem == 1
                 else extended_observer_rhs(x))
    field = plant_rhs(x) | observers
    z_expr = sp.Matrix.vstack(*_scaled_errors(ch))
    z_dot = time_derivative(z_expr, field)
    z = sp.Matrix(sp.symbols(f"z_{name}0:{3 * ch.dim}", real=True))
    to_z = {}
    for k, (est, truth) in enumerate(zip(ch.estimates, ch.truths)):
        block = z[k * ch.dim:(k + 1) * ch.dim, 0]
        to_z |= dict(zip(est, truth + block / ch.sigma ** (2 - k)))
    z_dot = sp.expand(z_dot.xreplace(to_z))
    drift, inputs = z_dot.jacobian(z), z_dot.jacobian(ch.f_dot)
    residual = z_dot - drift * z - inputs * ch.f_dot
    constant = not (drift.free_symbols | inputs.free_symbols) - {ch.sigma, ch.gain, ch.zeta}
    return ErrorDynamics(drift, inputs, bool(is_zero(residual) and constant))


def matches_theorem(name: str, theorem: int) -> bool:
    """The derived error dynamics equal the paper's ż = -σAz + Bḟ or ż = σCz + Bḟ."""
    ch = channel(name)
    derived = error_dynamics(name, theorem)
    claimed = (-ch.sigma * paper.matrix_A(ch.gain, ch.dim) if theorem == 1
               else ch.sigma * paper.matrix_C(ch.zeta, ch.dim))
    return (derived.affine and is_zero(derived.drift - claimed)
            and is_zero(derived.input - paper.matrix_B(ch.dim)))


@derived
def scalar_matrix(name: str, theorem: int) -> sp.Matrix:
    """The 3×3 scalar pattern of the derived drift divided by ±σ (A for 1, C for 2)."""
    ch = channel(name)
    drift = error_dynamics(name, theorem).drift
    pattern = drift[::ch.dim, ::ch.dim]
    return (-pattern / ch.sigma if theorem == 1 else pattern / ch.sigma).applyfunc(sp.cancel)


def routh_hurwitz_interval(poly: sp.Poly, var: sp.Symbol) -> sp.Set:
    """Set of `var` for which the monic cubic `poly` (in λ) is Hurwitz (Routh–Hurwitz)."""
    real = sp.Symbol(var.name, real=True)  # drop sign assumptions so no condition is implied
    lead, a2, a1, a0 = (c.subs(var, real) for c in poly.all_coeffs())
    if lead != 1 or poly.degree() != 3:
        raise ValueError(f"expected a monic cubic, found {poly.as_expr()}")
    conditions = [a2 > 0, a1 > 0, a0 > 0, a2 * a1 - a0 > 0]
    conditions = [c for c in conditions if c is not sp.true]
    if any(c is sp.false for c in conditions):
        return sp.EmptySet
    return sp.reduce_inequalities(conditions, [real]).as_set()


@derived
def lyapunov_closed_form() -> sp.Matrix:
    """Q(ζ) solving Cᵀ Q + Q C = -I for the scalar 3×3 C(ζ) of Theorem 2."""
    zeta = symbols().zeta_w
    q = sp.symbols("q0:6")
    Q = sp.Matrix([[q[0], q[1], q[2]], [q[1], q[3], q[4]], [q[2], q[4], q[5]]])
    C = paper.matrix_C(zeta, 1)
    equations = list(C.T * Q + Q * C + sp.eye(3))
    (solution,) = sp.linsolve(equations, q)
    return Q.subs(dict(zip(q, solution))).applyfunc(sp.factor)


def ramp_equilibrium_norm(drift_over_sigma: sp.Matrix, inputs: sp.Matrix) -> sp.Expr:
    """‖z*‖·σ/f̄ for a ramp disturbance (constant ḟ = f̄ e1): z* = -(σM)⁻¹ B ḟ."""
    z_star = -drift_over_sigma.inv() * inputs[:, 0]
    return sp.sqrt(sp.simplify((z_star.T * z_star)[0]))
