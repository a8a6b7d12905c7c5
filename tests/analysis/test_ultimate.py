"""The certified ultimate radius of the observer error systems (analysis.ultimate)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from hovercraft_codegen.analysis.ultimate import (
    kronecker_pattern,
    observer_matrices,
    observer_radius,
    ultimate_radius,
)

DESIGN_CASES = [("v", 2, 0.01), ("omega", 2, 0.002), ("v", 1, 3.0), ("omega", 1, 3.0)]


def scalar_system(zeta: float) -> tuple[np.ndarray, np.ndarray]:
    M, B = observer_matrices("omega", 2, zeta)
    return M, B[:, 0]


def slow_mode(zeta: float) -> tuple[complex, np.ndarray]:
    """The slowest eigenvalue λ of C(ζ) and its residue r = v ℓᵀb in e^{Cs}b = Σ r e^{λs}."""
    C, b = scalar_system(zeta)
    values, vectors = np.linalg.eig(C)
    k = int(np.argmax(values.real + 1e-12 * values.imag))   # the one with Im λ ≥ 0
    return values[k], vectors[:, k] * (np.linalg.inv(vectors)[k] @ b)


def test_derived_matrices_have_the_kronecker_structure():
    M, B = observer_matrices("v", 2, 0.01)
    C, b, d = kronecker_pattern(M, B)
    assert d == 2 and M.shape == (6, 6)
    assert np.array_equal(C, [[-3, 1, 0], [-3, 0, 1], [-0.01, 0, 0]]) and np.array_equal(b, [0, 0, -1])
    for s in (0.3, 7.0):  # the reduction: e^{Ms}B = e^{Cs}b ⊗ I₂
        assert np.allclose(expm(M * s) @ B, np.kron(expm(C * s) @ b[:, None], np.eye(2)), atol=1e-13)
    with pytest.raises(ValueError, match="not"):
        kronecker_pattern(M + np.diag([0, 0, 0, 0, 0, 1e-3]), B)


def test_theorem1_at_a_equals_theorem2_at_zeta_one():
    assert np.array_equal(observer_matrices("omega", 1, 3.0)[0], observer_matrices("omega", 2, 1.0)[0])


@pytest.mark.parametrize("name, theorem, gain", DESIGN_CASES)
def test_design_intervals_are_certified_and_contain_the_ramp(name, theorem, gain):
    radius = observer_radius(name, theorem, gain)
    M, B = observer_matrices(name, theorem, gain)
    ramp = np.linalg.norm(np.linalg.solve(M, -B[:, 0]))   # a constant ḟ is admissible
    assert radius.certified and radius.relative_width <= 1e-3
    assert radius.low <= ramp * (1 + 1e-12) and ramp <= radius.high
    assert radius.low >= ramp * (1 - 1e-9)   # at these gains the ramp is the worst case


def rk4_reached(M: np.ndarray, B: np.ndarray, radius, sigma: float, fbar: float) -> float:
    """‖z(t_end)‖ for ż = σMz + Bḟ, z(0) = 0, under ḟ = f̄ · worst(σ(t_end - t)) (RK4 per piece)."""
    worst = radius.worst
    beta = -np.linalg.eigvals(M).real.max()
    hold = solve_ivp(lambda t, z: sigma * M @ z + B @ (fbar * worst.tail), (0, 40 / beta / sigma),
                     np.zeros(len(M)), method="DOP853", rtol=1e-12, atol=1e-14 * fbar / sigma)
    z = hold.y[:, -1]
    for k in range(len(worst.value) - 1, -1, -1):   # the pieces in time order
        u = B @ (fbar * worst.value[k])
        h = (worst.nodes[k + 1] - worst.nodes[k]) / sigma / 4
        for _ in range(4):
            k1 = sigma * M @ z + u
            k2 = sigma * M @ (z + h / 2 * k1) + u
            k3 = sigma * M @ (z + h / 2 * k2) + u
            k4 = sigma * M @ (z + h * k3) + u
            z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return float(np.linalg.norm(z))


@pytest.mark.parametrize("name, theorem, gain", [("omega", 2, 4.5), ("v", 2, 4.5), ("v", 2, 0.01),
                                                 ("omega", 1, 3.0)])
def test_simulated_worst_case_lies_in_the_interval(name, theorem, gain):
    M, B = observer_matrices(name, theorem, gain)
    radius = observer_radius(name, theorem, gain)
    sigma, fbar = 30.0, 2.0
    reached = rk4_reached(M, B, radius, sigma, fbar) * sigma / fbar   # in f̄/σ
    assert radius.low * (1 - 1e-7) <= reached <= radius.high
    assert abs(reached - radius.low) <= 1e-7 * radius.low   # the disturbance reaches low
    if gain == 4.5:   # a genuine bang-bang / rotating ḟ, not a ramp
        switches = np.count_nonzero(np.any(np.diff(radius.worst.value, axis=0) != 0, axis=1))
        assert switches >= 3
        assert reached > np.linalg.norm(np.linalg.solve(M, -B[:, 0])) * 2


def test_radius_scales_as_fbar_over_sigma():
    M, B = observer_matrices("omega", 2, 4.5)
    radius = observer_radius("omega", 2, 4.5)
    unit = rk4_reached(M, B, radius, 1.0, 1.0)
    assert rk4_reached(M, B, radius, 30.0, 2.0) == pytest.approx(unit * 2 / 30, rel=1e-8)


def test_planar_disturbance_beats_a_fixed_direction_when_the_slow_mode_oscillates():
    scalar, planar = observer_radius("omega", 2, 8.0), observer_radius("v", 2, 8.0)
    assert planar.low > scalar.high   # a rotating ḟ_v follows the slow oscillation
    assert observer_radius("v", 2, 0.01).low == pytest.approx(observer_radius("omega", 2, 0.01).low)


@pytest.mark.parametrize("channel", ["omega", "v"])
def test_interval_shrinks_as_the_tolerance_tightens(channel):
    M, B = observer_matrices(channel, 2, 3.0)
    radii = [ultimate_radius(M, B, tol=tol) for tol in (1e-2, 1e-3, 1e-4)]
    widths = [r.high - r.low for r in radii]
    assert widths[0] > widths[1] > widths[2]
    assert all(r.relative_width <= r.tolerance for r in radii)
    assert max(r.low for r in radii) <= min(r.high for r in radii)   # every interval holds R


@pytest.mark.parametrize("channel", ["omega", "v"])
def test_growth_as_zeta_goes_to_zero(channel):
    """Slow real mode λ = -1 + ∛(1-ζ) ≈ -ζ/3 with residue r → -(1, 3, 3)/3: R ≈ ‖r‖/|λ| ≈ √19/ζ."""
    errors = []
    for zeta in (1e-2, 1e-3, 1e-4):
        lam, r = slow_mode(zeta)
        radius = observer_radius(channel, 2, zeta)
        predicted = np.linalg.norm(r.real) / -lam.real
        assert radius.certified
        errors.append(abs(radius.low / predicted - 1))
        assert errors[-1] <= zeta   # the relative error of the slow-mode prediction is O(ζ)
        assert radius.low * zeta / np.sqrt(19) == pytest.approx(1, abs=1e-9)
    assert errors[0] > errors[1] > errors[2]


def planar_average(P: np.ndarray) -> float:
    """max over ‖W‖_F = 1 of the mean over θ of ‖WᵀP(cos θ, sin θ)‖ (W aligned with P's SVD)."""
    s = np.linalg.svd(P, compute_uv=False)
    theta = np.linspace(0, 2 * np.pi, 2001)[:-1, None]
    x = np.linspace(0, 1, 4001)[None, :]
    return float(np.sqrt((x * s[0] * np.cos(theta))**2 + ((1 - x**2) * (s[1] * np.sin(theta))**2)
                         ).mean(axis=0).max())


@pytest.mark.parametrize("channel", ["omega", "v"])
def test_growth_as_zeta_goes_to_nine(channel):
    """Slow pair λ = -α ± iω, α ≈ (9-ζ)/24, ω → √3, g ≈ 2e^{-αs}P(cos ωs, sin ωs) with
    P = [Re r, -Im r]: a fixed direction w gets ∫|wᵀg| ≈ (2/α)(2/π)‖Pᵀw‖, so R_ω ≈ 4σ_max(P)/(πα);
    a rotating 2-vector ḟ gets R_v ≈ (2/α) max_W mean_θ ‖WᵀP e_θ‖. Both grow as 1/α."""
    errors = []
    for zeta in (6.0, 7.0, 8.0):
        lam, r = slow_mode(zeta)
        alpha, P = -lam.real, np.column_stack([r.real, -r.imag])
        predicted = (4 * np.linalg.svd(P, compute_uv=False)[0] / (np.pi * alpha) if channel == "omega"
                     else 2 * planar_average(P) / alpha)
        radius = observer_radius(channel, 2, zeta)
        assert radius.certified
        errors.append(abs(radius.low / predicted - 1))
        assert errors[-1] <= 0.5 * alpha   # O(α): the fast mode and the decay within a period
    assert errors[0] > errors[1] > errors[2]


def test_bad_input():
    M, B = scalar_system(1.0)
    with pytest.raises(ValueError, match="tol"):
        ultimate_radius(M, B[:, None], tol=0)
    unstable, _ = scalar_system(9.5)
    with pytest.raises(ValueError, match="Hurwitz"):
        ultimate_radius(unstable, B[:, None])


def test_a_disturbance_is_its_value_on_each_interval_and_its_tail_beyond():
    """Disturbance.at: value[k] on [nodes[k], nodes[k+1]), the tail past the last node (and
    before the first), for a scalar time or an array of them."""
    from hovercraft_codegen.analysis.ultimate import Disturbance

    worst = Disturbance(nodes=np.array([0.0, 1.0, 3.0]), value=np.array([[1.0, 0.0], [0.0, -1.0]]),
                        tail=np.array([0.6, 0.8]), reached=np.zeros(4))
    np.testing.assert_array_equal(worst.at(0.5), [1.0, 0.0])
    np.testing.assert_array_equal(worst.at(np.array([0.0, 0.999, 1.0, 2.9, 3.0, 7.0, -0.1])),
                                  [[1, 0], [1, 0], [0, -1], [0, -1], [0.6, 0.8], [0.6, 0.8],
                                   [0.6, 0.8]])


def test_the_search_starts_from_directions_covering_the_half_sphere():
    """The scalar radius's 96 start directions (a Fibonacci lattice): unit vectors on the
    upper half-sphere with no direction farther than 0.3 rad from one of them (an even
    spread of 96 caps of 2π/96 sr has radius about 0.15 rad)."""
    from hovercraft_codegen.analysis.ultimate import _sphere

    points = _sphere(96, 3)
    np.testing.assert_allclose(np.linalg.norm(points, axis=1), 1.0)
    assert np.all(points[:, 2] > 0)
    probes = np.random.default_rng(1).normal(size=(4000, 3))
    probes /= np.linalg.norm(probes, axis=1, keepdims=True)
    probes[:, 2] = np.abs(probes[:, 2])
    assert np.arccos(np.clip((probes @ points.T).max(axis=1), -1.0, 1.0)).max() < 0.3
