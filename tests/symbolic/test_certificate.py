"""Theorem 3: Young's inequality re-derivation and a design's conditions."""

import numpy as np
import pytest
import sympy as sp

from hovercraft_codegen.analysis.conditions import certify, maximise_min_theta, positive_interval
from hovercraft_codegen.design import parse_design
from hovercraft_codegen.symbolic import paper
from hovercraft_codegen.symbolic.certificate import (
    EPS,
    LAMBDA_V,
    LAMBDA_W,
    cross_terms,
    derived_thetas,
)
from hovercraft_codegen.symbolic.model import symbols


def test_cross_term_weights():
    x = symbols()
    weights = {(t.left, t.right): t.weight for t in cross_terms()}
    assert weights[("z1", "zv2")] == 1 / x.sigma_v
    assert weights[("z2", "zv1")] == 3
    assert sp.simplify(weights[("z3", "zv1")] - (x.zeta_v * x.sigma_v + 3 * x.k1 + 3 * x.k2)) == 0
    assert weights[("z3", "zw")] == sp.Abs(x.delta[0])
    assert weights[("z1", "delta")] == 1


def test_only_theta1_differs_from_print():
    x = symbols()
    printed = paper.thetas(x, EPS, LAMBDA_V, LAMBDA_W)
    diffs = [sp.simplify(p - d) for p, d in zip(printed, derived_thetas().theta)]
    assert diffs[0] == EPS / x.sigma_v
    assert diffs[1:] == [0, 0, 0, 0]


def test_positive_interval():
    # 1 - ε - 0.09/ε > 0  ⇔  ε² - ε + 0.09 < 0  ⇔  ε ∈ (0.1, 0.9)
    low, high = positive_interval(1.0, 1.0, 0.09)
    assert low == pytest.approx(0.1) and high == pytest.approx(0.9)
    assert positive_interval(1.0, 1.0, 0.3) is None
    assert positive_interval(-1.0, 0.0, 0.0) is None


def test_maximiser_beats_a_dense_grid():
    coeffs = np.array([[2.0, 1.0, 0.0], [5.0, 3.0, 0.1], [30.0, 600.0, 0.3], [1.0, 0.0, 0.01]])
    best = maximise_min_theta(coeffs)
    grid = np.geomspace(1e-4, 10, 200001)
    values = (coeffs[:, :1] - coeffs[:, 1:2] * grid - coeffs[:, 2:] / grid).min(axis=0)
    theta = lambda e: (coeffs[:, 0] - coeffs[:, 1] * e - coeffs[:, 2] / e).min()  # noqa: E731
    assert theta(best) >= values.max() - 1e-9


def test_paper_gains_are_not_certified(design):
    cert = certify(design)
    c = cert.conditions
    assert not c.feasible and c.eps_interval is None and c.ultimate_bound is None
    assert c.best_min_theta < 0
    assert cert.q_v.lambda_max == pytest.approx(317.41, rel=1e-4)


def certified_design():
    data = {**paper.EXPERIMENT,
            "controller": {"k1": 2.0, "k2": 4.0, "k3": 50.0, "delta": [-0.15, 0.0]},
            "observer": {"sigma_v": 30.0, "sigma_omega": 30.0, "zeta_v": 1.0, "zeta_omega": 1.0},
            "disturbance_bounds": {"fv_dot": 0.1, "fomega_dot": 0.1}}
    return parse_design(data)


def test_a_feasible_design_gets_a_bound():
    c = certify(certified_design()).conditions
    assert c.feasible
    low, high = c.eps_interval
    assert low < c.best_eps < high and all(t > 0 for t in c.theta)
    # the bound that follows from V4 is larger than the printed radius
    assert c.ultimate_bound > c.paper_bound > 0
    assert c.best_ultimate_bound <= c.ultimate_bound * (1 + 1e-9)


def _printed_thetas(eps: float, lam_v: float, lam_w: float) -> tuple[list[float], float]:
    """ϑ1..ϑ5 and ϑ of the certified design, typed from the paper's printed Theorem 3
    (spec/paper.md), ϑ1 with the derivation's correction −ε/σ_v (test_only_theta1_differs)."""
    k1, k2, k3, d1, sv, sw, zv, fv, fw = 2.0, 4.0, 50.0, 0.15, 30.0, 30.0, 1.0, 0.1, 0.1
    theta = [k1 - eps - eps / sv,
             k2 - 3 * eps - k1 * eps / sv,
             k3 - (1 + k1 * k2) * eps / sv - (zv * sv + 3 * k1 + 3 * k2) * eps - d1 * eps,
             sv - (1 + k1 * k2) / (4 * sv * eps) - (zv * sv + 3 * k1 + 3 * k2) / (4 * eps)
             - (1 + k1) / (4 * sv * eps) - 3 / (4 * eps) - 2 * lam_v * eps,
             sw - 2 * lam_w * eps - d1 / (4 * eps)]
    constant = (d1 ** 2 + 2 * lam_v * fv ** 2 + 2 * lam_w * fw ** 2) / (4 * eps)
    return theta, constant


def test_the_bounds_of_a_feasible_design_by_their_defining_relations():
    """The printed radius (ϑ/ϑ_min)^½ from the paper's formulas at the certificate's ε; the
    bound that follows from V4 is that radius times (w_max / w_min)^½, w the weights of V4
    (½ for the tracking errors, the eigenvalues of Q_v and Q_ω); the best bound is the
    smallest over a dense grid of the feasible ε."""
    cert = certify(certified_design())
    c = cert.conditions
    lam_v, lam_w = cert.q_v.lambda_max, cert.q_w.lambda_max
    theta, constant = _printed_thetas(c.eps, lam_v, lam_w)
    assert c.theta == pytest.approx(theta, rel=1e-9)
    assert c.theta_constant == pytest.approx(constant, rel=1e-9)
    radius = np.sqrt(constant / min(theta))
    assert c.paper_bound == pytest.approx(radius, rel=1e-9)
    weights = [0.5, cert.q_v.lambda_min, lam_v, cert.q_w.lambda_min, lam_w]
    assert c.ultimate_bound == pytest.approx(radius * np.sqrt(max(weights) / min(weights)), rel=1e-9)
    low, high = c.eps_interval
    grid = np.geomspace(low, high, 4001)[1:-1]
    bounds = [np.sqrt(_printed_thetas(e, lam_v, lam_w)[1] / min(_printed_thetas(e, lam_v, lam_w)[0]))
              for e in grid]
    best = min(bounds) * np.sqrt(max(weights) / min(weights))
    assert best * (1 - 1e-4) <= c.best_ultimate_bound <= best * (1 + 1e-9)


def test_eps_outside_the_interval_fails():
    c = certify(certified_design(), eps=1e3).conditions
    assert min(c.theta) < 0 and c.ultimate_bound is None and c.feasible
