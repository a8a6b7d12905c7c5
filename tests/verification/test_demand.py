"""The reference's demand: the nominal loop flown in C against an independent route (the
CasADi-only law of `oracles`, the plant written out, SciPy's adaptive integrator)."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hovercraft_codegen.analysis.trajectory import reference_trajectory
from hovercraft_codegen.design import Design, DesignError, load_design, parse_design
from hovercraft_codegen.verification import demand as demand_module
from hovercraft_codegen.verification.demand import LEAD_IN, demand_step, reference_demand
from hovercraft_codegen.verification.report import verify
from tests.oracles import direct_control_law


def _oracle_commands(design: Design, times: np.ndarray, start: float) -> np.ndarray:
    """(T, τ) of the nominal loop at `times` (from `start`), by solve_ivp at 1e-11."""
    law, trajectory = direct_control_law(design), reference_trajectory(design)
    m, J, delta = design.vehicle.mass, design.vehicle.inertia, design.controller.delta

    def command(t: float, x: np.ndarray) -> np.ndarray:
        p, v, psi, omega = x[:2], x[2:4], x[4], x[5]
        xhat = [*p, *v, 0.0, 0.0, psi, omega, 0.0]  # exact estimates, no disturbance
        return np.array(law([*p, psi, omega], xhat, trajectory.evaluate([t])[0, :8])).ravel()

    def rates(t: float, x: np.ndarray) -> np.ndarray:
        T, tau = command(t, x)
        return [x[2], x[3], T * math.cos(x[4]) / m, T * math.sin(x[4]) / m, x[5], tau / J]

    r0 = trajectory.evaluate([start])[0]
    x0 = np.array([*r0[:2], *(r0[2:4] + delta), 0.0, 0.0])
    x0[5] = _yaw_rate_for_zero_z3(design, x0, r0[:8])
    flight = solve_ivp(rates, (start, times[-1]), x0, t_eval=times, rtol=1e-11, atol=1e-12,
                       method="DOP853")
    return np.array([command(t, x) for t, x in zip(flight.t, flight.y.T)])


def _yaw_rate_for_zero_z3(design: Design, x: np.ndarray, r: np.ndarray) -> float:
    """z3 = -δ1 ω + h2, h free of ω (the backstepping's (8)-(13), exact estimates, f̂ = 0)."""
    c = design.controller
    R = np.array([[math.cos(x[4]), -math.sin(x[4])], [math.sin(x[4]), math.cos(x[4])]])
    z1, v = x[:2] - r[:2], x[2:4]
    z2 = R.T @ (v - r[2:4] + c.k1 * z1) - np.array(c.delta)
    h = R.T @ (z1 - r[4:6] + c.k1 * (v - r[2:4])) + c.k2 * z2
    return float(h[1] / c.delta[0])


@pytest.mark.parametrize("name", ["ellipse", "lissajous", "waypoints"])
def test_the_demand_matches_an_independent_nominal_loop(root, name):
    design = load_design(root / "design" / "examples" / f"{name}.toml")
    found = reference_demand(design)
    step = demand_step(design)
    times = np.arange(0.0, design.simulation.duration + step / 2, step)
    u = _oracle_commands(design, times, -math.ceil(LEAD_IN / step) * step)  # whole steps
    assert found.lost_at is None and found.span == (0.0, pytest.approx(times[-1]))
    # the package's fixed RK4 step against an adaptive 1e-11: its O(h⁴) error, ~1e-4 at most
    assert found.thrust_range == pytest.approx((u[:, 0].min(), u[:, 0].max()), rel=2e-4, abs=1e-6)
    assert found.peak_torque == pytest.approx(np.abs(u[:, 1]).max(), rel=2e-4, abs=1e-6)


def test_a_reference_too_fast_for_the_loop_is_lost_and_fails_its_checks(root):
    design = load_design(root / "design" / "examples" / "lissajous.toml").replace(
        reference={"amplitude": (10.0, 10.0), "frequency": (20.0, 40.0)})
    found = reference_demand(design)
    assert found.lost_at is not None and 0.0 < found.lost_at < 0.5
    assert found.within(-1e9, 1e9, 1e9) == (False, False)
    checks = {c["name"]: c for c in verify(design)["checks"]}
    assert not checks["reference.thrust"]["passed"] and "the loop is lost at" in \
        checks["reference.thrust"]["value"]
    assert checks["sampled.stable"]["value"].startswith("the flight is lost: ‖z1‖ reaches")
    assert checks["limits.within"]["value"] == "no steady flight"


def test_a_late_singularity_of_a_long_aperiodic_reference_is_found(root):
    """The finiteness check walks a long span in chunks: t = 150 000 s of 200 000, at 1 Hz."""
    text = (root / "design" / "examples" / "expression.toml").read_text()
    text = text.replace('x = "cos(0.4*t) * (1 + 0.3*cos(1.2*t))"', 'x = "1 / (t - 150000.3)"')
    text = text.replace("duration = 60.0", "duration = 200000.0").replace(
        "rate_hz = 45.0", "rate_hz = 1.0")
    assert "150000.3" in text and "200000.0" in text and "rate_hz = 1.0" in text
    with pytest.raises(DesignError, match=r"singularity .* near t = 150000 s"):
        reference_trajectory(parse_design(tomllib.loads(text), "long.toml"))


def test_fast_observers_do_not_turn_rounding_into_a_loss(design, monkeypatch):
    """The nominal loop flies the observers too, their errors zero; with σ = 1000 a step of
    the gains' rule alone (0.05 s) puts their poles outside RK4's stability region, where an
    estimate off by 1e-13 was lost within 0.15 s. The step follows the observers' poles."""
    fast = design.replace(observer={"sigma_v": 1000.0, "sigma_omega": 1000.0})
    flown = demand_module._fly_checked

    def off_by_rounding(substeps, state, reference, params):
        state = state.copy()
        state[8] += 1e-13  # v̂_x
        return flown(substeps, state, reference, params)

    monkeypatch.setattr(demand_module, "_fly_checked", off_by_rounding)
    assert reference_demand(fast).lost_at is None
