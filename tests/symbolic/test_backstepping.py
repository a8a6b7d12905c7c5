"""Controller derivation and the Lyapunov identities of section 5."""

import sympy as sp

from hovercraft_codegen.symbolic.backstepping import control_law, lyapunov_analysis, to_error_coordinates
from hovercraft_codegen.symbolic.model import is_zero, symbols


def test_lyapunov_identities_hold():
    lyap = lyapunov_analysis()
    assert lyap.V1_dot_form and lyap.V2_dot_form and lyap.V3_dot_form
    assert lyap.omega1_arguments and lyap.omega2_arguments and lyap.identity


def test_partials_are_the_expected_matrices():
    x, law = symbols(), control_law()
    R = x.R
    assert is_zero(law.dh_dvhat - (x.k1 + x.k2) * R.T)
    assert is_zero(law.dh_dfvhat - R.T)
    assert is_zero(law.dh_dp - (1 + x.k1 * x.k2) * R.T)


def test_control_law_uses_only_measured_and_estimated_quantities():
    x, law = symbols(), control_law()
    unmeasured = set(x.v) | set(x.f_v) | {x.f_w} | set(x.p_hat) | {x.psi_hat, x.w_hat}
    assert not (law.inputs() & unmeasured)
    assert not law.tau.has(x.pd[4][0]) and law.tau.has(x.pd[3][0])


def test_thrust_zeroes_the_first_component():
    x, law = symbols(), control_law()
    assert is_zero(x.delta[1] * x.w + law.T / x.m + law.h[0])  # (-Sδω + T u1/m + h)_1 = 0
    assert is_zero(law.z3 - (-x.delta[0] * x.w + law.h[1]))


def test_exact_omega_is_bilinear_and_vanishes_without_errors():
    lyap = lyapunov_analysis()
    zero = {s: 0 for s in lyap.omega2.free_symbols if s.name.startswith(("zv", "zw"))}
    assert lyap.omega1.subs(zero) == 0 and lyap.omega2.subs(zero) == 0


def test_coordinate_change_round_trip():
    law = control_law()
    assert to_error_coordinates(law.z3) == sp.Symbol("z3", real=True)
    assert list(law.z2.applyfunc(to_error_coordinates)) == list(sp.symbols("z2_x z2_y", real=True))
