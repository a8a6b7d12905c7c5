"""Sampled observers at the loop rate: forward Euler of (6)-(7), or an observer on the
exactly (zero-order-hold) discretised model with the continuous poles mapped by z = e^{sT}.

Both take one form, x̂⁺ = Φ x̂ + Γ w + L (y - H x̂), with w = (T R u1 / m, τ / J) and
y = (p, ψ); Φ, Γ and the continuous injection gain come from the observer's linear form
(:mod:`..symbolic.observer_form`), evaluated at the design's numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from math import factorial

import numpy as np
import sympy as sp

from ..design import Design
from ..layout import ESTIMATE
from ..symbolic.model import symbols
from ..symbolic.observer import error_dynamics
from ..symbolic.observer_form import observer_form
from .values import cached_numpy_function, parameter_values

__all__ = ["DiscreteObserver", "discretise", "ackermann", "continuous_poles"]


@dataclass(frozen=True)
class DiscreteObserver:
    """x̂⁺ = Φ x̂ + Γ w + L (y - H x̂) at one sampling period."""

    scheme: str
    period: float
    Phi: np.ndarray
    Gamma: np.ndarray
    L: np.ndarray
    H: np.ndarray

    @property
    def error_matrix(self) -> np.ndarray:
        return self.Phi - self.L @ self.H

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(np.linalg.eigvals(self.error_matrix)).max())

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0


def _nilpotent_exponential(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """e^{Ah} and ∫₀ʰ e^{As} ds B for nilpotent A (a chain of integrators), exactly."""
    n = A.shape[0]
    if np.any(np.linalg.matrix_power(A, n)):
        raise ValueError("the observer model is not a chain of integrators")
    Phi, Gamma, power = np.zeros_like(A), np.zeros_like(B), np.eye(n)
    for k in range(n):
        Phi += power * h**k / factorial(k)
        Gamma += power @ B * h ** (k + 1) / factorial(k + 1)
        power = power @ A
    return Phi, Gamma


def ackermann(A: np.ndarray, b: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """The gain k with eig(A - b kᵀ) = poles for a single input b, by Ackermann's formula
    k = e_nᵀ 𝒞⁻¹ φ(A), 𝒞 = [b, Ab, ...], φ the polynomial with the given roots (the
    operations in python-control's ``acker`` order, which tests/symbolic/test_observer.py checks)."""
    n = A.shape[0]
    reach = np.zeros((n, n))
    reach[:, 0] = b.ravel()
    for k in range(1, n):
        reach[:, k] = A @ reach[:, k - 1]
    if np.linalg.matrix_rank(reach) != n:
        raise ValueError("the pair (A, b) is not reachable; the poles cannot be placed")
    coeffs = np.real(np.poly(poles))
    phi = coeffs[n] * np.linalg.matrix_power(A, 0)
    for i in range(1, n + 1):
        phi = phi + coeffs[n - i] * np.linalg.matrix_power(A, i)
    return np.linalg.solve(reach, phi)[-1, :]


@cache
def _numeric(name: str):
    """A derived matrix as a compiled function of the design's `parameter_values`."""
    order = ("sigma_v", "sigma_omega", "zeta_v", "zeta_omega", "m", "J")

    def build() -> tuple[list, sp.Matrix]:
        x, form = symbols(), observer_form()
        matrix = {"A": form.A, "B": form.B, "L": form.L, "H": form.H,
                  "drift_v": error_dynamics("v", 2).drift[::2, ::2],
                  "drift_omega": error_dynamics("omega", 2).drift}[name]
        return [x.sigma_v, x.sigma_w, x.zeta_v, x.zeta_w, x.m, x.J], matrix

    function = cached_numpy_function(f"discretise.{name}", build)
    return lambda values: np.array(function(*(values[s] for s in order)), dtype=float)


def continuous_poles(design: Design) -> dict[str, np.ndarray]:
    """σ eig(C) of each channel, from the derived error dynamics."""
    values = parameter_values(design)
    return {name: np.linalg.eigvals(_numeric(f"drift_{name}")(values)) for name in ("v", "omega")}


# Each channel's chain of integrators in the observer state: position, rate, disturbance.
_CHAINS = {"v": ("p_hat", "v_hat", "fv_hat"), "omega": ("psi_hat", "omega_hat", "fomega_hat")}


def discretise(design: Design, scheme: str | None = None) -> DiscreteObserver:
    """The sampled observer of the design at its loop rate (scheme from the design by default)."""
    scheme = scheme or design.loop.discretisation
    values, h = parameter_values(design), design.loop.period
    A, B, L_c, H = (_numeric(name)(values) for name in ("A", "B", "L", "H"))
    if scheme == "euler":
        return DiscreteObserver(scheme, h, np.eye(ESTIMATE.size) + h * A, h * B, h * L_c, H)
    if scheme != "exact":
        raise ValueError(f"unknown discretisation {scheme!r}; expected 'euler' or 'exact'")
    Phi, Gamma = _nilpotent_exponential(A, B, h)
    L = np.zeros((ESTIMATE.size, 3))
    poles = continuous_poles(design)
    for column, channel in enumerate(("v", "v", "omega")):
        rows = [ESTIMATE.offset(name) + (column if channel == "v" else 0) for name in _CHAINS[channel]]
        block = Phi[np.ix_(rows, rows)]
        L[rows, column] = ackermann(block.T, np.array([1.0, 0.0, 0.0]), np.exp(poles[channel] * h))
    return DiscreteObserver(scheme, h, Phi, Gamma, L, H)
