"""Backstepping controller (9)-(14) derived along the closed loop, with Ω1, Ω2 exact.

The design choices of section 5 (z1, z2 with δ, h, and the Lyapunov functions) are
the inputs; the thrust T, the error z3, the torque τ, every partial derivative and
the cross terms Ω1, Ω2 are obtained from them by differentiation and solving.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from .derived import derived
from .model import (
    U1,
    U2,
    S,
    Symbols,
    extended_observer_rhs,
    is_zero,
    on_unit_circle,
    plant_rhs,
    reference_rhs,
    solve_linear,
    symbols,
    time_derivative,
)

__all__ = ["ErrorCoordinates", "error_coordinates", "ControlLaw", "control_law",
           "LyapunovAnalysis", "lyapunov_analysis", "closed_loop_field", "nominal"]


def _dot(a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
    return (a.T * b)[0]


@dataclass(frozen=True)
class ErrorCoordinates:
    """Symbols for the tracking errors z1, z2, z3 and the scaled observer errors."""

    z1: sp.Matrix
    z2: sp.Matrix
    z3: sp.Symbol
    zv1: sp.Matrix  # σ_v² p̃
    zv2: sp.Matrix  # σ_v ṽ
    zv3: sp.Matrix  # f̃_v
    zw3: sp.Symbol  # f̃_ω

    @property
    def tracking(self) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
        return self.z1, self.z2, sp.Matrix([self.z3])

    @property
    def estimation(self) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
        return self.zv1, self.zv2, sp.Matrix([self.zw3])


@cache
def error_coordinates() -> ErrorCoordinates:
    vec = lambda name: sp.Matrix(sp.symbols(f"{name}_x {name}_y", real=True))  # noqa: E731
    return ErrorCoordinates(vec("z1"), vec("z2"), sp.Symbol("z3", real=True), vec("zv1"),
                            vec("zv2"), vec("zv3"), sp.Symbol("zw3", real=True))


def closed_loop_field(x: Symbols) -> dict[sp.Symbol, sp.Expr]:
    """True plant, observers (6)-(7) and reference, with T and τ still free."""
    return plant_rhs(x) | extended_observer_rhs(x) | reference_rhs(x)


def nominal(x: Symbols) -> dict[sp.Symbol, sp.Expr]:
    """Certainty equivalence: every estimation error set to zero (v = v̂, p̂ = p, ...)."""
    pairs = [(x.v, x.v_hat), (x.p_hat, x.p), (x.f_v, x.f_v_hat)]
    subs = {t: e for truth, est in pairs for t, e in zip(truth, est)}
    return subs | {x.f_w: x.f_w_hat, x.psi_hat: x.psi, x.w_hat: x.w}


@dataclass(frozen=True)
class ControlLaw:
    """Every term of the controller, in measured and estimated quantities only."""

    z1: sp.Matrix
    z2: sp.Matrix
    h: sp.Matrix
    T: sp.Expr
    z3: sp.Expr
    dh_dp: sp.Matrix
    dh_dpsi: sp.Matrix
    dh_dvhat: sp.Matrix
    dh_dfvhat: sp.Matrix
    h_hat_dot: sp.Matrix  # ĥ̇ with T substituted
    tau: sp.Expr

    def inputs(self) -> set[sp.Symbol]:
        return (self.T.free_symbols | self.tau.free_symbols)


@derived
def control_law() -> ControlLaw:
    """Derive T (11), z3, ĥ̇ and τ (14) from the design choices z1, z2, h."""
    x = symbols()
    R, field, ce = x.R, closed_loop_field(x), nominal(x)
    pd0, pd1, pd2 = x.pd[:3]
    z1 = x.p - pd0
    z2 = R.T * x.v_hat - R.T * pd1 + x.k1 * R.T * z1 - x.delta
    h = R.T * z1 + R.T * x.f_v_hat - R.T * pd2 + x.k1 * R.T * (x.v_hat - pd1) + x.k2 * z2
    bracket = -S * x.delta * x.w + x.T * U1 / x.m + h  # the z2 factor of V̇2 (10)
    T = solve_linear(_dot(U1, bracket), x.T)
    z3 = sp.expand(_dot(U2, bracket))
    h_hat_dot = sp.expand(time_derivative(h, field).xreplace(ce).xreplace({x.T: T}))
    z3_dot_ce = time_derivative(z3, field).xreplace(ce).xreplace({x.T: T})
    tau = solve_linear(z3_dot_ce + x.k3 * z3 + _dot(U2, z2), x.tau)
    dpsi = (h.diff(x.c) * -x.s + h.diff(x.s) * x.c)  # ∂h/∂ψ through c = cos ψ, s = sin ψ
    return ControlLaw(z1=z1, z2=z2, h=h, T=sp.expand(T), z3=z3, dh_dp=h.jacobian(x.p),
                      dh_dpsi=dpsi, dh_dvhat=h.jacobian(x.v_hat), dh_dfvhat=h.jacobian(x.f_v_hat),
                      h_hat_dot=h_hat_dot, tau=sp.expand(tau))


@dataclass(frozen=True)
class LyapunovAnalysis:
    """V̇1..V̇3 along the true closed loop, split into nominal part and cross terms."""

    V1_dot_form: bool        # V̇1 = -W1 + z1ᵀR(z2 + δ) - z1ᵀṽ
    V2_dot_form: bool        # V̇2 = -W2 + z1ᵀRδ + (u2ᵀz2) z3 + Ω1
    V3_dot_form: bool        # V̇3 = -W3 + z1ᵀRδ + Ω1 + Ω2
    omega1: sp.Expr          # in error coordinates
    omega2: sp.Expr
    omega1_arguments: bool   # Ω1 depends on z1, z2, p̃, ṽ (and ψ) only
    omega2_arguments: bool   # Ω2 depends on z3, p̃, ṽ, f̃_ω (and ψ) only
    drift_term: sp.Expr      # z1ᵀRδ in error coordinates

    @property
    def identity(self) -> bool:
        return all((self.V1_dot_form, self.V2_dot_form, self.V3_dot_form,
                    self.omega1_arguments, self.omega2_arguments))


@cache
def _coordinate_change() -> tuple[dict[sp.Symbol, sp.Expr], ...]:
    """Substitutions, applied in order, from the original state to error coordinates."""
    x, e, law = symbols(), error_coordinates(), control_law()
    estimation = {**dict(zip(x.p_hat, x.p + e.zv1 / x.sigma_v**2)),
                  **dict(zip(x.v, x.v_hat - e.zv2 / x.sigma_v)),
                  **dict(zip(x.f_v, x.f_v_hat - e.zv3)), x.f_w: x.f_w_hat - e.zw3}
    position = dict(zip(x.p, e.z1 + x.pd[0]))
    velocity = dict(zip(x.v_hat, x.R * (e.z2 + x.delta) + x.pd[1] - x.k1 * e.z1))
    h_in_z = law.h.xreplace(position).xreplace(velocity)
    rate = {x.w: (_dot(U2, h_in_z) - e.z3) / x.delta[0]}
    return estimation, position, velocity, rate


def to_error_coordinates(expr: sp.Expr) -> sp.Expr:
    """Rewrite a closed-loop expression in z1, z2, z3 and the scaled observer errors."""
    for substitution in _coordinate_change():
        expr = expr.xreplace(substitution)
    return on_unit_circle(expr)


@derived
def lyapunov_analysis() -> LyapunovAnalysis:
    """V̇1..V̇3 along the closed loop (true plant, observers, T, τ) in error coordinates.

    The tracking errors' rates ż1, ż2, ż3 are derived in the original state and then
    rewritten in (z1, z2, z3, z_v, z_ω) (a change of coordinates for δ1 ≠ 0), where
    V̇_i = Σ z_jᵀ ż_j is compact. Ω1 and Ω2 are what the estimation errors add.
    """
    x, e, law = symbols(), error_coordinates(), control_law()
    field = closed_loop_field(x)
    applied = {x.T: law.T, x.tau: law.tau}
    rates = [time_derivative(z, field).xreplace(applied).applyfunc(to_error_coordinates)
             for z in (law.z1, law.z2, sp.Matrix([law.z3]))]
    z = e.tracking
    V1_dot = _dot(z[0], rates[0])
    V2_dot = V1_dot + _dot(z[1], rates[1])
    V3_dot = V2_dot + _dot(z[2], rates[2])
    no_error = {sym: 0 for block in e.estimation for sym in block}
    omega1 = on_unit_circle(V2_dot - V2_dot.xreplace(no_error))
    omega2 = on_unit_circle(V3_dot - V3_dot.xreplace(no_error) - omega1)
    W1 = x.k1 * _dot(e.z1, e.z1)
    W2 = W1 + x.k2 * _dot(e.z2, e.z2)
    W3 = W2 + x.k3 * e.z3**2
    drift = _dot(e.z1, x.R * x.delta)
    v_err = e.zv2 / x.sigma_v
    params = {x.c, x.s, x.sigma_v, x.zeta_v, x.k1, x.k2, x.delta[0]}
    estimation_v = set(e.zv1) | set(e.zv2)
    return LyapunovAnalysis(
        V1_dot_form=is_zero(V1_dot - (-W1 + _dot(e.z1, x.R * (e.z2 + x.delta)) - _dot(e.z1, v_err))),
        V2_dot_form=is_zero(V2_dot.xreplace(no_error) - (-W2 + drift + e.z2[1] * e.z3)),
        V3_dot_form=is_zero(V3_dot.xreplace(no_error) - (-W3 + drift)),
        omega1=omega1, omega2=omega2,
        omega1_arguments=omega1.free_symbols <= set(e.z1) | set(e.z2) | estimation_v | params,
        omega2_arguments=omega2.free_symbols <= {e.z3, e.zw3} | estimation_v | params,
        drift_term=drift,
    )
