"""The continuous-time closed loop: true plant (1)-(2), continuous observers (6)-(7) and the
continuous law (11), (14) from the generated C, saturated like the sampled loop, integrated
by a variable-step ODE solver (DOP853). The reference for what sampling costs."""

from __future__ import annotations

from functools import cache

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from ..analysis.trajectory import reference_trajectory
from ..analysis.values import parameter_values, symbol_values
from ..design import Design
from ..layout import ESTIMATE, LAW_INPUTS, PLANT, REFERENCE
from ..symbolic.model import extended_observer_rhs, field_symbols, plant_rhs, symbols
from .controller import controller_for
from .scenario import disturbance, draw_disturbance, initial_state
from .tracking import error_gains, error_norms

__all__ = ["continuous_errors"]


@cache
def _field(values_key: tuple):
    """d/dt of (plant state, observer state) as a compiled function of (state, T, τ, f)."""
    x, values = symbols(), dict(values_key)
    field = plant_rhs(x) | extended_observer_rhs(x)
    order = field_symbols(PLANT) + field_symbols(ESTIMATE)
    trig = {x.c: sp.cos(x.psi), x.s: sp.sin(x.psi)}
    rates = [field[s].subs(trig).subs(values) for s in order]
    args = [*order, x.T, x.tau, *x.f_v, x.f_w]
    return sp.lambdify(args, rates, modules="math")


def _reference(design: Design):
    trajectory = reference_trajectory(design)
    return lambda t: trajectory.evaluate(t)[0]


def continuous_errors(design: Design, scenario_name: str, duration: float) -> dict[str, np.ndarray]:
    """Error norms of the continuous-time loop on the design's tick grid."""
    scenario = design.scenario(scenario_name)
    values = symbol_values(parameter_values(design) | {"m": scenario.mass or design.vehicle.mass,
                                                       "J": scenario.inertia or design.vehicle.inertia})
    field, reference = _field(tuple(sorted(values.items(), key=str))), _reference(design)
    law, limits = controller_for(design).control_law, design.limits
    draw = draw_disturbance(scenario, 1, np.random.default_rng(design.simulation.seed))

    columns = _law_columns()

    def rhs(t: float, z: np.ndarray) -> list[float]:
        r = reference(t)
        sources = {"plant": z, "reference": r}
        T, tau = law(*(sources[s][i] if isinstance(i, int) else tuple(sources[s][i])
                       for s, i in columns))
        T = min(max(T, limits.thrust_min), limits.thrust_max)
        tau = min(max(tau, -limits.torque_max), limits.torque_max)
        f = disturbance(scenario, np.array([[t]]), draw)[0, 0]
        return field(*z, T, tau, *f)

    x0 = initial_state(scenario, np.array(reference(0.0)[REFERENCE.slice("pd")]), 1)[0]
    z0 = np.concatenate([x0, _first_estimate(x0)])
    grid = np.arange(int(round(duration * design.loop.rate_hz)) + 1) / design.loop.rate_hz
    z = solve_ivp(rhs, (0.0, grid[-1]), z0, method="DOP853", t_eval=grid, rtol=1e-9,
                  atol=1e-9).y.T
    ref = reference_trajectory(design).evaluate(grid)
    return error_norms(error_gains(design), z[:, None, :PLANT.size], z[:, None, PLANT.size:],
                       ref[:, None, :])


def _law_columns() -> list[tuple[str, int | slice]]:
    """Where control_law's arguments sit in (plant state, observer state) and the reference;
    the measured fields are read from the true plant."""
    columns: list[tuple[str, int | slice]] = []
    for struct, field in LAW_INPUTS:
        source = {"measurement": PLANT, "observer": ESTIMATE, "reference": REFERENCE}[struct.name]
        start = source.offset(field.name) + (PLANT.size if source is ESTIMATE else 0)
        where = start if field.width == 1 else slice(start, start + field.width)
        columns.append(("reference" if source is REFERENCE else "plant", where))
    return columns


def _first_estimate(x0: np.ndarray) -> np.ndarray:
    """The continuous observer's start: estimates of measured fields at the true values."""
    estimate = np.zeros(ESTIMATE.size)
    for field in ESTIMATE.fields:
        if field.measured is not None:
            estimate[ESTIMATE.slice(field.name)] = x0[PLANT.slice(field.measured)]
    return estimate
