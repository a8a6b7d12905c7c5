"""The plant, the generated controller and the reference as python-control systems.

`plant_system` is the true plant (1)-(2) in continuous time, its vector field derived from
the symbolic model. python-control interconnects systems of one timebase only, so
`closed_loop` flies `sampled_plant_system` (the same plant over one control period with the
command held, integrated by the simulator's RK4) against `controller_system` (the generated
C at dt = 1/rate) and `reference_system`, all connected by signal name:

    import control
    from hovercraft_codegen.interop.iosys import closed_loop, initial_state
    loop = closed_loop(design)
    response = control.input_output_response(loop, times, 0, initial_state(design))
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import control
import numpy as np
import sympy as sp

from .. import layout
from ..design import Design
from ..simulation.controller import controller_for
from ..simulation.plant import load_plant
from ..symbolic.model import plant_rhs, symbols

__all__ = ["PLANT_STATES", "PLANT_INPUTS", "MEASUREMENT", "COMMAND", "REFERENCE",
           "OBSERVER_STATES", "DISTURBANCE", "plant_system", "sampled_plant_system",
           "controller_system", "reference_system", "closed_loop", "initial_state"]

PLANT_STATES = layout.PLANT.element_names()
COMMAND = ("T", "tau")
DISTURBANCE = ("f_v_x", "f_v_y", "f_omega")
PLANT_INPUTS = COMMAND + DISTURBANCE
MEASUREMENT = layout.MEASUREMENT.element_names()
REFERENCE = layout.REFERENCE.element_names()
OBSERVER_STATES = layout.OBSERVER.element_names()
_MEASURED = layout.LAYOUT.measured


@cache
def _plant_field(mass: float, inertia: float):
    """d/dt of the plant state as a compiled function of (state, T, τ, f_v, f_ω)."""
    x = symbols()
    field = plant_rhs(x)
    order = [*x.p, *x.v, x.psi, x.w]
    values = {x.c: sp.cos(x.psi), x.s: sp.sin(x.psi), x.m: mass, x.J: inertia}
    rates = [field[s].subs(values) for s in order]
    return sp.lambdify([*order, x.T, x.tau, *x.f_v, x.f_w], rates, modules="math")


def _heading_sensor(y: np.ndarray, wrap_heading: bool) -> np.ndarray:
    if wrap_heading:
        y[2] = np.remainder(y[2] + np.pi, 2 * np.pi) - np.pi
    return y


def plant_system(design: Design, *, wrap_heading: bool = True,
                 name: str = "plant") -> control.NonlinearIOSystem:
    """The true plant in continuous time: states p, v, ψ, ω; inputs T, τ, f_v, f_ω; outputs
    the measurement p, ψ, ω (ψ reported in [-π, π) like a heading sensor, unless
    wrap_heading is False)."""
    field = _plant_field(design.vehicle.mass, design.vehicle.inertia)
    return control.NonlinearIOSystem(
        lambda t, x, u, params: np.array(field(*x, *u)),
        lambda t, x, u, params: _heading_sensor(np.asarray(x, float)[_MEASURED], wrap_heading),
        inputs=PLANT_INPUTS, outputs=MEASUREMENT, states=PLANT_STATES, dt=0, name=name)


def sampled_plant_system(design: Design, *, wrap_heading: bool = True,
                         name: str = "plant") -> control.NonlinearIOSystem:
    """The plant over one control period with the inputs held (zero-order hold), integrated
    by the simulator's RK4 ([simulation] substeps per period): discrete, dt = 1/rate."""
    period, substeps = design.loop.period, design.simulation.substeps
    plant = load_plant(substeps, period)
    theta = np.array([[design.vehicle.mass, design.vehicle.inertia]])
    stages = 2 * substeps + 1

    def update(t, x, u, params):
        state = np.array(x, dtype=float).reshape(1, len(PLANT_STATES))
        u = np.asarray(u, float)
        command, held = u[:len(COMMAND)], np.tile(u[len(COMMAND):], stages)
        plant.step(state, command.reshape(1, -1), theta, held.reshape(1, -1))
        return state[0]

    return control.NonlinearIOSystem(
        update, lambda t, x, u, params: _heading_sensor(np.asarray(x, float)[_MEASURED],
                                                        wrap_heading),
        inputs=PLANT_INPUTS, outputs=MEASUREMENT, states=PLANT_STATES, dt=period, name=name)


def controller_system(design: Design, generated: Path | None = None, *,
                      name: str = "controller") -> control.NonlinearIOSystem:
    """The generated C controller at dt = 1/rate. State: the observer (the estimates and the
    count of missed ticks); inputs: the measurement (NaN: missing, the step coasts, then
    gives the safe command) and the reference (p_d to p_d'''); outputs: the applied T, τ.

    `hovercraft_step` computes the saturated command from the current estimate and then
    updates the observer with that command; the output calls it on a copy of the state and
    keeps the command, the update calls it on another copy and keeps the state, so both are
    exactly the generated step."""
    ctrl = controller_for(design, generated)

    def step(x, u) -> tuple[np.ndarray, float, float]:
        state = np.array(x, dtype=ctrl.dtype)
        u = np.asarray(u, dtype=float)
        y, r = u[:len(MEASUREMENT)], u[len(MEASUREMENT):]
        thrust, torque, _ = ctrl.step(state, *layout.MEASUREMENT.split(y), *layout.REFERENCE.split(r))
        return state, thrust, torque

    return control.NonlinearIOSystem(
        lambda t, x, u, params: step(x, u)[0],
        lambda t, x, u, params: np.array(step(x, u)[1:]),
        inputs=MEASUREMENT + REFERENCE, outputs=COMMAND, states=OBSERVER_STATES,
        dt=ctrl.period, name=name)


def reference_system(design: Design, generated: Path | None = None, *,
                     name: str = "reference") -> control.NonlinearIOSystem:
    """The design's reference p_d to p_d''' at the system's time, from the generated
    `hovercraft_reference_at` (no state, no input), dt = 1/rate."""
    ctrl = controller_for(design, generated)
    return control.NonlinearIOSystem(
        None, lambda t, x, u, params: np.concatenate(ctrl.reference(float(t))[:4]),
        inputs=0, outputs=REFERENCE, dt=ctrl.period, name=name)


def closed_loop(design: Design, generated: Path | None = None, *,
                name: str = "closed_loop") -> control.InterconnectedSystem:
    """Sampled plant, generated controller and reference connected by signal name.
    Inputs: the disturbance f_v, f_ω (held over each period); outputs: the measurement and
    the applied command; states: the plant's, then the observer's (see `initial_state`)."""
    systems = [sampled_plant_system(design), controller_system(design, generated),
               reference_system(design, generated)]
    return control.interconnect(systems, inplist=list(DISTURBANCE), inputs=list(DISTURBANCE),
                                outlist=list(MEASUREMENT + COMMAND),
                                outputs=list(MEASUREMENT + COMMAND), name=name)


def initial_state(design: Design, plant_state=None, generated: Path | None = None) -> np.ndarray:
    """The closed loop's state at t = 0: the plant at `plant_state` (default: at p_d(0),
    at rest, ψ = 0, as the nominal scenario starts) and the observer initialised from its
    first measurement by `hovercraft_init`."""
    ctrl = controller_for(design, generated)
    if plant_state is None:
        plant_state = np.zeros(layout.PLANT.size)
        plant_state[layout.PLANT.slice("p")] = ctrl.reference(0.0).pd
    x = np.asarray(plant_state, dtype=float)
    if x.shape != (layout.PLANT.size,):
        raise ValueError(f"plant_state must have shape ({layout.PLANT.size},) = {PLANT_STATES}, "
                         f"found {x.shape}")
    return np.concatenate([x, ctrl.init(*layout.MEASUREMENT.split(x[_MEASURED]))])
