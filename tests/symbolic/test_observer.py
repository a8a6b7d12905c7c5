"""Observer error dynamics, spectra and Lyapunov matrices (Theorems 1-2)."""

import numpy as np
import pytest
import sympy as sp

from hovercraft_codegen.analysis.lyapunov import lyapunov_matrix
from hovercraft_codegen.symbolic import paper
from hovercraft_codegen.symbolic.model import symbols
from hovercraft_codegen.symbolic.observer import (
    LAMBDA,
    error_dynamics,
    lyapunov_closed_form,
    matches_theorem,
    routh_hurwitz_interval,
    scalar_matrix,
)


@pytest.mark.parametrize("name", ["v", "omega"])
@pytest.mark.parametrize("theorem", [1, 2])
def test_derived_error_dynamics_match_the_paper(name, theorem):
    assert error_dynamics(name, theorem).affine
    assert matches_theorem(name, theorem)


def test_comparison_detects_a_wrong_matrix(monkeypatch):
    monkeypatch.setattr(paper, "matrix_C", lambda zeta, dim: paper.matrix_A(zeta, dim))
    assert not matches_theorem("omega", 2)


def test_derived_C_numerically():
    C = scalar_matrix("omega", 2).subs(symbols().zeta_w, sp.Rational(1, 2))
    assert C == sp.Matrix([[-3, 1, 0], [-3, 0, 1], [-sp.Rational(1, 2), 0, 0]])


def test_routh_hurwitz_interval_is_0_9():
    zeta = symbols().zeta_w
    poly = sp.Poly(scalar_matrix("omega", 2).charpoly(LAMBDA).as_expr(), LAMBDA)
    assert routh_hurwitz_interval(poly, zeta) == sp.Interval.open(0, 9)


@pytest.mark.parametrize("zeta, hurwitz", [(0.01, True), (8.9, True), (9.2, False), (-0.1, False)])
def test_hurwitz_range_matches_eigenvalues(zeta, hurwitz):
    C = np.array(paper.matrix_C(zeta, 1), dtype=float)
    assert bool(np.all(np.linalg.eigvals(C).real < 0)) is hurwitz


def test_closed_form_Q_solves_lyapunov_equation():
    zeta = symbols().zeta_w
    Q = lyapunov_closed_form()
    C = paper.matrix_C(zeta, 1)
    assert (C.T * Q + Q * C + sp.eye(3)).applyfunc(sp.cancel) == sp.zeros(3)


@pytest.mark.parametrize("name, zeta", [("v", 0.01), ("omega", 0.002), ("v", 4.0)])
def test_closed_form_agrees_with_python_control(name, zeta):
    q = lyapunov_matrix(name, zeta)
    assert q.closed_form.shape == ((6, 6) if name == "v" else (3, 3))
    assert q.mismatch < 1e-9
    assert q.lambda_min > 0 and q.hurwitz


def test_lambda_max_grows_as_zeta_shrinks():
    assert lyapunov_matrix("omega", 0.002).lambda_max > lyapunov_matrix("omega", 0.01).lambda_max
