"""Sampled observers at the loop rate: forward Euler of (6)-(7), or an observer on the
exactly (zero-order-hold) discretised model with the continuous poles mapped by z = e^{sT}.

Both take one form, x̂⁺ = Φ x̂ + Γ w + L (y - H x̂), with w = (T R u1 / m, τ / J) and
y = (p, ψ); Φ, Γ and the continuous injection gain come from the observer vector field.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from math import factorial

import control
import numpy as np
import sympy as sp

from ..design import Design
from ..symbolic.model import observer_rhs, symbols
from ..symbolic.observer import error_dynamics

__all__ = ["OBSERVER_STATE", "LinearObserverForm", "observer_form", "DiscreteObserver",
           "discretise"]


@dataclass(frozen=True)
class LinearObserverForm:
    """x̂̇ = A x̂ + B w + L_c (y - H x̂), symbolic in the gains."""

    A: sp.Matrix
    B: sp.Matrix
    L: sp.Matrix
    H: sp.Matrix
    w: sp.Matrix  # the input injection, in T, τ and the heading


def state_symbols() -> list[sp.Symbol]:
    x = symbols()
    return [*x.p_hat, *x.v_hat, *x.f_v_hat, x.psi_hat, x.w_hat, x.f_w_hat]


OBSERVER_STATE = ("p_hat_x", "p_hat_y", "v_hat_x", "v_hat_y", "fv_hat_x", "fv_hat_y",
                  "psi_hat", "omega_hat", "fomega_hat")


@cache
def observer_form() -> LinearObserverForm:
    """Split the observer field (6)-(7) into model, injection and input parts (exactly)."""
    x = symbols()
    field = observer_rhs(x, a=3, b=3, zeta_v=x.zeta_v, zeta_w=x.zeta_w)
    xhat = sp.Matrix(state_symbols())
    rhs = sp.Matrix([field[s] for s in xhat])
    y = sp.Matrix([*x.p, x.psi])
    L = rhs.jacobian(y)
    H = sp.Matrix([*x.p_hat, x.psi_hat]).jacobian(xhat)  # the measured part of the state
    A = rhs.jacobian(xhat) + L * H
    inputs = sp.expand(rhs - A * xhat - L * (y - H * xhat))
    rows = [i for i in range(9) if inputs[i] != 0]
    B = sp.Matrix(9, len(rows), lambda i, j: 1 if i == rows[j] else 0)
    w = sp.Matrix([inputs[i] for i in rows])
    if sp.expand(inputs - B * w) != sp.zeros(9, 1) or (A.free_symbols | L.free_symbols) & (
            set(xhat) | set(y) | {x.T, x.tau, x.c, x.s}):
        raise ValueError("the observer field is not of the linear form")
    return LinearObserverForm(A, B, L, H, w)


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


def gain_values(design: Design) -> dict[sp.Symbol, float]:
    x, o = symbols(), design.observer
    return {x.sigma_v: o.sigma_v, x.sigma_w: o.sigma_omega, x.zeta_v: o.zeta_v,
            x.zeta_w: o.zeta_omega, x.m: design.vehicle.mass, x.J: design.vehicle.inertia}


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


@cache
def _numeric(name: str):
    """A derived matrix as a compiled function of the design's numbers (GAIN_ORDER)."""
    x = symbols()
    order = [x.sigma_v, x.sigma_w, x.zeta_v, x.zeta_w, x.m, x.J]
    form = observer_form()
    matrix = {"A": form.A, "B": form.B, "L": form.L, "H": form.H,
              "drift_v": error_dynamics("v", 2).drift[::2, ::2],
              "drift_omega": error_dynamics("omega", 2).drift}[name]
    function = sp.lambdify(order, matrix, modules="numpy")
    return lambda values: np.array(function(*(values[s] for s in order)), dtype=float)


def _continuous_poles(design: Design) -> dict[str, np.ndarray]:
    """σ eig(C) of each channel, from the derived error dynamics."""
    values = gain_values(design)
    return {name: np.linalg.eigvals(_numeric(f"drift_{name}")(values)) for name in ("v", "omega")}


def discretise(design: Design, scheme: str | None = None) -> DiscreteObserver:
    """The sampled observer of the design at its loop rate (scheme from the design by default)."""
    scheme = scheme or design.loop.discretisation
    values, h = gain_values(design), design.loop.period
    A, B, L_c, H = (_numeric(name)(values) for name in ("A", "B", "L", "H"))
    if scheme == "euler":
        return DiscreteObserver(scheme, h, np.eye(9) + h * A, h * B, h * L_c, H)
    if scheme != "exact":
        raise ValueError(f"unknown discretisation {scheme!r}; expected 'euler' or 'exact'")
    Phi, Gamma = _nilpotent_exponential(A, B, h)
    L = np.zeros((9, 3))
    poles = _continuous_poles(design)
    for column, channel in enumerate(("v", "v", "omega")):
        rows = [column, column + 2, column + 4] if channel == "v" else [6, 7, 8]
        block = Phi[np.ix_(rows, rows)]
        gain = control.acker(block.T, np.array([[1.0], [0.0], [0.0]]), np.exp(poles[channel] * h))
        L[rows, column] = np.asarray(gain).ravel()
    return DiscreteObserver(scheme, h, Phi, Gamma, L, H)
