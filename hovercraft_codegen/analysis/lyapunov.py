"""Lyapunov matrices of Theorem 2's observers at a design's ζ: the closed form derived in
:mod:`..symbolic.observer`, beside a numeric solution of the Lyapunov equation
(its Kronecker form solved by LU; tests/symbolic/test_observer.py checks it against python-control's
``lyap`` and SciPy's Bartels–Stewart solver)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from ..symbolic.model import symbols
from ..symbolic.observer import channel, lyapunov_closed_form, scalar_matrix
from .values import cached_numpy_function

__all__ = ["LyapunovMatrix", "lyapunov_matrix", "lyapunov_numeric", "lambda_max_closed_form"]


def lyapunov_numeric(matrix: np.ndarray) -> np.ndarray:
    """Q solving Mᵀ Q + Q M = -I (M Hurwitz), numerically: (I ⊗ Mᵀ + Mᵀ ⊗ I) vec Q = -vec I,
    an n² × n² system (n ≤ 6 here), without SciPy's import time."""
    n = matrix.shape[0]
    identity = np.eye(n)
    system = np.kron(identity, matrix.T) + np.kron(matrix.T, identity)
    Q = np.linalg.solve(system, -identity.reshape(-1)).reshape(n, n)
    return (Q + Q.T) / 2


@dataclass(frozen=True)
class LyapunovMatrix:
    """Q solving Cᵀ Q + Q C = -I at a numeric ζ, in closed form and numerically."""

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
    return cached_numpy_function(f"lyapunov.C.{name}",
                                 lambda: (channel(name).zeta, scalar_matrix(name, 2)))


@cache
def _closed_form_function():
    return cached_numpy_function("lyapunov.closed_form",
                                 lambda: (symbols().zeta_w, lyapunov_closed_form().tolist()))


def _closed_form(zeta: np.ndarray) -> np.ndarray:
    """Q(ζ) from the closed form: (3, 3), or (n, 3, 3) for an array of ζ."""
    entries = _closed_form_function()(zeta)
    Q = np.array([[np.broadcast_to(np.asarray(v, float), zeta.shape) for v in row]
                  for row in entries])
    return np.moveaxis(Q, (0, 1), (-2, -1))


def lambda_max_closed_form(zeta: np.ndarray) -> np.ndarray:
    """λ_max(Q(ζ)) for an array of ζ, from the closed form."""
    return np.linalg.eigvalsh(_closed_form(np.asarray(zeta, float)))[..., -1]
