"""A design's numbers under the names of the derivation's symbols: the one map from a
design to parameter values. Every stage that puts numbers into a symbolic expression takes
them from here (the design's reference p_d(t) comes from `trajectory.reference_trajectory`)."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from functools import cache
from typing import Any

import numpy as np
import sympy as sp

from ..design import Design
from ..symbolic.certificate import FV_BAR, FW_BAR, LAMBDA_V, LAMBDA_W
from ..symbolic.derived import derived
from ..symbolic.model import symbols

__all__ = ["parameter_values", "symbol_values", "certificate_values", "numpy_function",
           "cached_numpy_function"]


def numpy_function(args, expr) -> Callable:
    """``lambdify(args, expr, modules="numpy")``, the same code, without its
    ``from numpy import *`` (which loads numpy's lazy submodules, f2py and testing among
    them: 0.15 s of a fresh process)."""
    from sympy.printing.numpy import NumPyPrinter

    return sp.lambdify(args, expr, modules=[{"numpy": np}], printer=NumPyPrinter)


_BUILDERS: dict[str, Callable[[], tuple[Any, Any]]] = {}


@derived
def _numpy_source(key: str) -> str:
    """The source `numpy_function` prints for the (args, expr) that `key`'s builder gives."""
    return inspect.getsource(numpy_function(*_BUILDERS[key]()))


def cached_numpy_function(key: str, build: Callable[[], tuple[Any, Any]]) -> Callable:
    """`numpy_function(*build())`, its printed source kept across processes under `key`
    with the derivations: a warm process neither loads the expressions nor prints them."""
    _BUILDERS[key] = build
    namespace: dict[str, Any] = {"numpy": np}
    exec(compile(_numpy_source(key), f"<{key}>", "exec"), namespace)  # noqa: S102 - our own printed code
    return namespace["_lambdifygenerated"]


def parameter_values(design: Design) -> dict[str, float]:
    """The design's vehicle, gains and disturbance bounds, keyed by symbol name."""
    v, c, o, d = design.vehicle, design.controller, design.observer, design.disturbance_bounds
    return dict(m=v.mass, J=v.inertia, k1=c.k1, k2=c.k2, k3=c.k3, delta_1=c.delta[0],
                delta_2=c.delta[1], sigma_v=o.sigma_v, sigma_omega=o.sigma_omega,
                zeta_v=o.zeta_v, zeta_omega=o.zeta_omega, fbar_v=d.fv_dot,
                fbar_omega=d.fomega_dot)


@cache
def _by_name() -> dict[str, sp.Symbol]:
    x = symbols()
    named = (x.m, x.J, x.k1, x.k2, x.k3, *x.delta, x.sigma_v, x.sigma_w, x.zeta_v, x.zeta_w,
             FV_BAR, FW_BAR, LAMBDA_V, LAMBDA_W)
    return {s.name: s for s in named}


def symbol_values(values: Design | Mapping[str, float]) -> dict[sp.Symbol, float]:
    """`parameter_values` (of a design, or as given) keyed by the symbols, for `subs`."""
    if isinstance(values, Design):
        values = parameter_values(values)
    table = _by_name()
    return {table[name]: value for name, value in values.items()}


def certificate_values(design: Design, lambda_max_qv: float | np.ndarray,
                       lambda_max_qw: float | np.ndarray,
                       **gains: float | np.ndarray) -> dict[str, float | np.ndarray]:
    """Theorem 3's parameters: the design's, with `gains` replaced (numbers or arrays of
    candidates), and λ_max of the observers' Lyapunov matrices."""
    return parameter_values(design) | gains | {LAMBDA_V.name: lambda_max_qv,
                                               LAMBDA_W.name: lambda_max_qw}
