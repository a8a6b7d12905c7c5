"""The paper's printed statements, transcribed once, so they can be checked.

Nothing here is used to build the controller: these are the claims under test.
"""

from __future__ import annotations

import sympy as sp

from .model import Symbols
from .paper_data import EXPERIMENT, TABLE_2

__all__ = ["EXPERIMENT", "REMARK_1_GAIN", "TABLE_2", "matrix_A", "matrix_B", "matrix_C", "eigenvalues_A",
           "real_parts_C", "omega_1", "omega_2", "thetas", "theta_constant"]


REMARK_1_GAIN = 3  # a = b = 3: the choice of Remark 1, kept by observers (6)-(7)


def _blocks(rows: list[list[sp.Expr]], dim: int) -> sp.Matrix:
    """Block matrix with scalar entries `rows`, each times the dim×dim identity."""
    return sp.Matrix(rows) if dim == 1 else sp.kronecker_product(sp.Matrix(rows), sp.eye(dim))


def matrix_A(a: sp.Expr, dim: int) -> sp.Matrix:
    """Theorem 1's A_v (dim = 2) or A_ω (dim = 1)."""
    return _blocks([[a, -1, 0], [a, 0, -1], [1, 0, 0]], dim)


def matrix_B(dim: int) -> sp.Matrix:
    """Theorems 1-2's B_v (dim = 2) or B_ω (dim = 1)."""
    return _blocks([[0], [0], [-1]], dim)


def matrix_C(zeta: sp.Expr, dim: int) -> sp.Matrix:
    """Theorem 2's C_v (dim = 2) or C_ω (dim = 1)."""
    return _blocks([[-3, 1, 0], [-3, 0, 1], [-zeta, 0, 0]], dim)


def eigenvalues_A(a: sp.Expr) -> list[sp.Expr]:
    """Theorem 1's E = {1, (a-1)/2 ± √((a+1)(a-3))/2}."""
    root = sp.sqrt((a + 1) * (a - 3)) / 2
    return [sp.Integer(1), (a - 1) / 2 + root, (a - 1) / 2 - root]


def real_parts_C(zeta: sp.Expr) -> list[sp.Expr]:
    """Theorem 2's real parts {-1 + (1-ζ)^{1/3}, -1 - (1-ζ)^{1/3}/2} (real cube root)."""
    r = sp.real_root(1 - zeta, 3)
    return [-1 + r, -1 - r / 2]


def omega_1(x: Symbols, z1: sp.Matrix, z2: sp.Matrix, zv1: sp.Matrix, zv2: sp.Matrix) -> sp.Expr:
    """Ω1 as printed in the proof of Theorem 3."""
    sv = x.sigma_v
    return (-(z1.T * zv2)[0] / sv - (z2.T * x.R.T * (3 * zv1 + x.k1 * zv2 / sv))[0])


def omega_2(x: Symbols, z3: sp.Expr, zv1: sp.Matrix, zv2: sp.Matrix, zw3: sp.Expr) -> sp.Expr:
    """Ω2 as printed in the proof of Theorem 3."""
    sv, k1, k2 = x.sigma_v, x.k1, x.k2
    u2RT = sp.Matrix([[0, 1]]) * x.R.T
    return (-(1 + k1 * k2) / sv * z3 * (u2RT * zv2)[0]
            - (x.zeta_v * sv + 3 * k1 + 3 * k2) * z3 * (u2RT * zv1)[0]
            - z3 * x.delta[0] * zw3)


def thetas(x: Symbols, eps: sp.Expr, lam_v: sp.Expr, lam_w: sp.Expr) -> list[sp.Expr]:
    """ϑ1..ϑ5 as printed; lam_v, lam_w stand for λ_max(Q_v), λ_max(Q_ω)."""
    k1, k2, k3, sv, sw, zv = x.k1, x.k2, x.k3, x.sigma_v, x.sigma_w, x.zeta_v
    d1 = sp.Abs(x.delta[0])
    return [
        k1 - eps,
        k2 - 3 * eps - k1 * eps / sv,
        k3 - (1 + k1 * k2) * eps / sv - (zv * sv + 3 * k1 + 3 * k2) * eps - d1 * eps,
        sv - (1 + k1 * k2) / (4 * sv * eps) - (zv * sv + 3 * k1 + 3 * k2) / (4 * eps)
        - (1 + k1) / (4 * sv * eps) - 3 / (4 * eps) - 2 * lam_v * eps,
        sw - 2 * lam_w * eps - d1 / (4 * eps),
    ]


def theta_constant(x: Symbols, eps: sp.Expr, lam_v: sp.Expr, lam_w: sp.Expr,
                   fv_bar: sp.Expr, fw_bar: sp.Expr) -> sp.Expr:
    """ϑ as printed."""
    delta_sq = x.delta[0] ** 2 + x.delta[1] ** 2
    return (delta_sq + 2 * lam_v * fv_bar**2 + 2 * lam_w * fw_bar**2) / (4 * eps)
