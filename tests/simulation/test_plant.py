"""The plant's RK4 kernels against SciPy's DOP853 at tight tolerances: one period (no
disturbance, and one ramping within it), and the integration error over a flight."""

import numpy as np
from scipy.integrate import solve_ivp

from hovercraft_codegen.layout import PLANT
from hovercraft_codegen.simulation.plant import load_plant, stage_fractions
from hovercraft_codegen.simulation.scenario import disturbance, draw_disturbance
from hovercraft_codegen.simulation.sim import simulate

PSI = PLANT.offset("psi")


def test_plant_integration_error_against_a_high_accuracy_reference(design):
    """RK4 between ticks vs DOP853 at rtol 1e-12 over the same held commands."""
    scenario = design.scenario("experiment")
    result = simulate(design, duration=20, scenario="experiment", wrap_heading=False)
    draw = draw_disturbance(scenario, 1, np.random.default_rng(design.simulation.seed))
    h, m, J = 1 / design.loop.rate_hz, design.vehicle.mass, design.vehicle.inertia
    x0 = result.state[0]
    worst = 0.0
    for k in range(0, len(result.command), 30):
        T, tau = result.command[k]

        def rhs(t, x):
            f = disturbance(scenario, np.array([[t]]), draw)[0, 0]
            return [x[2], x[3], T * np.cos(x[4]) / m + f[0], T * np.sin(x[4]) / m + f[1],
                    x[5], tau / J + f[2]]

        x0 = result.state[k]
        exact = solve_ivp(rhs, (k * h, (k + 1) * h), x0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
        worst = max(worst, np.abs(exact - result.state[k + 1]).max())
    assert worst < 1e-9, worst


def test_plant_kernel_matches_scipy_for_one_period():
    plant = load_plant(4, 0.05)
    x = np.array([[0.1, -0.2, 0.3, 0.1, 0.5, -0.4]])
    u, theta = np.array([[0.7, 0.01]]), np.array([[0.5, 0.008]])
    d = np.zeros((1, 3 * (2 * 4 + 1)))
    start = x[0].copy()
    plant.step(x, u, theta, d)
    rhs = lambda t, s: [s[2], s[3], 1.4 * np.cos(s[4]), 1.4 * np.sin(s[4]), s[5], 1.25]  # noqa: E731
    exact = solve_ivp(rhs, (0, 0.05), start, rtol=1e-12, atol=1e-12, method="DOP853").y[:, -1]
    assert np.allclose(x[0], exact, atol=1e-9)
    assert stage_fractions(2).tolist() == [0, 0.25, 0.5, 0.75, 1.0]



def test_plant_kernel_matches_scipy_under_a_disturbance_ramping_within_the_period():
    """f(t) = f0 + f1·t over one period of 4 substeps: each RK4 stage reads f at its own time
    (the stage fractions 0, 1/8, …, 1 of the period), so the kernel meets DOP853 on the
    forced field to 1e-9; one stage reading a neighbour's sample is 1.6e-4 off."""
    plant = load_plant(4, 0.05)
    x = np.array([[0.1, -0.2, 0.3, 0.1, 0.5, -0.4]])
    u, theta = np.array([[0.7, 0.01]]), np.array([[0.5, 0.008]])
    f0, f1 = np.array([0.3, -0.2, 0.5]), np.array([4.0, 3.0, -6.0])
    times = 0.05 * np.arange(9) / 8
    d = (f0 + f1 * times[:, None]).reshape(1, -1)
    start = x[0].copy()
    plant.step(x, u, theta, d)

    def rhs(t, s):
        f = f0 + f1 * t
        return [s[2], s[3], 1.4 * np.cos(s[4]) + f[0], 1.4 * np.sin(s[4]) + f[1], s[5], 1.25 + f[2]]

    exact = solve_ivp(rhs, (0, 0.05), start, rtol=1e-12, atol=1e-12, method="DOP853").y[:, -1]
    assert np.abs(x[0] - exact).max() < 1e-9, np.abs(x[0] - exact).max()
