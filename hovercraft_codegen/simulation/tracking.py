"""The errors a flight is judged by: ‖z1‖, ‖z2‖, |z3| of the controller's own definitions
and ‖ṽ‖ of the observer, from the true state and the estimates; the steady-state window
and the neighbourhood the analysis predicts for ‖z1‖."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np

from ..design import Design
from ..layout import ESTIMATE, PLANT, REFERENCE

__all__ = ["ERRORS", "ERROR_GAINS", "error_gains", "error_norms", "tracking_function",
           "steady_window", "predicted_neighbourhood"]

ERRORS = ("z1", "z2", "z3", "vtilde")
ERROR_GAINS = ("k1", "k2", "delta_1", "delta_2")


def _error_expressions() -> tuple[list, list]:
    """(arguments, [z1_x, z1_y, z2_x, z2_y, z3]) of the controller's definitions, SymPy."""
    from ..symbolic.backstepping import control_law as derived_law
    from ..symbolic.model import symbols

    x, law = symbols(), derived_law()
    gains = [x.k1, x.k2, x.delta[0], x.delta[1]]
    args = [*x.p, x.c, x.s, x.w, *x.v_hat, *x.f_v_hat, *x.pd[0], *x.pd[1], *x.pd[2], *gains]
    exprs = [*law.z1, *law.z2, law.z3]
    if set().union(*(e.free_symbols for e in exprs)) - set(args):
        raise ValueError("the tracking errors depend on more than the state and the gains")
    return args, exprs


@cache
def _error_function() -> Callable:
    """z1, z2, z3 of the controller's definitions, vectorised, gains as arguments."""
    import sympy as sp

    return sp.lambdify(*_error_expressions(), modules="numpy")


def tracking_function():
    """The same z1, z2, z3 as a CasADi Function of the plant state x (6), the estimate x̂
    (9), the reference r (p_d, ṗ_d, p̈_d) and the gains (ERROR_GAINS), for the C loop."""
    import casadi as ca

    from ..emit.casadi_bridge import to_casadi

    args, exprs = _error_expressions()
    x, estimate = ca.SX.sym("x", PLANT.size), ca.SX.sym("xhat", ESTIMATE.size)
    r = ca.SX.sym("r", REFERENCE.offset("pd3"))  # p_d, ṗ_d, p̈_d
    gains = ca.SX.sym("gains", len(ERROR_GAINS))
    p, psi, omega = x[PLANT.slice("p")], x[PLANT.offset("psi")], x[PLANT.offset("omega")]
    v_hat, fv_hat = estimate[ESTIMATE.slice("v_hat")], estimate[ESTIMATE.slice("fv_hat")]
    values = [p[0], p[1], ca.cos(psi), ca.sin(psi), omega, v_hat[0], v_hat[1], fv_hat[0],
              fv_hat[1], *ca.vertsplit(r), *ca.vertsplit(gains)]
    env = dict(zip(args, values))
    z = ca.vertcat(*(to_casadi(e, env) for e in exprs))
    return ca.Function("tracking_errors", [x, estimate, r, gains], [z],
                       ["x", "xhat", "r", "gains"], ["z"])


def error_gains(design: Design) -> np.ndarray:
    """The gains the tracking errors depend on, in ERROR_GAINS order."""
    c = design.controller
    return np.array([c.k1, c.k2, *c.delta])


def error_norms(gains: np.ndarray, state: np.ndarray, estimate: np.ndarray,
                ref: np.ndarray) -> dict[str, np.ndarray]:
    """‖z1‖, ‖z2‖, |z3|, ‖ṽ‖ from the true state and the estimates (leading dims kept);
    gains (4,) or (N, 4) for the runs along the last leading dimension."""
    p, v = state[..., PLANT.slice("p")], state[..., PLANT.slice("v")]
    psi, omega = state[..., PLANT.offset("psi")], state[..., PLANT.offset("omega")]
    v_hat, fv_hat = estimate[..., ESTIMATE.slice("v_hat")], estimate[..., ESTIMATE.slice("fv_hat")]
    pd = ref[..., :REFERENCE.offset("pd3")]  # p_d, ṗ_d, p̈_d
    with np.errstate(invalid="ignore"):  # a lost flight's ±∞ heading: NaN errors, not a warning
        cos_psi, sin_psi = np.cos(psi), np.sin(psi)
    z = _error_function()(p[..., 0], p[..., 1], cos_psi, sin_psi, omega,
                          v_hat[..., 0], v_hat[..., 1], fv_hat[..., 0], fv_hat[..., 1],
                          *np.moveaxis(pd, -1, 0), *np.moveaxis(gains, -1, 0))
    z = [np.broadcast_to(v, psi.shape) for v in z]
    vt = v_hat - v
    return {"z1": np.hypot(z[0], z[1]), "z2": np.hypot(z[2], z[3]), "z3": np.abs(z[4]),
            "vtilde": np.hypot(vt[..., 0], vt[..., 1])}


def steady_window(design: Design, time: np.ndarray) -> tuple[float, np.ndarray]:
    """Where the statistics start ([simulation] steady_from, at most half the run), and the
    mask of the ticks from there on."""
    steady_from = min(design.simulation.steady_from, time[-1] / 2)
    return steady_from, time >= steady_from


def predicted_neighbourhood(design: Design) -> float:
    """With z2 = z3 = 0 and exact estimates, V̇1 = -k1‖z1‖² + z1ᵀRδ ≤ -‖z1‖(k1‖z1‖ - ‖δ‖):
    ‖z1‖ settles in the ball of radius ‖δ‖ / k1."""
    return float(np.hypot(*design.controller.delta) / design.controller.k1)
