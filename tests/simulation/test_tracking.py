"""The tracking errors of a flight against the paper's definitions (eqs 9-13), computed here
from literal state indices: z1 = p − p_d, z2 = Rᵀv̂ − Rᵀṗ_d + k1 Rᵀz1 − δ, z3 = −δ1 ω + u2ᵀh
with h = Rᵀz1 + Rᵀf̂_v − Rᵀp̈_d + k1 Rᵀ(v̂ − ṗ_d) + k2 z2, ṽ = v̂ − v."""

import numpy as np
import pytest

from hovercraft_codegen.simulation.tracking import error_norms, predicted_neighbourhood


def paper_errors(k1, k2, delta, state, estimate, ref):
    p, v, psi, omega = state[0:2], state[2:4], state[4], state[5]
    v_hat, fv_hat = estimate[2:4], estimate[4:6]
    pd, pd1, pd2 = ref[0:2], ref[2:4], ref[4:6]
    R = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    z1 = p - pd
    z2 = R.T @ v_hat - R.T @ pd1 + k1 * R.T @ z1 - delta
    h = R.T @ z1 + R.T @ fv_hat - R.T @ pd2 + k1 * R.T @ (v_hat - pd1) + k2 * z2
    z3 = -delta[0] * omega + h[1]
    return np.linalg.norm(z1), np.linalg.norm(z2), abs(z3), np.linalg.norm(v_hat - v)


def test_error_norms_are_the_papers():
    rng = np.random.default_rng(3)
    states, estimates, refs = rng.normal(size=(50, 6)), rng.normal(size=(50, 9)), rng.normal(size=(50, 10))
    k1, k2, delta = 2.0, 1.0, np.array([-0.15, 0.05])
    found = error_norms(np.array([k1, k2, *delta]), states, estimates, refs)
    for i in range(50):
        expected = paper_errors(k1, k2, delta, states[i], estimates[i], refs[i])
        got = [found[name][i] for name in ("z1", "z2", "z3", "vtilde")]
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-12), i


def test_the_predicted_neighbourhood_is_delta_over_k1(design):
    """‖δ‖/k1 of the paper's gains: ‖(−0.15, 0)‖ / 2 = 0.075 m."""
    assert predicted_neighbourhood(design) == pytest.approx(0.075, rel=1e-12)
