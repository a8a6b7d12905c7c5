"""The true plant (1)-(2) for simulation: RK4 over one control period with the command
held (zero-order hold), generated through CasADi from the same SymPy model and compiled
into a small CPython extension (a batch of N vehicles per call)."""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np

from ..emit.casadi_bridge import to_casadi
from ..emit.casadi_output import emit_casadi
from ..emit.rendering import render_template
from ..layout import COMMAND, PLANT, Variant
from ..paths import cache_root
from ..runtime.build import build_extension_from, load_extension
from ..symbolic.model import field_symbols, plant_rhs, symbols
from .tracking import tracking_function

__all__ = ["PLANT_STATE", "stage_fractions", "plant_function", "rk4", "plant_kernels", "Plant",
           "load_plant", "plant_sources", "PLANT_ROOT"]

PLANT_STATE = PLANT.element_names()
PLANT_ROOT = cache_root() / "plant"
_VARIANT = Variant("plant", "double", "d")


def stage_fractions(substeps: int) -> np.ndarray:
    """Where in the period RK4 evaluates the disturbance: j/(2M), j = 0..2M."""
    return np.arange(2 * substeps + 1) / (2 * substeps)


@cache
def _rate_function() -> ca.Function:
    """ẋ of the plant (1)-(2) from the SymPy model: (x, u, (m, J), (f_v, f_ω))."""
    state, u, theta, disturbance = (ca.SX.sym(n, k) for n, k in (("x", PLANT.size), ("u", COMMAND.size),
                                                                  ("theta", 2), ("f", 3)))
    x = symbols()
    order, psi = field_symbols(PLANT), state[PLANT.offset("psi")]
    env = dict(zip(order, ca.vertsplit(state))) | dict(zip(field_symbols(COMMAND), ca.vertsplit(u)))
    env |= {x.c: ca.cos(psi), x.s: ca.sin(psi), x.m: theta[0], x.J: theta[1],
            x.f_v[0]: disturbance[0], x.f_v[1]: disturbance[1], x.f_w: disturbance[2]}
    field = plant_rhs(x)
    rate = ca.vertcat(*(to_casadi(field[s], env) for s in order))
    return ca.Function("plant_rate", [state, u, theta, disturbance], [rate])


def _rate(state: ca.SX, u: ca.SX, theta: ca.SX, disturbance: ca.SX) -> ca.SX:
    return _rate_function()(state, u, theta, disturbance)


def rk4(state: ca.SX, u: ca.SX, theta: ca.SX, d: ca.SX, substeps: int,
        period: float | ca.SX) -> ca.SX:
    """x(t + h) by RK4 in M substeps with the command held; `period` may be symbolic."""
    at = [d[3 * j:3 * j + 3] for j in range(2 * substeps + 1)]
    h, x = period / substeps, state
    for j in range(substeps):
        k1 = _rate(x, u, theta, at[2 * j])
        k2 = _rate(x + h / 2 * k1, u, theta, at[2 * j + 1])
        k3 = _rate(x + h / 2 * k2, u, theta, at[2 * j + 1])
        k4 = _rate(x + h * k3, u, theta, at[2 * j + 2])
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def plant_function(substeps: int, period: float) -> ca.Function:
    """x(t + h) from x(t), command u, (m, J) and the disturbance at the stage times."""
    state, u = ca.SX.sym("x", PLANT.size), ca.SX.sym("u", COMMAND.size)
    theta = ca.SX.sym("theta", 2)
    d = ca.SX.sym("d", 3 * (2 * substeps + 1))
    x = rk4(state, u, theta, d, substeps, period)
    return ca.Function("plant_step", [state, u, theta, d], [x], ["x", "u", "theta", "d"], ["x_next"])


class Plant:
    """N true hovercraft advanced one control period per call."""

    def __init__(self, module, substeps: int, period: float):
        self._c = module
        self.substeps = substeps
        self.period = period

    def step(self, x: np.ndarray, u: np.ndarray, theta: np.ndarray, d: np.ndarray) -> None:
        """x (N, 6) in place; u (N, 2); theta (N, 2); d (N, 3(2M+1))."""
        self._c.step_batch(x, u, theta, d)


@cache
def plant_kernels(substeps: int, period: float) -> dict[str, str]:
    """plant_kernels.c and .h: CasADi's C of the plant step and of the tracking errors."""
    functions = [plant_function(substeps, period), tracking_function()]
    source, header = emit_casadi(functions, "plant_kernels", _VARIANT)
    return {"plant_kernels.c": source, "plant_kernels.h": header}


@cache
def plant_sources(substeps: int, period: float) -> dict[str, str]:
    """The plant extension's sources: CasADi's kernels and the binding `plant_python.c`."""
    values = dict(stamp=f"/* simulation plant, RK4 with {substeps} substeps of {period:.17g}/"
                        f"{substeps} s */", module="_plant", format="d", real="double",
                  substeps=substeps, disturbance_width=3 * (2 * substeps + 1), nx=PLANT.size,
                  nu=COMMAND.size)
    values["buffers"] = render_template("buffers.c.jinja", **values)
    return plant_kernels(substeps, period) | {
        "plant_python.c": render_template("plant_module.c.jinja", **values)}


@cache
def load_plant(substeps: int, period: float) -> Plant:
    """Generate, compile (once per content) and load the plant for M substeps."""
    library = build_extension_from(plant_sources(substeps, period), "_plant", PLANT_ROOT)
    return Plant(load_extension(library, "_plant"), substeps, period)
