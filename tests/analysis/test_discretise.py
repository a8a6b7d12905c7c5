"""The sampled observer against the paper's error matrices: at gains (3σ, 3σ², ζσ³) the
continuous error dynamics are σ C(ζ) (Theorem 2), so the exact discretisation's error
matrix has the eigenvalues exp(h σ eig C) and Euler's 1 + h σ eig C; Φ and Γ are the matrix
exponential and its integral (SciPy's expm of the augmented matrix)."""

import numpy as np
import pytest
from scipy.linalg import expm

from hovercraft_codegen.analysis.discretise import discretise


def paper_C(zeta: float) -> np.ndarray:
    return np.array([[-3.0, 1.0, 0.0], [-3.0, 0.0, 1.0], [-zeta, 0.0, 0.0]])


def expected_eigenvalues(design, step) -> np.ndarray:
    o = design.observer
    v = np.linalg.eigvals(paper_C(o.zeta_v)) * o.sigma_v
    w = np.linalg.eigvals(paper_C(o.zeta_omega)) * o.sigma_omega
    return step(np.concatenate([v, v, w]) * design.loop.period)


def largest_mismatch(found: np.ndarray, expected: np.ndarray) -> float:
    """Each expected eigenvalue paired with the nearest found one not yet taken (the x and y
    channels repeat every value): the largest distance of a pair."""
    left, worst = list(found), 0.0
    for value in expected:
        nearest = min(range(len(left)), key=lambda i: abs(left[i] - value))
        worst = max(worst, abs(left.pop(nearest) - value))
    return worst


@pytest.mark.parametrize("scheme, step", [("exact", np.exp), ("euler", lambda s: 1 + s)])
def test_error_matrix_eigenvalues_are_the_papers(design, scheme, step):
    observer = discretise(design, scheme)
    found = np.linalg.eigvals(observer.error_matrix)
    assert len(found) == 9 and largest_mismatch(found, expected_eigenvalues(design, step)) < 1e-7
    assert observer.stable == (float(np.abs(found).max()) < 1)


def test_exact_phi_and_gamma_are_the_matrix_exponential(design):
    h = design.loop.period
    euler, exact = discretise(design, "euler"), discretise(design, "exact")
    A, B = (euler.Phi - np.eye(len(euler.Phi))) / h, euler.Gamma / h  # Euler: Φ = I + hA, Γ = hB
    n, m = B.shape
    augmented = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * h)
    assert exact.Phi == pytest.approx(augmented[:n, :n], abs=1e-12)
    assert exact.Gamma == pytest.approx(augmented[:n, n:], abs=1e-12)


def test_a_slow_rate_makes_the_euler_observer_unstable_and_the_exact_one_not(design):
    """1 + h σ λ leaves the unit disc once h σ |λ| is large; exp(h σ λ) never does (Re λ < 0)."""
    slow = design.replace(loop={"rate_hz": 5.0})
    assert not discretise(slow, "euler").stable
    assert discretise(slow, "exact").stable
