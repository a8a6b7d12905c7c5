"""The exact ultimate radius of the observers' error systems, as a certified interval.

An observer error obeys ż = σMz + Bḟ with ‖ḟ(t)‖ ≤ f̄ (M = C of Theorem 2 or -A of Theorem 1).
With τ = σt, y(τ) = σ z(τ/σ) / f̄ and u(τ) = ḟ(τ/σ) / f̄ this is dy/dτ = My + Bu with
‖u‖ ≤ 1: the radius is (f̄/σ) R, and R depends on M and B alone. It is

    R = sup over unit w of ∫₀^∞ ‖Bᵀ e^{Mᵀs} w‖ ds = max ‖x‖ over x ∈ K,
    K = {∫₀^∞ e^{Ms} B u(s) ds : ‖u(s)‖ ≤ 1},

K being the set of states the bounded input reaches (u(s) is the input s before the present).
Every x ∈ K is the limit of z(t)σ/f̄ along one admissible disturbance, and no ‖z(t)‖σ/f̄
stays above R, so R is the largest ultimate ‖z‖.

The interval [low, high] for R:
- low = ‖x‖ for an admissible piecewise-constant u found by ascent (bang-bang on a grid of
  s, held constant beyond a horizon T); x is integrated exactly (matrix exponentials).
- high: on each grid interval I, Cauchy-Schwarz gives ∫_I ‖Wᵀg‖ ≤ (|I| ⟨WWᵀ, Γ_I⟩)^½ with
  g(s) = e^{Ms}b and Γ_I = ∫_I g gᵀ, exact (Van Loan's matrix exponential); beyond T,
  ∫ ‖Wᵀg‖ ≤ (⟨WWᵀ, Γ_T⟩/β)^½ with Γ_T = ∫_T^∞ e^{β(s-T)} g gᵀ ds from a Lyapunov equation of
  M + β/2 (β = -max Re eig M, so the tail is bounded analytically, never truncated). For a
  scalar ḟ the sup over w is bounded by cutting planes: K lies in the polytope
  {x : |wᵀx| ≤ upper(w)} for every evaluated w, and ‖x‖ is largest at one of its vertices.
  For a 2-vector ḟ the sup is over 3×2 matrices W; it is bounded by the concave relaxation over
  every trace-one S ⪰ 0 (S = WWᵀ of any rank), whose duality gap gives the certificate.

The bounds are exact up to floating-point rounding (about 1e-12 relative here).

The linear-velocity observer has M = C ⊗ I₂, B = b ⊗ I₂. Then Bᵀe^{Mᵀs}w = Wᵀ e^{Cs}b with
W the 3×2 matrix whose rows are w's 2-blocks, so that channel needs only the scalar channel's
impulse response g, but its sup runs over 3×2 W: it equals the scalar radius exactly when a
rank-one W (one disturbance direction held) is worst, and exceeds it when the slow mode
oscillates and a rotating ḟ can follow it (ζ > 1 in Theorem 2).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Literal

import numpy as np
import sympy as sp

from ..symbolic.derived import derived
from ..symbolic.observer import channel, error_dynamics

Channel = Literal["v", "omega"]  # the translational and the rotational observer

__all__ = ["Disturbance", "ImpulseResponse", "UltimateRadius", "impulse_response",
           "kronecker_pattern", "observer_matrices", "observer_radius", "radius_interval",
           "ultimate_radius"]

SEGMENT = 32        # grid steps of one length between two step-size choices
MAX_NODES = 200_000  # grid size beyond which the grid is coarsened (ζ within ~0.05 of 9)
MAX_ROUNDS = 400    # cutting-plane / ascent rounds before the interval is returned as it is


@dataclass(frozen=True)
class ImpulseResponse:
    """g(s) = e^{Ms}b on a grid 0 = s_0 < ... < s_N = T, with exact per-interval integrals."""

    matrix: np.ndarray   # M (n×n), Hurwitz
    input: np.ndarray    # b (n,)
    nodes: np.ndarray    # s_0..s_N
    gram: np.ndarray     # Γ_I = ∫_I g gᵀ, (N, n, n)
    mean: np.ndarray     # G_I = ∫_I g, (N, n)
    beta: float          # decay rate of the tail weight
    tail_gram: np.ndarray  # ∫_T^∞ e^{β(s-T)} g gᵀ ds
    tail_mean: np.ndarray  # ∫_T^∞ g ds = -M⁻¹ g(T)

    @property
    def steps(self) -> np.ndarray:
        return np.diff(self.nodes)

    def upper(self, S: np.ndarray) -> np.ndarray:
        """Bounds on ∫₀^∞ ‖Wᵀg‖ for S = WWᵀ, (..., n, n) → (...)."""
        inner = np.einsum("...ij,kij->...k", S, self.gram)
        tail = np.einsum("...ij,ij->...", S, self.tail_gram)
        return np.sqrt(np.maximum(inner, 0) * self.steps).sum(-1) + np.sqrt(np.maximum(tail, 0) / self.beta)

    def gradient(self, S: np.ndarray) -> np.ndarray:
        """∂ upper / ∂S at a positive definite S (n×n)."""
        q = np.sqrt(np.einsum("ij,kij->k", S, self.gram) * self.steps)
        q_tail = np.sqrt(np.einsum("ij,ij->", S, self.tail_gram) / self.beta)
        return (np.einsum("k,kij->ij", self.steps / (2 * q), self.gram)
                + self.tail_gram / (2 * self.beta * q_tail))


@cache
def _operators(matrix_bytes: bytes, n: int, h: float) -> tuple[np.ndarray, ...]:
    """E = e^{Mh}, Φ = ∫₀^h e^{Mτ}dτ, V = ∫₀^h e^{Mτ}⊗e^{Mτ}dτ and E^1..E^SEGMENT."""
    from scipy.linalg import expm  # here: a warm `verify` reads the radii from the cache
    M = np.frombuffer(matrix_bytes).reshape(n, n)
    block = expm(np.block([[M, np.eye(n)], [np.zeros((n, 2 * n))]]) * h)
    K = np.kron(M, np.eye(n)) + np.kron(np.eye(n), M)
    V = expm(np.block([[K, np.eye(n * n)], [np.zeros((n * n, 2 * n * n))]]) * h)[:n * n, n * n:]
    E = block[:n, :n]
    powers = [E]
    for _ in range(SEGMENT - 1):
        powers.append(E @ powers[-1])
    return E, block[:n, n:], V, np.array(powers)


def impulse_response(M: np.ndarray, b: np.ndarray, resolution: float,
                     tail_share: float) -> ImpulseResponse:
    """g(s) on a grid whose steps keep the relative change of g per step near `resolution`, up to
    the horizon T where the tail's bound is at most `tail_share` of a lower bound on R. A grid
    that would exceed MAX_NODES is coarsened (the bounds stay valid, the interval widens)."""
    M, b = np.asarray(M, float), np.asarray(b, float).reshape(-1)
    eig = np.linalg.eigvals(M)
    if eig.real.max() >= 0:
        raise ValueError(f"M is not Hurwitz (max Re eig = {eig.real.max():.3g})")
    beta, slowest = -eig.real.max(), np.abs(eig[np.argmax(eig.real)])
    expected = slowest / beta * np.log(10 / tail_share) / resolution  # steps while the slow mode decays
    resolution *= max(1.0, expected / MAX_NODES)
    while (resp := _grid(M, b, eig, resolution, tail_share)) is None:
        resolution *= 2
    return resp


def _grid(M: np.ndarray, b: np.ndarray, eig: np.ndarray, resolution: float,
          tail_share: float) -> ImpulseResponse | None:
    from scipy.linalg import solve_continuous_lyapunov

    n = len(b)
    beta = float(-eig.real.max())
    slowest = float(np.abs(eig[np.argmax(eig.real)]))
    fastest = float(np.linalg.norm(M, 2))
    shifted = M + beta / 2 * np.eye(n)
    tail_weight = solve_continuous_lyapunov(shifted.T, -np.eye(n))  # tr Γ_T = g(T)ᵀ P g(T) ≥ λmax Γ_T
    key = np.ascontiguousarray(M).tobytes()
    nodes, grams, means = [0.0], [], []
    x, reference = b, np.zeros(n)
    while True:
        rate = float(np.clip(np.linalg.norm(M @ x) / np.linalg.norm(x), slowest, fastest))
        h = 2.0 ** np.floor(np.log2(resolution / rate))
        _, Phi, V, powers = _operators(key, n, h)
        starts = np.vstack([x, (powers[:-1] @ x)])           # g at each step's start
        outer = np.einsum("ki,kj->kij", starts, starts).reshape(SEGMENT, n * n)
        grams.append((outer @ V.T).reshape(SEGMENT, n, n))
        means.append(starts @ Phi.T)
        reference += np.abs(means[-1]).sum(0)                # Σ|e_iᵀG_I| ≤ R for each i
        ends = powers @ x
        nodes.extend(nodes[-1] + h * np.arange(1, SEGMENT + 1))
        x = ends[-1]
        if np.sqrt(x @ tail_weight @ x / beta) <= tail_share * reference.max():
            break
        if len(nodes) > MAX_NODES:
            return None
    tail_gram = solve_continuous_lyapunov(shifted, -np.outer(x, x))
    gram = np.concatenate(grams)
    gram = (gram + gram.transpose(0, 2, 1)) / 2
    return ImpulseResponse(M, b, np.array(nodes), gram, np.concatenate(means),
                           beta, (tail_gram + tail_gram.T) / 2, -np.linalg.solve(M, x))


@dataclass(frozen=True)
class Disturbance:
    """An admissible ḟ/f̄ (piecewise constant, norm ≤ 1) as a function of the time to go
    τ = σ(t_end - t): value[k] on [nodes[k], nodes[k+1]), tail beyond nodes[-1]."""

    nodes: np.ndarray
    value: np.ndarray   # (N, d)
    tail: np.ndarray    # (d,)
    reached: np.ndarray  # σz(t_end)/f̄ as t_end → ∞ (n·d,), ordered as z

    def at(self, time_to_go: np.ndarray) -> np.ndarray:
        """ḟ/f̄ at the given times to go (scalar or array) → (..., d)."""
        tau = np.asarray(time_to_go, float)
        k = np.searchsorted(self.nodes, tau, side="right") - 1
        inside = (k >= 0) & (k < len(self.value))
        return np.where(inside[..., None], self.value[np.clip(k, 0, len(self.value) - 1)], self.tail)


@dataclass(frozen=True)
class UltimateRadius:
    """R with low ≤ R ≤ high, in units of f̄/σ; `worst` reaches ‖z‖ → low f̄/σ."""

    low: float
    high: float
    tolerance: float
    worst: Disturbance

    @property
    def relative_width(self) -> float:
        return (self.high - self.low) / self.low

    @property
    def certified(self) -> bool:
        """The interval is as narrow as asked."""
        return self.relative_width <= self.tolerance

    def as_list(self) -> list[float]:
        return [self.low, self.high]


# --- a scalar ḟ: the sup over unit w ∈ Rⁿ ------------------------------------

def _bang_bang(resp: ImpulseResponse, w: np.ndarray) -> Disturbance:
    """u = sign(wᵀ∫_I g) on each interval (and beyond T): wᵀx = Σ|wᵀ G_I| ≤ ∫|wᵀg|."""
    value = np.sign(resp.mean @ w)[:, None]
    tail = np.sign(np.atleast_1d(resp.tail_mean @ w))
    reached = value[:, 0] @ resp.mean + tail[0] * resp.tail_mean
    return Disturbance(resp.nodes, value, tail, reached)


def _ascend(resp: ImpulseResponse, start: np.ndarray, pattern) -> Disturbance:
    """W ← X(W)/‖X(W)‖ until ‖X‖ stops growing: at W' = X/‖X‖, ‖X(W')‖ ≥ ⟨W', X(W')⟩ ≥ ⟨W', X(W)⟩ = ‖X(W)‖
    (`pattern` is _bang_bang or _rotating, each maximising ⟨W, X⟩ over its inputs)."""
    best = pattern(resp, start)
    for _ in range(MAX_ROUNDS):
        X = best.reached.reshape(start.shape)
        step = pattern(resp, X / np.linalg.norm(X))
        if np.linalg.norm(step.reached) <= np.linalg.norm(best.reached) * (1 + 1e-15):
            break
        best = step
    return best


def _stalled(history: list[float], low: float, tol: float, rounds: int = 20) -> bool:
    """The upper bound has gained less than tol/100 of the radius over the last `rounds` rounds
    (the grid's quadrature, not the search, limits the width)."""
    return len(history) > rounds and history[-rounds - 1] - history[-1] <= tol / 100 * low


def _sphere(count: int, n: int) -> np.ndarray:
    """Nearly uniform unit vectors on a half-sphere of Rⁿ (n = 3: a Fibonacci lattice)."""
    if n != 3:
        w = np.random.default_rng(0).normal(size=(count, n))
        return w / np.linalg.norm(w, axis=1, keepdims=True)
    k = np.arange(count) + 0.5
    z = k / count
    r, phi = np.sqrt(1 - z**2), np.pi * (1 + 5**0.5) * k
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _polytope_radius(directions: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """The vertex of largest norm of {x : |wᵢᵀx| ≤ boundᵢ}."""
    from scipy.spatial import HalfspaceIntersection  # an import that a cached verify skips

    normals = np.vstack([directions, -directions])
    halfspaces = np.column_stack([normals, -np.concatenate([bounds, bounds])])
    vertices = HalfspaceIntersection(halfspaces, np.zeros(directions.shape[1])).intersections
    return vertices[np.argmax(np.linalg.norm(vertices, axis=1))]


def _scalar_radius(resp: ImpulseResponse, tol: float) -> UltimateRadius:
    ramp = resp.tail_mean + resp.mean.sum(0)  # ∫₀^∞ g = -M⁻¹b: the constant ḟ's equilibrium
    directions = np.vstack([_sphere(96, len(ramp)), ramp / np.linalg.norm(ramp)])
    outer = lambda w: np.einsum("ki,kj->kij", w, w)  # noqa: E731
    bounds = resp.upper(outer(directions))
    worst = max((_ascend(resp, w, _bang_bang) for w in directions[np.argsort(bounds)[-4:]]),
                key=lambda d: np.linalg.norm(d.reached))
    low, history = np.linalg.norm(worst.reached), []
    for _ in range(MAX_ROUNDS):
        vertex = _polytope_radius(directions, bounds)
        high = float(np.linalg.norm(vertex))
        history.append(high)
        if high <= low * (1 + tol / 2) or _stalled(history, low, tol):
            break
        new = np.vstack([vertex / high, worst.reached / low])
        directions, bounds = np.vstack([directions, new]), np.concatenate([bounds, resp.upper(outer(new))])
        candidate = _ascend(resp, vertex / high, _bang_bang)
        if np.linalg.norm(candidate.reached) > low:
            worst, low = candidate, np.linalg.norm(candidate.reached)
    return UltimateRadius(float(low), high, tol, worst)


# --- a 2-vector ḟ: the sup over 3×2 W -----------------------------------------

def _rotating(resp: ImpulseResponse, W: np.ndarray) -> Disturbance:
    """u = WᵀG_I/‖WᵀG_I‖ on each interval: ⟨W, X⟩ = Σ‖WᵀG_I‖ for X = Σ G_I u_Iᵀ."""
    def unit(y: np.ndarray) -> np.ndarray:
        norm = np.linalg.norm(y, axis=-1, keepdims=True)
        return np.divide(y, norm, out=np.zeros_like(y), where=norm > 0)
    value, tail = unit(resp.mean @ W), unit(resp.tail_mean @ W)
    reached = resp.mean.T @ value + np.outer(resp.tail_mean, tail)
    return Disturbance(resp.nodes, value, tail, reached.reshape(-1))


def _planar_radius(resp: ImpulseResponse, tol: float, width: int) -> UltimateRadius:
    """sup over ‖W‖_F = 1, W n×width, of ∫‖Wᵀg‖; high from the relaxation over all S ⪰ 0, tr S = 1:
    upper(S) is concave and ½-homogeneous, so for any S₀ ≻ 0
    max upper ≤ upper(S₀) + max_S ⟨∇, S - S₀⟩ = upper(S₀)/2 + λ_max(∇upper(S₀))."""
    n = resp.matrix.shape[0]
    W = np.eye(n) / np.sqrt(n)
    high, low, worst, history = np.inf, 0.0, None, []
    for round_ in range(MAX_ROUNDS):
        S = W @ W.T
        D = resp.gradient(S)
        high = min(high, float(resp.upper(S) / 2 + np.linalg.eigvalsh(D)[-1]))
        history.append(high)
        if round_ % 10 == 0 or high <= low * (1 + tol / 2):
            U, sv, _ = np.linalg.svd(W)
            top = U[:, :width] * sv[:width]
            candidate = _ascend(resp, top / np.linalg.norm(top), _rotating)
            if np.linalg.norm(candidate.reached) > low:
                worst, low = candidate, float(np.linalg.norm(candidate.reached))
        if high <= low * (1 + tol / 2) or _stalled(history, low, tol):
            break
        W = D @ W
        W /= np.linalg.norm(W)
    return UltimateRadius(low, high, tol, worst)


# --- the observers -------------------------------------------------------------

def kronecker_pattern(M: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """(C, b, d) with M = C ⊗ I_d and B = b ⊗ I_d, checked entry by entry."""
    d = B.shape[1]
    C, b = M[::d, ::d], B[::d, 0]
    if not (np.array_equal(M, np.kron(C, np.eye(d))) and np.array_equal(B, np.kron(b[:, None], np.eye(d)))):
        raise ValueError(f"the error system is not (C ⊗ I_{d}, b ⊗ I_{d})")
    return C, b, d


def ultimate_radius(M: np.ndarray, B: np.ndarray, *, tol: float = 1e-3) -> UltimateRadius:
    """R (in f̄/σ) for ż = σMz + Bḟ, ‖ḟ‖ ≤ f̄, with (high - low)/low ≤ tol where reachable."""
    if not 0 < tol < 1:
        raise ValueError(f"tol = {tol!r}: expected 0 < tol < 1")
    C, b, d = kronecker_pattern(np.asarray(M, float), np.asarray(B, float).reshape(len(M), -1))
    resp = impulse_response(C, b, np.sqrt(tol) / 3, tol / 10)
    return _scalar_radius(resp, tol) if d == 1 else _planar_radius(resp, tol, d)


@cache
def _compiled(name: Channel, theorem: int):
    ch = channel(name)
    dynamics = error_dynamics(name, theorem)
    drift = (dynamics.drift / ch.sigma).applyfunc(sp.cancel)
    if ch.sigma in drift.free_symbols or not dynamics.affine:
        raise ValueError(f"the derived {name} error system is not ż = σMz + Bḟ")
    gain = ch.gain if theorem == 1 else ch.zeta
    return sp.lambdify(gain, drift, modules="numpy"), np.array(dynamics.input, dtype=float)


def observer_matrices(name: Channel, theorem: int, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """(M, B) of the derived error system ż = σMz + Bḟ: theorem 1 at a (or b), theorem 2 at ζ."""
    drift, inputs = _compiled(name, theorem)
    return np.array(drift(gain), dtype=float), inputs


@cache
def observer_radius(name: Channel, theorem: int, gain: float, tol: float = 1e-3) -> UltimateRadius:
    """The ultimate radius of observer `name` ("v" or "omega") of Theorem 1 or 2, in f̄/σ."""
    return ultimate_radius(*observer_matrices(name, theorem, gain), tol=tol)


@derived(versions_of=("numpy", "scipy"))
def radius_interval(name: Channel, theorem: int, gain: float) -> tuple[float, float]:
    """(low, high) of `observer_radius` at the default tolerance, kept across runs."""
    radius = observer_radius(name, theorem, gain)
    return radius.low, radius.high
