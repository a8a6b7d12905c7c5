"""python-control systems of the plant, the generated controller and the reference."""

import control
import numpy as np
import pytest

from hovercraft_codegen.interop.iosys import (
    COMMAND,
    MEASUREMENT,
    closed_loop,
    controller_system,
    initial_state,
    plant_system,
    reference_system,
    sampled_plant_system,
)
from hovercraft_codegen.simulation.controller import controller_for
from hovercraft_codegen.simulation.sim import simulate


def test_closed_loop_reproduces_the_nominal_flight(design):
    loop = closed_loop(design)
    ticks = int(round(20.0 * design.loop.rate_hz))
    times = np.arange(ticks + 1) * design.loop.period
    response = control.input_output_response(loop, times, 0, initial_state(design))
    flight = simulate(design, duration=20.0, scenario="nominal")
    positions = response.outputs[0:2].T
    commands = response.outputs[4:6, :-1].T
    assert np.abs(positions - flight.state[:, 0:2]).max() < 1e-6
    assert np.abs(commands - flight.command).max() < 1e-6
    assert np.abs(flight.command).max() > 0.1  # the flight does something


def test_signals_are_named(design):
    plant, ctrl = plant_system(design), controller_system(design)
    assert plant.isctime() and ctrl.dt == pytest.approx(1 / design.loop.rate_hz)
    assert plant.input_labels == ["T", "tau", "f_v_x", "f_v_y", "f_omega"]
    assert plant.output_labels == list(MEASUREMENT)
    assert plant.state_labels == ["p_x", "p_y", "v_x", "v_y", "psi", "omega"]
    assert ctrl.output_labels == list(COMMAND) and ctrl.nstates == 10
    assert ctrl.state_labels[-1] == "missed"  # the observer struct's count of missed ticks
    assert reference_system(design).noutputs == 8


def test_sampled_plant_is_the_continuous_plant_held(design):
    """One period of the sampled plant equals the continuous plant integrated with the
    same held input (a variable-step solver at a tight tolerance)."""
    x0 = np.array([0.3, -0.2, 0.4, -0.1, 2.9, 0.7])
    u = np.array([1.2, -0.05, 0.1, -0.2, 0.3])
    h = design.loop.period
    continuous = control.input_output_response(
        plant_system(design, wrap_heading=False), [0.0, h], np.tile(u, (2, 1)).T, x0,
        solve_ivp_kwargs={"rtol": 1e-12, "atol": 1e-12})
    sampled = sampled_plant_system(design).dynamics(0.0, x0, u)
    assert np.abs(continuous.states[:, -1] - sampled).max() < 1e-9


def test_controller_output_and_update_are_the_step(design):
    ctrl, system = controller_for(design), controller_system(design)
    x = ctrl.init([0.9, 0.1], 3.0, 0.2)
    u = np.concatenate([[1.0, 0.0, 3.1, 0.25], *ctrl.reference(1.5)[:4]])
    before = x.copy()
    command, update = system.output(0.0, x, u), system.dynamics(0.0, x, u)
    thrust, torque, _ = ctrl.step(x, u[0:2], u[2], u[3], u[4:6], u[6:8], u[8:10], u[10:12])
    assert np.array_equal(command, [thrust, torque]) and np.array_equal(update, x)
    assert not np.array_equal(before, x)


def test_heading_measurement_is_wrapped(design):
    y = plant_system(design).output(0.0, [0, 0, 0, 0, 7.0, 0], np.zeros(5))
    assert y[2] == pytest.approx(7.0 - 2 * np.pi)


def test_the_python_control_example_of_the_docs_runs(capsys, monkeypatch):
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent.parent
    monkeypatch.chdir(root)
    page = (root / "docs" / "interop.md").read_text()
    section = page.split("## The controller in python-control", 1)[1].split("\n## ", 1)[0]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(code, "docs/interop.md", "exec"), {})
    assert capsys.readouterr().out.startswith("|T| at most ")


def test_a_nan_measurement_coasts_in_the_system_as_in_the_step(design):
    ctrl, system = controller_for(design), controller_system(design)
    x = ctrl.init([0.9, 0.1], 3.0, 0.2)
    u = np.concatenate([[np.nan] * 4, *ctrl.reference(1.5)[:4]])
    state = x.copy()
    T, tau, status = ctrl.step(state, [np.nan, np.nan], np.nan, np.nan, *ctrl.reference(1.5)[:4])
    assert status & ctrl.COASTING and state[-1] == 1
    assert np.array_equal(system.dynamics(0.0, x, u), state)
    assert np.array_equal(system.output(0.0, x, u), [T, tau])
