"""Theorem 3: re-derive ϑ1..ϑ5 and ϑ from the exact cross terms with Young's inequality,
and evaluate the conditions ϑ_i > 0 and the ultimate bound for a design.

Every cross term is split into bilinear blocks ``xᵀ M y``; with ‖M‖ computed from
``MᵀM`` (reduced on the unit circle), ``|xᵀMy| ≤ ‖M‖(ε‖x‖² + ‖y‖²/(4ε))`` puts ε on
the tracking error (or, against a constant, on the state) exactly as the paper does.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from .backstepping import error_coordinates, lyapunov_analysis
from .model import is_zero, on_unit_circle, symbols

__all__ = ["CrossTerm", "cross_terms", "Thetas", "derived_thetas", "NORMS", "EPS", "feasible_eps",
           "LAMBDA_V", "LAMBDA_W", "FV_BAR", "FW_BAR", "Conditions", "conditions"]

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


@cache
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


@cache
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


# --- a design's conditions --------------------------------------------------

@dataclass(frozen=True)
class Conditions:
    """Theorem 3's conditions for numeric gains."""

    eps: float
    theta: tuple[float, ...]
    theta_constant: float
    feasible: bool
    eps_interval: tuple[float, float] | None
    best_eps: float
    best_min_theta: float
    ultimate_bound: float | None        # follows from V4's sublevel sets, at eps
    best_ultimate_bound: float | None   # smallest over the feasible ε
    paper_bound: float | None           # (ϑ/ϑ_min)^½ at eps, as printed
    v4_weights: tuple[float, float]     # smallest and largest weight of V4's quadratic form


PARAMETERS = ("k1", "k2", "k3", "delta_1", "delta_2", "sigma_v", "sigma_omega", "zeta_v",
              "zeta_omega", "lambda_max_Qv", "lambda_max_Qomega", "fbar_v", "fbar_omega")


@cache
def _coefficient_function():
    """Compiled (α_i, β_i, γ_i) of ϑ_i(ε) = α_i - β_i ε - γ_i/ε, and of ϑ = γ_0/ε."""
    x, thetas = symbols(), derived_thetas()
    rows = []
    for theta in (*thetas.theta, -thetas.constant):
        poly = sp.Poly(sp.expand(theta * EPS), EPS)
        rows.append([poly.coeff_monomial(EPS), -poly.coeff_monomial(EPS**2),
                     -poly.coeff_monomial(1)])
    params = [x.k1, x.k2, x.k3, x.delta[0], x.delta[1], x.sigma_v, x.sigma_w, x.zeta_v,
              x.zeta_w, LAMBDA_V, LAMBDA_W, FV_BAR, FW_BAR]
    assert [str(p) for p in params] == list(PARAMETERS)
    return sp.lambdify(params, rows, modules="numpy")


def _table(values: dict[str, np.ndarray | float]) -> np.ndarray:
    """The coefficient table (6, 3) or, for arrays of parameters, (6, 3, n)."""
    raw = _coefficient_function()(*(values[name] for name in PARAMETERS))
    shape = np.broadcast_shapes(*(np.shape(values[name]) for name in PARAMETERS))
    return np.array([[np.broadcast_to(np.asarray(v, float), shape) for v in row] for row in raw])


def theta_coefficients(values: dict[str, float]) -> tuple[np.ndarray, float]:
    """(α_i, β_i, γ_i) for i = 1..5, with ϑ_i(ε) = α_i - β_i ε - γ_i/ε, and γ with ϑ = γ/ε."""
    table = _table(values)
    return table[:5], float(table[5, 2])


def feasible_eps(values: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """For arrays of parameters: the interval of ε making every ϑ_i > 0, as (low, high)
    with low ≥ high where there is none (the vectorised `positive_interval`)."""
    alpha, beta, gamma = _table(values)[:5].transpose(1, 0, 2)   # each (5, n)
    disc = alpha**2 - 4 * beta * gamma
    ok = (disc > 0) & (alpha > 0)
    root = np.sqrt(np.where(ok, disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        low = np.where(beta > 0, (alpha - root) / (2 * beta), gamma / alpha)
        high = np.where(beta > 0, (alpha + root) / (2 * beta), np.inf)
    low = np.where(ok | (beta == 0) & (alpha > 0), low, np.inf).max(axis=0)
    return low, np.where(ok | (beta == 0) & (alpha > 0), high, -np.inf).min(axis=0)


def positive_interval(alpha: float, beta: float, gamma: float) -> tuple[float, float] | None:
    """{ε > 0 : α - βε - γ/ε > 0} (an interval since β, γ ≥ 0), or None when empty."""
    if beta < 0 or gamma < 0:
        raise ValueError("Young's inequality gives nonnegative β and γ")
    if beta == 0:
        if alpha <= 0:
            return None
        return (gamma / alpha, np.inf)
    disc = alpha**2 - 4 * beta * gamma
    if disc <= 0 or alpha <= 0:
        return None
    root = np.sqrt(disc)
    return ((alpha - root) / (2 * beta), (alpha + root) / (2 * beta))


def _intersect(intervals: list[tuple[float, float] | None]) -> tuple[float, float] | None:
    if any(i is None for i in intervals):
        return None
    low, high = max(i[0] for i in intervals), min(i[1] for i in intervals)
    return (low, high) if low < high else None


def _theta_at(coeffs: np.ndarray, eps: float) -> np.ndarray:
    return coeffs[:, 0] - coeffs[:, 1] * eps - coeffs[:, 2] / eps


def maximise_min_theta(coeffs: np.ndarray) -> float:
    """The ε > 0 maximising min ϑ_i(ε); each ϑ_i is concave, so the optimum is a
    stationary point of one ϑ_i or a crossing of two, and all are enumerated."""
    alpha, beta, gamma = coeffs.T
    candidates = [np.sqrt(g / b) for b, g in zip(beta, gamma) if b > 0 and g > 0]
    for i in range(len(coeffs)):
        for j in range(i + 1, len(coeffs)):
            # (β_i - β_j) ε² - (α_i - α_j) ε + (γ_i - γ_j) = 0
            roots = np.roots([beta[i] - beta[j], -(alpha[i] - alpha[j]), gamma[i] - gamma[j]])
            candidates += [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and r.real > 0]
    if not candidates:
        raise ValueError("min ϑ_i has no maximiser over ε > 0")
    return max(candidates, key=lambda eps: _theta_at(coeffs, eps).min())


def ultimate_bound(coeffs: np.ndarray, constant: float, eps: float,
                   weights: tuple[float, float]) -> tuple[float, float] | None:
    """(bound that follows from V4, the printed (ϑ/ϑ_min)^½) at ε, or None if some ϑ_i ≤ 0.

    V̇4 < 0 outside the ball ‖z‖ ≤ r = (ϑ/ϑ_min)^½. The smallest sublevel set of V4 that
    contains that ball is {V4 ≤ w_max r²}, and in it ‖z‖ ≤ r (w_max / w_min)^½.
    """
    theta_min = _theta_at(coeffs, eps).min()
    if theta_min <= 0:
        return None
    radius = np.sqrt(constant / eps / theta_min)
    return float(radius * np.sqrt(weights[1] / weights[0])), float(radius)


def conditions(values: dict[str, float], weights: tuple[float, float],
               eps: float | None = None) -> Conditions:
    """Theorem 3's conditions at ε (default: the ε maximising min ϑ_i)."""
    coeffs, gamma = theta_coefficients(values)
    interval = _intersect([positive_interval(*row) for row in coeffs])
    best = maximise_min_theta(coeffs)
    eps = best if eps is None else eps
    at_eps = ultimate_bound(coeffs, gamma, eps, weights)
    best_bound = None
    if interval is not None:
        from scipy.optimize import minimize_scalar

        low, high = interval
        high = min(high, low * 1e6) if np.isinf(high) else high
        objective = lambda e: np.log(ultimate_bound(coeffs, gamma, e, weights)[0])  # noqa: E731
        inner = (low + (high - low) * 1e-9, high - (high - low) * 1e-9)
        found = minimize_scalar(objective, bounds=inner, method="bounded",
                                options={"xatol": 1e-12 * high})
        best_bound = float(np.exp(found.fun))
    return Conditions(
        eps=float(eps), theta=tuple(float(t) for t in _theta_at(coeffs, eps)),
        theta_constant=gamma / eps, feasible=interval is not None,
        eps_interval=None if interval is None else (float(interval[0]), float(interval[1])),
        best_eps=float(best), best_min_theta=float(_theta_at(coeffs, best).min()),
        ultimate_bound=None if at_eps is None else at_eps[0], best_ultimate_bound=best_bound,
        paper_bound=None if at_eps is None else at_eps[1], v4_weights=weights)
