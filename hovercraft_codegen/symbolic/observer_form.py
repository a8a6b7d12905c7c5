"""Observers (6)-(7) in linear form, x̂̇ = A x̂ + B w + L_c (y - H x̂), split exactly from the
derived vector field: the model, the injection and the input parts, symbolic in the gains.
The numeric stage samples this form at the loop rate."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..layout import ESTIMATE
from .derived import derived
from .model import extended_observer_rhs, field_symbols, symbols

__all__ = ["OBSERVER_STATE", "state_symbols", "LinearObserverForm", "observer_form"]


@dataclass(frozen=True)
class LinearObserverForm:
    """x̂̇ = A x̂ + B w + L_c (y - H x̂), symbolic in the gains."""

    A: sp.Matrix
    B: sp.Matrix
    L: sp.Matrix
    H: sp.Matrix
    w: sp.Matrix  # the input injection, in T, τ and the heading


def state_symbols() -> list[sp.Symbol]:
    """The observer state in the C layout's order."""
    return field_symbols(ESTIMATE)


OBSERVER_STATE = ESTIMATE.element_names()


@derived
def observer_form() -> LinearObserverForm:
    """Split the observer field (6)-(7) into model, injection and input parts (exactly)."""
    x = symbols()
    field = extended_observer_rhs(x)
    xhat = sp.Matrix(state_symbols())
    rhs = sp.Matrix([field[s] for s in xhat])
    y = sp.Matrix([*x.p, x.psi])
    L = rhs.jacobian(y)
    H = sp.Matrix([*x.p_hat, x.psi_hat]).jacobian(xhat)  # the measured part of the state
    A = rhs.jacobian(xhat) + L * H
    inputs = sp.expand(rhs - A * xhat - L * (y - H * xhat))
    n = len(xhat)
    rows = [i for i in range(n) if inputs[i] != 0]
    B = sp.Matrix(n, len(rows), lambda i, j: 1 if i == rows[j] else 0)
    w = sp.Matrix([inputs[i] for i in rows])
    if sp.expand(inputs - B * w) != sp.zeros(n, 1) or (A.free_symbols | L.free_symbols) & (
            set(xhat) | set(y) | {x.T, x.tau, x.c, x.s}):
        raise ValueError("the observer field is not of the linear form")
    return LinearObserverForm(A, B, L, H, w)
