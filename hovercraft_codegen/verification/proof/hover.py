"""The proof for a constant reference (a hover): the fixed point, its neutral pair, and the
contraction transverse to them.

The hover's steady flights come in a family (turned about the point), so its fixed point
is not isolated. With δ along the body's x axis the loop is symmetric under the mirror
about the line through the point along x (y ↦ 2c_y − y, v_y, ψ, ω and their estimates
negated); the mirror's fixed subspace (p_x, v_x, p̂_x, v̂_x, f̂_vx; the rest at their
mirror values) is invariant and holds one member of the family, isolated there. Krawczyk
proves it exists and is unique in a box of that subspace, then the tick's Jacobian on the
fixed point's enclosure has an invariant plane near the double multiplier 1 (the turn and
the spin, a Jordan pair), proved by Krawczyk on its Riccati equation, and on the 13
transverse directions ρ²P − BᵀPB ≻ 0 by Cholesky in balls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from flint import arb, arb_mat
from scipy.linalg import solve_discrete_lyapunov

from ..analysed_loops import CORE
from .balls import Tick, Undecided, ball_matrix, balls, precision, to_float, upper, widest
from .linear import block, contraction, identity, invariant_pair, spectral_radius
from .result import Step

__all__ = ["FREE", "MIRROR_ODD", "fixed_point_steps", "mirrored", "RHO_SHARE"]

FREE = (0, 2, 6, 8, 10)              # p_x, v_x, p̂_x, v̂_x, f̂_vx: kept by the mirror
POSITIONS_Y = (1, 7)                 # p_y, p̂_y: mirrored about the point's y
MIRROR_ODD = (3, 4, 5, 9, 11, 12, 13, 14)  # v_y, ψ, ω, v̂_y, f̂_vy, ψ̂, ω̂, f̂_ω: negated
RHO_SHARE = 1e-3                     # ρ = s + RHO_SHARE (1 − s), s the floating spectral radius
NEWTON = 12


def mirrored(x: np.ndarray, centre_y: float) -> np.ndarray:
    """The mirror image of a core state."""
    m = np.array(x, dtype=float)
    m[list(POSITIONS_Y)] = 2 * centre_y - m[list(POSITIONS_Y)]
    m[list(MIRROR_ODD)] *= -1
    return m


class _Subspace:
    """The closed tick on the mirror's fixed subspace, in floats and in balls."""

    def __init__(self, tick: Tick, r: np.ndarray, params: np.ndarray, delta_x: float):
        self.tick, self.r, self.params = tick, r, params
        self.centre_y = float(r[1])
        self.rest_x = float(r[0]) + delta_x  # p_x at rest (ψ = 0): the point p + R(ψ)δ on the reference

    def embed(self, u: Sequence) -> list:
        full: list = [arb(0)] * CORE
        for i in POSITIONS_Y:
            full[i] = arb(self.centre_y)
        for i, value in zip(FREE, u):
            full[i] = value if isinstance(value, arb) else arb(float(value))
        return full

    def floats(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """G(u) − u and ∂G/∂u − I in floating point."""
        full = to_float(self.embed(u))
        nxt, jac = self.tick.floats(full, self.r, self.params)
        return nxt[list(FREE)] - u, jac[np.ix_(FREE, FREE)] - np.eye(len(FREE))

    def newton(self, u: np.ndarray) -> np.ndarray:
        for _ in range(NEWTON):
            g, slope = self.floats(u)
            u = u - np.linalg.solve(slope, g)
        return u

    def krawczyk(self, centre: list[arb], box: list[arb]) -> list[arb]:
        """K(U) = ũ − C (G(ũ) − ũ) + (I − C (DG(U) − I)) (U − ũ), C from the midpoints."""
        rb, pb = balls(self.r), balls(self.params)
        value = self.tick.value(self.embed(centre), rb, pb)[0]
        slope = block(self.tick.balls(self.embed(box), rb, pb)[1], FREE, FREE) - identity(len(FREE))
        inverse = ball_matrix(np.linalg.inv(to_float(slope)))
        residual = arb_mat([[value[i] - c] for i, c in zip(FREE, centre)])
        spread = arb_mat([[b - c] for b, c in zip(box, centre)])
        k = arb_mat([[c] for c in centre]) - inverse * residual + \
            (identity(len(FREE)) - inverse * slope) * spread
        return [k[i, 0] for i in range(len(FREE))]


def _fixed_point(space: _Subspace, radius: float) -> tuple[Step, list[arb] | None]:
    """Existence and uniqueness in ũ ± radius (Krawczyk), then the box refined."""
    centre = space.newton(np.array([space.rest_x, 0, space.rest_x, 0, 0]))
    box = balls(centre, radius)
    try:
        k = space.krawczyk(balls(centre), box)
        if not all(b.contains_interior(v) for b, v in zip(box, k)):
            return Step("fixed point", False, f"Krawczyk's image of the box ũ ± {radius:g} is not "
                        f"inside it (widest {widest(k):.3g})"), None
        for _ in range(6):
            box = [b.intersection(v) for b, v in zip(box, k)]
            k = space.krawczyk([b.mid() for b in box], box)
    except Undecided as why:
        return Step("fixed point", False, str(why)), None
    box = [b.intersection(v) for b, v in zip(box, k)]
    names = ("p_x", "v_x", "p̂_x", "v̂_x", "f̂_vx")
    return Step("fixed point", True,
                f"a unique fixed point of the tick in the mirror's fixed subspace within "
                f"ũ ± {radius:g} (Krawczyk), enclosed to a radius {widest(box):.2g}; the rest "
                f"of the state at its mirror values (p_y = {space.centre_y:g}; the subspace is "
                f"invariant by the loop's mirror symmetry, not by computation)",
                {"box_radius": radius, "enclosure_radius": widest(box),
                 "enclosure": {n: b.str(20, radius=True) for n, b in zip(names, box)},
                 "midpoint": {n: float(b.mid()) for n, b in zip(names, box)}}), box


def _frame(jacobian: np.ndarray) -> tuple[np.ndarray, float]:
    """An orthonormal basis whose first two vectors span the generalised eigenspace of the
    multiplier 1 (floating point), and the relative size of the second-smallest singular
    value of (J − I)² (near 0 when the double multiplier is there)."""
    a = jacobian - np.eye(len(jacobian))
    _, values, rows = np.linalg.svd(a @ a)
    return np.vstack([rows[-2:], rows[:-2]]).T, float(values[-2] / values[0])


def _neutral(jacobian: arb_mat) -> tuple[Step, arb_mat | None]:
    """The invariant plane of the double multiplier 1 and its eigenvalues enclosed."""
    frame, gap = _frame(to_float(jacobian))
    if gap > 1e-8:
        return Step("neutral pair", False, f"the tick's Jacobian has no double multiplier at 1 "
                    f"((J − I)²'s second-smallest singular value {gap:.2g} of its largest)"), None
    t = ball_matrix(frame)
    found = invariant_pair(t.inv() * jacobian * t, 2)
    if found is None:
        return Step("neutral pair", False, "Krawczyk on the invariant plane's Riccati equation "
                    "fails"), None
    z, pair, quotient = found
    half = (pair[0, 0] + pair[1, 1]) / 2
    disc = half * half - (pair[0, 0] * pair[1, 1] - pair[0, 1] * pair[1, 0])
    distance = upper(abs(half - 1)) + math.sqrt(upper(abs(disc)))
    return Step("neutral pair", True,
                f"an invariant plane (the turn about the point and the spin) whose two "
                f"multipliers lie within {distance:.2g} of 1",
                {"distance_to_one": distance, "plane_offset": max(upper(abs(v)) for row in
                                                                  z.tolist() for v in row)}), quotient


def _metric(b: np.ndarray, rho: float) -> np.ndarray:
    """P = (B/ρ)ᵀ P (B/ρ) + I, symmetrised."""
    p = solve_discrete_lyapunov((b / rho).T, np.eye(len(b)))
    return (p + p.T) / 2


def _transverse(quotient: arb_mat, h: float, metric: np.ndarray | None) -> Step:
    """ρ²P − BᵀPB ≻ 0 on the quotient: the transverse rate ρ, its exponent's bound."""
    s = spectral_radius(quotient)
    if not s < 1:
        return Step("transverse contraction", False, f"the transverse spectral radius is {s:.7g} "
                    "(floating point), not below 1")
    rho = s + RHO_SHARE * (1 - s)
    p = _metric(to_float(quotient), rho) if metric is None else metric
    pivot = contraction(quotient, rho, ball_matrix(p), ball_matrix(p))
    figures = {"rho": rho, "float_spectral_radius": s, "float_exponent_per_s": math.log(s) / h,
               "metric": "given" if metric is not None else "(B/ρ)ᵀP(B/ρ) + I"}
    if pivot is not None:
        return Step("transverse contraction", False, f"ρ²P − BᵀPB ≻ 0 fails at ρ = {rho:.7g} "
                    f"(Cholesky pivot {pivot} not certainly positive)", figures)
    exponent = upper(arb(rho).log() / arb(h))
    return Step("transverse contraction", True,
                f"on the 13 transverse directions ‖B v‖_P ≤ ρ ‖v‖_P with ρ = {rho:.7g} per tick: "
                f"every transverse exponent ≤ {exponent:.6g} /s", figures | {
                    "exponent_upper_per_s": exponent, "metric_condition":
                    float(np.linalg.cond(p))})


def fixed_point_steps(tick: Tick, r: np.ndarray, params: np.ndarray, delta_x: float, h: float,
                      *, bits: int, radius: float, metric: np.ndarray | None = None) -> list[Step]:
    """The hover's three steps (each after the one before it holds)."""
    space = _Subspace(tick, r, params, delta_x)
    with precision(bits):
        first, box = _fixed_point(space, radius)
        if box is None:
            return [first]
        jacobian = tick.balls(space.embed(box), balls(r), balls(params))[1]
        second, quotient = _neutral(jacobian)
        if quotient is None:
            return [first, second]
        return [first, second, _transverse(quotient, h, metric)]
