"""A design's numbers in Theorem 3: the coefficients of ϑ_i(ε) compiled from the derived
certificate, the feasible ε, the best ε and the ultimate bound."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from ..design import Design, check_argument, number
from ..symbolic.certificate import EPS, PARAMETERS, derived_thetas, parameter_symbols
from ..symbolic.derived import derived
from .lyapunov import LyapunovMatrix, lyapunov_matrix
from .values import cached_numpy_function, certificate_values

__all__ = ["Conditions", "conditions", "theta_coefficient_expressions", "feasible_eps",
           "theta_coefficients", "positive_interval", "maximise_min_theta", "ultimate_bound",
           "Certificate", "certify"]


EPS_RANGE = number(1e-9, 1e9)  # Young's ε: ϑ_i(ε) = α_i - β_i ε - γ_i/ε stays finite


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





@derived
def theta_coefficient_expressions() -> tuple[tuple[sp.Expr, sp.Expr, sp.Expr], ...]:
    """(α_i, β_i, γ_i) of ϑ_i(ε) = α_i - β_i ε - γ_i/ε, and (0, 0, -γ_0) of ϑ = γ_0/ε."""
    thetas = derived_thetas()
    rows = []
    for theta in (*thetas.theta, -thetas.constant):
        poly = sp.Poly(sp.expand(theta * EPS), EPS)
        rows.append((poly.coeff_monomial(EPS), -poly.coeff_monomial(EPS**2),
                     -poly.coeff_monomial(1)))
    return tuple(rows)


@cache
def _coefficient_function():
    """The coefficient table compiled, in the order of `parameter_symbols()`."""
    return cached_numpy_function("conditions.theta_coefficients", lambda: (
        parameter_symbols(), [list(row) for row in theta_coefficient_expressions()]))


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


@dataclass(frozen=True)
class Certificate:
    """Everything Theorem 3 needs for one design."""

    q_v: LyapunovMatrix
    q_w: LyapunovMatrix
    conditions: Conditions


def certify(design: Design, eps: float | None = None) -> Certificate:
    """Lyapunov matrices and Theorem 3's conditions for a design.

    Parameters
    ----------
    design : Design
        The design whose gains are certified.
    eps : float, optional
        Young's ε, in [1e-9, 1e9]; by default the best ε.

    Returns
    -------
    Certificate
        The observers' Lyapunov matrices and the conditions (ϑ_i, feasibility, bound).

    Raises
    ------
    DesignError
        For an `eps` out of range.
    """
    if eps is not None:
        check_argument("eps", eps, EPS_RANGE)
    q_v = lyapunov_matrix("v", design.observer.zeta_v)
    q_w = lyapunov_matrix("omega", design.observer.zeta_omega)
    eigen = [0.5, q_v.lambda_min, q_v.lambda_max, q_w.lambda_min, q_w.lambda_max]
    weights = (min(eigen), max(eigen))
    values = certificate_values(design, q_v.lambda_max, q_w.lambda_max)
    return Certificate(q_v, q_w, conditions(values, weights, eps))
