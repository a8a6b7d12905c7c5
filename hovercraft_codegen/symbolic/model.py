"""Symbolic hovercraft model (1)-(2) and extended-state observers (3)-(4), (6)-(7).

The heading enters only through ``c = cos ψ`` and ``s = sin ψ``, with
``ċ = -s ω`` and ``ṡ = c ω``; identities are decided by polynomial reduction modulo
``c² + s² - 1``, which is exact and fast where trigonometric simplification is not.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from ..layout import Struct

__all__ = ["Symbols", "symbols", "field_symbols", "rotation", "S", "U1", "U2", "time_derivative",
           "on_unit_circle", "is_zero", "solve_linear", "plant_rhs", "observer_rhs",
           "extended_observer_rhs", "REFERENCE_ORDER"]

REFERENCE_ORDER = 5  # p_d and its derivatives up to the fourth

S = sp.Matrix([[0, -1], [1, 0]])
U1 = sp.Matrix([1, 0])
U2 = sp.Matrix([0, 1])


def _vec(name: str) -> sp.Matrix:
    return sp.Matrix(sp.symbols(f"{name}_x {name}_y", real=True))


@dataclass(frozen=True)
class Symbols:
    """Every symbol of the model, observers, controller and reference."""

    # parameters and gains
    m: sp.Symbol
    J: sp.Symbol
    k1: sp.Symbol
    k2: sp.Symbol
    k3: sp.Symbol
    delta: sp.Matrix
    sigma_v: sp.Symbol
    sigma_w: sp.Symbol
    zeta_v: sp.Symbol
    zeta_w: sp.Symbol
    a: sp.Symbol
    b: sp.Symbol
    # plant state, inputs, disturbances
    p: sp.Matrix
    psi: sp.Symbol
    c: sp.Symbol
    s: sp.Symbol
    v: sp.Matrix
    w: sp.Symbol
    T: sp.Symbol
    tau: sp.Symbol
    f_v: sp.Matrix
    f_w: sp.Symbol
    f_v_dot: sp.Matrix
    f_w_dot: sp.Symbol
    # observer state
    p_hat: sp.Matrix
    v_hat: sp.Matrix
    f_v_hat: sp.Matrix
    psi_hat: sp.Symbol
    w_hat: sp.Symbol
    f_w_hat: sp.Symbol
    # reference p_d and its derivatives
    pd: tuple[sp.Matrix, ...]

    @property
    def R(self) -> sp.Matrix:
        return rotation(self.c, self.s)


@cache
def symbols() -> Symbols:
    """The one set of symbols shared by every derivation."""
    positive = dict(positive=True)
    return Symbols(
        m=sp.Symbol("m", **positive), J=sp.Symbol("J", **positive),
        k1=sp.Symbol("k1", **positive), k2=sp.Symbol("k2", **positive),
        k3=sp.Symbol("k3", **positive),
        delta=sp.Matrix(sp.symbols("delta_1 delta_2", real=True, nonzero=True)),
        sigma_v=sp.Symbol("sigma_v", **positive), sigma_w=sp.Symbol("sigma_omega", **positive),
        zeta_v=sp.Symbol("zeta_v", **positive), zeta_w=sp.Symbol("zeta_omega", **positive),
        a=sp.Symbol("a", **positive), b=sp.Symbol("b", **positive),
        p=_vec("p"), psi=sp.Symbol("psi", real=True),
        c=sp.Symbol("c", real=True), s=sp.Symbol("s", real=True),
        v=_vec("v"), w=sp.Symbol("omega", real=True),
        T=sp.Symbol("T", real=True), tau=sp.Symbol("tau", real=True),
        f_v=_vec("f_v"), f_w=sp.Symbol("f_omega", real=True),
        f_v_dot=_vec("fdot_v"), f_w_dot=sp.Symbol("fdot_omega", real=True),
        p_hat=_vec("phat"), v_hat=_vec("vhat"), f_v_hat=_vec("fhat_v"),
        psi_hat=sp.Symbol("psihat", real=True), w_hat=sp.Symbol("omegahat", real=True),
        f_w_hat=sp.Symbol("fhat_omega", real=True),
        pd=tuple(_vec(f"pd{k}") for k in range(REFERENCE_ORDER)),
    )


def field_symbols(struct: Struct) -> list[sp.Symbol]:
    """The symbols held by the reals of a struct of the C layout, in storage order."""
    x, found = symbols(), []
    for field in struct.fields:
        name, _, index = field.symbol.partition("[")
        value = getattr(x, name)
        if index:
            value = value[int(index.rstrip("]"))]
        reals = list(value) if isinstance(value, sp.MatrixBase) else [value]
        if len(reals) != field.width:
            raise ValueError(f"{struct.name}.{field.name}: {field.symbol} holds {len(reals)} "
                             f"values, the field {field.width}")
        found += reals
    return found


def rotation(c: sp.Expr, s: sp.Expr) -> sp.Matrix:
    """R(ψ), body to inertial, from c = cos ψ and s = sin ψ."""
    return sp.Matrix([[c, -s], [s, c]])


def plant_rhs(x: Symbols) -> dict[sp.Symbol, sp.Expr]:
    """Plant (1)-(2) as a vector field over the state symbols (heading as ψ, c and s)."""
    v_dot = x.T * x.R * U1 / x.m + x.f_v
    field = {x.psi: x.w, x.c: -x.s * x.w, x.s: x.c * x.w, x.w: x.tau / x.J + x.f_w}
    field |= _pairs(x.p, x.v) | _pairs(x.v, v_dot) | _pairs(x.f_v, x.f_v_dot)
    field[x.f_w] = x.f_w_dot
    return field


def observer_rhs(x: Symbols, *, a: sp.Expr, b: sp.Expr, zeta_v: sp.Expr,
                 zeta_w: sp.Expr) -> dict[sp.Symbol, sp.Expr]:
    """Observers (3)-(4) (ζ = 1) and (6)-(7) (a = b = 3) in one form.

    Inputs are the measured p, ψ, the applied T, τ; the heading of the thrust
    direction is the measured one, R(ψ).
    """
    p_err = x.p_hat - x.p
    psi_err = x.psi_hat - x.psi
    sv, sw = x.sigma_v, x.sigma_w
    field = _pairs(x.p_hat, -a * sv * p_err + x.v_hat)
    field |= _pairs(x.v_hat, -a * sv**2 * p_err + x.f_v_hat + x.T * x.R * U1 / x.m)
    field |= _pairs(x.f_v_hat, -zeta_v * sv**3 * p_err)
    field[x.psi_hat] = -b * sw * psi_err + x.w_hat
    field[x.w_hat] = -b * sw**2 * psi_err + x.f_w_hat + x.tau / x.J
    field[x.f_w_hat] = -zeta_w * sw**3 * psi_err
    return field


def extended_observer_rhs(x: Symbols) -> dict[sp.Symbol, sp.Expr]:
    """Observers (6)-(7), the controller's: a = b = 3, ζ_v and ζ_ω free."""
    return observer_rhs(x, a=3, b=3, zeta_v=x.zeta_v, zeta_w=x.zeta_w)


def reference_rhs(x: Symbols) -> dict[sp.Symbol, sp.Expr]:
    """d/dt p_d^(k) = p_d^(k+1) for the derivatives the controller uses."""
    field: dict[sp.Symbol, sp.Expr] = {}
    for lower, higher in zip(x.pd, x.pd[1:]):
        field |= _pairs(lower, higher)
    return field


def _pairs(state: sp.Matrix, rate: sp.Matrix) -> dict[sp.Symbol, sp.Expr]:
    return dict(zip(state, rate))


def time_derivative(expr: sp.Expr | sp.Matrix, field: dict[sp.Symbol, sp.Expr]) -> sp.Expr:
    """Lie derivative of `expr` along `field` (symbols absent from `field` are constant)."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda e: time_derivative(e, field))
    return sp.Add(*(sp.diff(expr, sym) * rate for sym, rate in field.items() if expr.has(sym)))


def solve_linear(expr: sp.Expr, unknown: sp.Symbol) -> sp.Expr:
    """The root of `expr`, affine in `unknown` with a nonzero coefficient."""
    slope = sp.diff(expr, unknown)
    if slope.has(unknown) or slope == 0:
        raise ValueError(f"{expr} is not affine in {unknown}")
    return sp.expand(-expr.subs(unknown, 0) / slope)


def on_unit_circle(expr: sp.Expr) -> sp.Expr:
    """Canonical form of `expr` modulo c² + s² = 1 (no s² left in the numerator)."""
    x = symbols()
    numerator, denominator = sp.fraction(sp.together(sp.expand(expr)))
    circle = sp.Poly(x.s**2 + x.c**2 - 1, x.s)
    remainder = sp.Poly(sp.expand(numerator), x.s).rem(circle).as_expr()
    return sp.expand(remainder) / denominator


def is_zero(expr: sp.Expr | sp.Matrix) -> bool:
    """Exact zero test for rational expressions in c, s (with c² + s² = 1)."""
    if isinstance(expr, sp.MatrixBase):
        return all(is_zero(e) for e in expr)
    return on_unit_circle(expr) == 0
