"""Whole flights in C against the loop in Python: the same flight on the same draws."""

import numpy as np
import pytest

from hovercraft_codegen.simulation.c_loop import disturbance_arguments, generated_loop, load_flight
from hovercraft_codegen.simulation.controller import controller_for, generated_for
from hovercraft_codegen.simulation.scenario import draw_disturbance
from hovercraft_codegen.simulation.sim import run

TOLERANCE = 1e-12


@pytest.fixture(scope="module")
def generated(design):
    folder = generated_for(design)
    return controller_for(design, folder), generated_loop(folder)


def _largest_difference(a, b) -> float:
    pairs = [(a.command, b.command), *((a.errors[k], b.errors[k]) for k in a.errors)]
    if a.state is not None:
        pairs += [(a.state, b.state), (a.estimate, b.estimate)]
    assert all(np.array_equal(x.shape, y.shape) for x, y in pairs)
    return max(float(np.abs(x - y).max()) for x, y in pairs)


@pytest.mark.slow
@pytest.mark.parametrize("scenario, duration, runs", [
    ("experiment", 400.0, 1),   # sinusoidal, noise, one sample of delay, the demo flight
    ("random", 60.0, 1),        # four sinusoids per channel
    ("constant", 30.0, 3),      # every run alike
    ("offset", 30.0, 1),        # heading wraps
    ("mismatch", 20.0, 1),      # plant m, J differ from the design's
    ("random", 20.0, 6),        # Monte Carlo: per-run draws of everything
])
def test_the_c_loop_flies_the_python_loop(design, generated, scenario, duration, runs):
    ctrl, loop = generated
    chosen = design.scenario(scenario)
    python = run(design, chosen, ctrl, duration, runs, 7)
    c = run(design, chosen, ctrl, duration, runs, 7, loop=loop)
    assert _largest_difference(python, c) <= TOLERANCE
    assert np.array_equal(python.status, c.status)
    assert python.summary.finite and c.summary.as_json().keys() == python.summary.as_json().keys()
    for key, value in python.summary.as_json().items():
        if isinstance(value, float):
            assert c.summary[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key


def test_delay_and_unwrapped_heading_match(design, generated):
    ctrl, loop = generated
    delayed = design.replace(scenarios=(design.scenario("experiment").__class__(
        name="late", disturbance="sinusoidal", fv=(0.1, 0.1), noise_psi=0.01, delay=3,
        psi0=3.0),))
    chosen = delayed.scenario("late")
    for wrap in (True, False):
        python = run(delayed, chosen, ctrl, 10.0, 1, 2, wrap_heading=wrap)
        c = run(delayed, chosen, ctrl, 10.0, 1, 2, wrap_heading=wrap, loop=loop)
        assert _largest_difference(python, c) <= TOLERANCE


def test_fly_refuses_mismatched_arrays(design, generated):
    _, loop = generated
    module = load_flight(loop, design.simulation.substeps, design.loop.period)
    scenario = design.scenario("experiment")
    draw = draw_disturbance(scenario, 1, np.random.default_rng(0))
    runs, ticks = 2, 5
    arrays = [np.zeros((ticks + 1, runs, 6)), np.zeros((ticks + 1, runs, 10)),
              np.zeros((ticks, runs, 2)), np.zeros((ticks, runs)), np.zeros((ticks + 1, 8)),
              np.ones((runs, 2)), np.empty((runs, 0)), np.zeros((ticks, 1, 4))]
    bias, amplitude, scale, phase, freq, kind, components = disturbance_arguments(scenario, draw)
    link = [np.empty(0), np.empty(0), np.zeros((runs, 2)), np.empty(0)]  # on time, no lag, unrecorded
    faults = (bias, amplitude, scale, phase, freq, *link)
    rest = (kind, components, design.loop.period, 0, True)
    module.fly(*arrays, *faults, *rest, 0, ticks, 2)
    with pytest.raises(ValueError, match="estimates holds 100 values, expected 120"):
        module.fly(arrays[0], np.zeros((ticks, runs, 10)), *arrays[2:], *faults, *rest, 0, ticks, 1)
    with pytest.raises(ValueError, match="noise"):
        module.fly(*arrays[:7], np.zeros((ticks, 3, 4)), *faults, *rest, 0, ticks, 1)
    with pytest.raises(ValueError, match="late holds 3 values"):
        module.fly(*arrays, *faults[:5], np.zeros(3), *link[1:], *rest, 0, ticks, 1)
    with pytest.raises(ValueError, match="ticks 0..9 of 5"):
        module.fly(*arrays, *faults, *rest, 0, 9, 1)
    with pytest.raises(ValueError, match="threads out of range"):
        module.fly(*arrays, *faults, *rest, 0, ticks, 0)
    with pytest.raises(TypeError, match="reference must be a contiguous float64 array"):
        module.fly(*arrays[:4], np.zeros((ticks + 1, 8), np.float32), *arrays[5:], *faults,
                   *rest, 0, ticks, 1)


@pytest.mark.parametrize("runs", [1, 4])
def test_link_and_actuator_faults_fly_alike_in_c_and_python(design, generated, runs):
    """Lost packets, outliers, marker swaps, jitter and actuator lag: the same flight in
    both loops (the faults go through the noise, the jitter and the lag through each loop)."""
    ctrl, loop = generated
    rough = design.scenario("radio").__class__(
        **{**design.scenario("radio").__dict__, "name": "rough", "heading_flip": 0.01,
           "jitter": 0.004, "actuator_lag": (0.05, 0.02)})
    python = run(design, rough, ctrl, 20.0, runs, 3)
    c = run(design, rough, ctrl, 20.0, runs, 3, loop=loop)
    assert _largest_difference(python, c) <= TOLERANCE
    assert np.array_equal(python.status, c.status)
    if runs == 1:  # the controller's input is recorded for a single run
        assert np.array_equal(python.measurement, c.measurement, equal_nan=True)
        assert np.isnan(c.measurement).any(axis=1).mean() > 0.05
    assert python.summary["coasting_fraction"] > 0.05 and python.summary["gated_fraction"] > 0
