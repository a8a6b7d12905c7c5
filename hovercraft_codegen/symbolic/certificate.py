"""Theorem 3: re-derive ϑ1..ϑ5 and ϑ from the exact cross terms with Young's inequality,
and evaluate the conditions ϑ_i > 0 and the ultimate bound for a design.

Every cross term is split into bilinear blocks ``xᵀ M y``; with ‖M‖ computed from
``MᵀM`` (reduced on the unit circle), ``|xᵀMy| ≤ ‖M‖(ε‖x‖² + ‖y‖²/(4ε))`` puts ε on
the tracking error (or, against a constant, on the state) exactly as the paper does.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .backstepping import error_coordinates, lyapunov_analysis
from .derived import derived
from .model import is_zero, on_unit_circle, symbols

__all__ = ["CrossTerm", "cross_terms", "Thetas", "derived_thetas", "NORMS", "EPS",
           "LAMBDA_V", "LAMBDA_W", "FV_BAR", "FW_BAR", "PARAMETERS",
           "parameter_symbols"]

EPS = sp.Symbol("epsilon", positive=True)
LAMBDA_V = sp.Symbol("lambda_max_Qv", positive=True)
LAMBDA_W = sp.Symbol("lambda_max_Qomega", positive=True)
FV_BAR = sp.Symbol("fbar_v", nonnegative=True)
FW_BAR = sp.Symbol("fbar_omega", nonnegative=True)

NORMS = ("z1", "z2", "z3", "zv", "zw")  # the entries of z in Theorem 3, in order
_RANK = {"z1": 0, "z2": 0, "z3": 0, "zv": 1, "zw": 1, "delta": 2, "fv_bar": 2, "fw_bar": 2}
# the paper bounds each sub-block of z_v on its own, with ‖z_v1‖, ‖z_v2‖ ≤ ‖z_v‖
_NORM_OF = {"zv1": "zv", "zv2": "zv"}


@dataclass(frozen=True)
class CrossTerm:
    """|left-block ᵀ M right-block| ≤ weight ‖left‖ ‖right‖."""

    left: str
    right: str
    weight: sp.Expr
    source: str


def _operator_norm(M: sp.Matrix) -> sp.Expr:
    """‖M‖₂ where the Gram matrix is constant on the unit circle: exact when it is a
    multiple of I, the Frobenius norm (an upper bound) otherwise."""
    gram = (M * M.T if M.rows <= M.cols else M.T * M).applyfunc(on_unit_circle)
    x = symbols()
    if gram.has(x.c) or gram.has(x.s):
        raise ValueError(f"the norm of {M} depends on the heading")
    scalar = gram[0, 0]
    if is_zero(gram - scalar * sp.eye(gram.rows)):
        return sp.sqrt(sp.factor(scalar))
    return sp.sqrt(sp.factor(gram.trace()))


def _blocks(expr: sp.Expr, left: dict[str, sp.Matrix], right: dict[str, sp.Matrix],
            source: str) -> list[CrossTerm]:
    """Split a bilinear `expr` into blocks; raise unless the split is exact."""
    terms, rebuilt = [], sp.Integer(0)
    for lname, lvec in left.items():
        for rname, rvec in right.items():
            M = sp.Matrix(lvec.rows, rvec.rows, lambda i, j: sp.diff(expr, lvec[i], rvec[j]))
            M = M.applyfunc(on_unit_circle)
            if M.is_zero_matrix:
                continue
            rebuilt += (lvec.T * M * rvec)[0]
            terms.append(CrossTerm(lname, rname, _operator_norm(M), source))
    if not is_zero(expr - rebuilt):
        raise ValueError(f"{source} is not bilinear in the tracking and estimation errors")
    return terms


@derived
def cross_terms() -> tuple[CrossTerm, ...]:
    """Every cross term of V̇4, from the exact Ω1, Ω2, z1ᵀRδ and the observers' V̇."""
    x, e, lyap = symbols(), error_coordinates(), lyapunov_analysis()
    tracking = {"z1": e.z1, "z2": e.z2, "z3": sp.Matrix([e.z3])}
    estimation = {"zv1": e.zv1, "zv2": e.zv2, "zw": sp.Matrix([e.zw3])}
    terms = _blocks(lyap.omega1, tracking, estimation, "Omega1")
    terms += _blocks(lyap.omega2, tracking, estimation, "Omega2")
    terms += _blocks(lyap.drift_term, {"z1": e.z1}, {"delta": x.delta}, "z1' R delta")
    # observers: d/dt z'Qz = -σ‖z‖² + 2 z'QBḟ, |2 z'QBḟ| ≤ 2 λmax(Q) ‖B‖ ‖z‖ f̄ with ‖B‖ = 1
    terms += [CrossTerm("zv", "fv_bar", 2 * LAMBDA_V, "Vc: 2 z_v' Q_v B_v fdot_v"),
              CrossTerm("zw", "fw_bar", 2 * LAMBDA_W, "z_w' Q_w z_w: 2 z_w' Q_w B_w fdot_w")]
    return tuple(terms)


@dataclass(frozen=True)
class Thetas:
    """V̇4 ≤ -Σ ϑ_i ‖z_i‖² + ϑ, symbolic in the gains, ε, λ_max(Q) and f̄."""

    theta: tuple[sp.Expr, ...]  # ϑ1..ϑ5 in the order of NORMS
    constant: sp.Expr           # ϑ


@derived
def derived_thetas() -> Thetas:
    """Apply Young's inequality to every cross term, ε on the lower-ranked side."""
    x = symbols()
    decay = {"z1": x.k1, "z2": x.k2, "z3": x.k3, "zv": x.sigma_v, "zw": x.sigma_w}
    magnitude_sq = {"delta": x.delta[0] ** 2 + x.delta[1] ** 2, "fv_bar": FV_BAR**2,
                    "fw_bar": FW_BAR**2}
    theta = dict(decay)
    constant = sp.Integer(0)
    for term in cross_terms():
        ends = (_NORM_OF.get(term.left, term.left), _NORM_OF.get(term.right, term.right))
        small, large = sorted(ends, key=_RANK.__getitem__)
        theta[small] -= term.weight * EPS
        if large in magnitude_sq:
            constant += term.weight * magnitude_sq[large] / (4 * EPS)
        else:
            theta[large] -= term.weight / (4 * EPS)
    return Thetas(tuple(sp.expand(theta[n]) for n in NORMS), sp.factor(constant))


def parameter_symbols() -> tuple[sp.Symbol, ...]:
    """The symbols ϑ_i and ϑ depend on, in the order of a design's parameter table."""
    x = symbols()
    return (x.k1, x.k2, x.k3, x.delta[0], x.delta[1], x.sigma_v, x.sigma_w, x.zeta_v, x.zeta_w,
            LAMBDA_V, LAMBDA_W, FV_BAR, FW_BAR)


PARAMETERS = tuple(str(s) for s in parameter_symbols())
