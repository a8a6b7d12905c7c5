"""Lyapunov matrices of Theorem 2's observers at a design's ζ: the closed form derived in
:mod:`..symbolic.observer`, beside python-control's numeric solution."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import control
import numpy as np
import sympy as sp

from ..symbolic.model import symbols
from ..symbolic.observer import channel, lyapunov_closed_form, scalar_matrix

__all__ = ["LyapunovMatrix", "lyapunov_matrix", "lyapunov_numeric", "lambda_max_closed_form"]


def lyapunov_numeric(matrix: np.ndarray) -> np.ndarray:
    """Q solving Mᵀ Q + Q M = -I, with python-control (M Hurwitz)."""
    return np.asarray(control.lyap(matrix.T, np.eye(matrix.shape[0])))


@dataclass(frozen=True)
class LyapunovMatrix:
    """Q solving Cᵀ Q + Q C = -I at a numeric ζ, in closed form and with python-control."""

    closed_form: np.ndarray
    numeric: np.ndarray
    eigenvalues_C: np.ndarray

    @property
    def lambda_max(self) -> float:
        return float(np.linalg.eigvalsh(self.closed_form)[-1])

    @property
    def lambda_min(self) -> float:
        return float(np.linalg.eigvalsh(self.closed_form)[0])

    @property
    def mismatch(self) -> float:
        """Largest entry of |closed form - numeric|, relative to the largest entry of Q."""
        return float(np.abs(self.closed_form - self.numeric).max() / np.abs(self.numeric).max())

    @property
    def hurwitz(self) -> bool:
        return bool(np.all(self.eigenvalues_C.real < 0))


def lyapunov_matrix(name: str, zeta: float) -> LyapunovMatrix:
    """Q_v (6×6) or Q_ω (3×3) for the observer of Theorem 2 at ζ."""
    ch = channel(name)
    C = np.array(_compiled(name)(zeta), dtype=float)
    C_full = np.kron(C, np.eye(ch.dim))
    Q = _closed_form(np.array(zeta, dtype=float))
    return LyapunovMatrix(np.kron(Q, np.eye(ch.dim)), lyapunov_numeric(C_full),
                          np.linalg.eigvals(C_full))


@cache
def _compiled(name: str):
    """The derived C(ζ) of a channel as a compiled function."""
    return sp.lambdify(channel(name).zeta, scalar_matrix(name, 2), modules="numpy")


@cache
def _closed_form_function():
    return sp.lambdify(symbols().zeta_w, lyapunov_closed_form().tolist(), modules="numpy")


def _closed_form(zeta: np.ndarray) -> np.ndarray:
    """Q(ζ) from the closed form: (3, 3), or (n, 3, 3) for an array of ζ."""
    entries = _closed_form_function()(zeta)
    Q = np.array([[np.broadcast_to(np.asarray(v, float), zeta.shape) for v in row]
                  for row in entries])
    return np.moveaxis(Q, (0, 1), (-2, -1))


def lambda_max_closed_form(zeta: np.ndarray) -> np.ndarray:
    """λ_max(Q(ζ)) for an array of ζ, from the closed form."""
    return np.linalg.eigvalsh(_closed_form(np.asarray(zeta, float)))[..., -1]
