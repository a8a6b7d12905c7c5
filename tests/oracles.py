"""Independent routes to what the package derives, for cross-checks only."""

from __future__ import annotations

import casadi as ca

from hovercraft_codegen.design import Design


def direct_control_law(design: Design) -> ca.Function:
    """(11) and (14) built in CasADi alone, ĥ̇ by CasADi's own differentiation.

    An independent route to the same law, used only to cross-check the SymPy derivation.
    """
    c, m, J = design.controller, design.vehicle.mass, design.vehicle.inertia
    y, xhat, r = ca.SX.sym("y", 4), ca.SX.sym("xhat", 9), ca.SX.sym("r", 8)
    pd_next = ca.SX.sym("pd4", 2)  # p_d^(4) may not enter τ
    p, psi, omega = y[:2], y[2], y[3]
    v_hat, fv_hat, fw_hat = xhat[2:4], xhat[4:6], xhat[8]
    pd = [r[2 * k:2 * k + 2] for k in range(4)] + [pd_next]
    R = ca.vertcat(ca.horzcat(ca.cos(psi), -ca.sin(psi)), ca.horzcat(ca.sin(psi), ca.cos(psi)))
    delta = ca.DM(list(c.delta))
    z1 = p - pd[0]
    z2 = R.T @ (v_hat - pd[1] + c.k1 * z1) - delta
    h = R.T @ (z1 + fv_hat - pd[2] + c.k1 * (v_hat - pd[1])) + c.k2 * z2
    T = -m * (c.delta[1] * omega + h[0])
    states = ca.vertcat(p, psi, v_hat, fv_hat, r, pd_next)
    # certainty-equivalent rates: ṗ = v̂, ψ̇ = ω, v̂̇ = f̂_v + T R u1 / m, f̂̇_v = 0, ṗ_d^(k) = p_d^(k+1)
    rates = ca.vertcat(v_hat, omega, fv_hat + T * R[:, 0] / m, ca.DM.zeros(2),
                       *pd[1:], ca.DM.zeros(2))
    h_hat_dot = ca.jtimes(h, states, rates)
    z3 = -c.delta[0] * omega + h[1]
    tau = J / c.delta[0] * (h_hat_dot[1] + c.k3 * z3 + z2[1]) - J * fw_hat
    if ca.depends_on(tau, pd_next):
        raise ValueError("τ must not depend on p_d^(4)")
    return ca.Function("direct_control_law", [y, xhat, r], [ca.vertcat(T, tau)])
