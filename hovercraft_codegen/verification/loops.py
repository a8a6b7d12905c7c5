"""The closed loops that are analysed, as CasADi Functions of one tick, for every design:
the loop that flies (the simulator's RK4 plant over one period with the command held, the
sampled observer, the law, saturation) and the continuous-time loop of Theorem 3 (true
plant, observers (6)-(7), the unsaturated law) by one RK4 step.

Nothing here depends on a design: the period, the observer's matrices, the plant's mass and
inertia ratios, every parameter of the law and the limits are the input `params`
(`analysed_loops.PARAMETERS`), and the reference at the tick is the input r. `analysed_loops` compiles
these Functions to C once per version of the code and flies them.

Each loop is two Functions of (core state, measurement y, reference r, params) (the sampled
loop's r ends with the link's state at the tick, `analysed_loops.LINK`: measured, coasting or safe):
tick → (core⁺, outputs: ‖z1‖, T, τ), and tick_jacobian → (core⁺, outputs, ∂core⁺/∂core,
∂core⁺/∂y), with `measure`: core → (y, ∂y/∂core), the heading sensor's y = (p, ψ in
[-π, π), ω). The measurement delay's shift register lives in the flight loop.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ..emit.casadi_bridge import to_casadi
from ..emit.kernels import ObserverMatrices, predicted_measurement, step_graph, wrap_angle
from ..layout import COMMAND, ESTIMATE, MEASUREMENT, PLANT, REFERENCE
from ..simulation.plant import rk4
from ..symbolic.model import observer_rhs, plant_rhs, symbols
from ..symbolic.observer_form import state_symbols
from .analysed_loops import (
    CONSTANTS,
    CORE,
    INNOVATIONS,
    LINK,
    LOOP_PARAMETERS,
    LOOP_STATE,
    LOOPS,
    MEASURED,
    OBSERVER_INPUTS,
    PARAMETERS,
)

__all__ = ["loop_functions"]


class _Params:
    """The fields of the symbolic `params` vector (see analysed_loops.LOOP_PARAMETERS)."""

    def __init__(self, params: ca.SX):
        field = lambda name: params[LOOP_PARAMETERS.slice(name)]  # noqa: E731
        n = ESTIMATE.size
        self.h = params[LOOP_PARAMETERS.offset("h")]
        self.Phi = ca.reshape(field("Phi"), n, n)
        self.Gamma = ca.reshape(field("Gamma"), n, OBSERVER_INPUTS)
        self.L = ca.reshape(field("L"), n, INNOVATIONS)
        self.mass_ratio, self.inertia_ratio = ca.vertsplit(field("ratios"))
        x = symbols()
        named = {s.name: s for s in (x.m, x.J, x.k1, x.k2, x.k3, *x.delta, x.sigma_v,
                                     x.sigma_w, x.zeta_v, x.zeta_w)}
        self.constants = dict(zip((named[name] for name in CONSTANTS),
                                  ca.vertsplit(field("constants"))))
        self.limits = tuple(ca.vertsplit(field("limits")))
        self.theta = ca.vertcat(self.constants[x.m] * self.mass_ratio,
                                self.constants[x.J] * self.inertia_ratio)


def _symbols(reference_width: int) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    return (ca.SX.sym("core", CORE), ca.SX.sym("y", len(MEASURED)), ca.SX.sym("r", reference_width),
            ca.SX.sym("params", PARAMETERS))


def _law(p: _Params, y: ca.SX, xhat: ca.SX, r: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(command, applied command, x̂⁺): the generated step's graph, every number free."""
    return step_graph(ObserverMatrices(p.Phi, p.Gamma), p.L, y, xhat, r, p.constants, p.limits)


def _linked_law(p: _Params, y: ca.SX, xhat: ca.SX, r: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The generated step's paths by the link's state after the reference (LINK): measured, the law; coasting,
    the law on the predicted measurement (its innovation, so the correction, zero); safe,
    the safe command {clip(0), 0} and the estimate held."""
    w = REFERENCE.size
    coasting, safe = r[w] >= LINK["coasting"], r[w] >= LINK["safe"]
    command, applied, xhat_next = _law(p, ca.if_else(coasting, predicted_measurement(xhat), y),
                                       xhat, r[:w])
    still = ca.vertcat(ca.fmin(ca.fmax(0, p.limits[0]), p.limits[1]), 0)
    return (ca.if_else(safe, still, command), ca.if_else(safe, still, applied),
            ca.if_else(safe, xhat, xhat_next))


def _with_jacobian(name: str, inputs: list[ca.SX], outputs: list[ca.SX], of: ca.SX,
                   wrt: ca.SX) -> tuple[ca.Function, ca.Function]:
    """name: inputs → outputs, and name_jacobian: inputs → (outputs, ∂of/∂wrt dense)."""
    return (ca.Function(name, inputs, outputs),
            ca.Function(f"{name}_jacobian", inputs, [*outputs, ca.densify(ca.jacobian(of, wrt))]))


@cache
def _sampled_parts(substeps: int) -> tuple[ca.Function, ...]:
    """The law (core, y, r, params) → (command, applied, x̂⁺) and one RK4 substep of the
    plant (x, u, params) → x after h / substeps (the simulator's, with the command held),
    each with its Jacobian: ∂(applied, x̂⁺)/∂(core, y), ∂x/∂(x, u)."""
    core, y, r, params = _symbols(LOOPS["sampled"][1])
    p = _Params(params)
    command, applied, xhat_next = _linked_law(p, y, core[PLANT.size:], r)
    law = _with_jacobian("law", [core, y, r, params], [command, applied, xhat_next],
                         ca.vertcat(applied, xhat_next), ca.vertcat(core, y))
    x, u = ca.SX.sym("x", PLANT.size), ca.SX.sym("u", COMMAND.size)
    x_next = rk4(x, u, p.theta, ca.DM.zeros(3 * 3), 1, p.h / substeps)
    plant = _with_jacobian("substep", [x, u, params], [x_next], x_next, ca.vertcat(x, u))
    return (*law, *plant)


def _outputs(core: ca.MX, r: ca.MX, command: ca.MX) -> ca.MX:
    p = LOOP_STATE.slice("p")
    return ca.vertcat(ca.norm_2(core[p] - r[REFERENCE.slice("pd")]), command)


def _arguments(reference_width: int) -> list[ca.MX]:
    return [ca.MX.sym("core", CORE), ca.MX.sym("y", len(MEASURED)),
            ca.MX.sym("r", reference_width), ca.MX.sym("params", PARAMETERS)]


def _sampled(substeps: int) -> list[ca.Function]:
    """The loop that flies: core = (plant x (6), estimate x̂ (9)), r = (p_d … p⃛_d, link) at
    the tick; its Jacobians by the chain rule through the law's and the plant's substeps."""
    law, law_jacobian, substep, substep_jacobian = _sampled_parts(substeps)
    core, y, r, params = arguments = _arguments(LOOPS["sampled"][1])
    command, applied, xhat_next = law(*arguments)
    n, m = PLANT.size, COMMAND.size
    x = core[:n]
    for _ in range(substeps):
        x = substep(x, applied, params)
    tick = ca.Function("sampled_tick", arguments,
                       [ca.vertcat(x, xhat_next), _outputs(core, r, command)])
    command, applied, xhat_next, d_law = law_jacobian(*arguments)
    x, d_x = core[:n], ca.horzcat(ca.MX.eye(n), ca.MX.zeros(n, m))  # ∂x/∂(x₀, u)
    for _ in range(substeps):
        x, d_step = substep_jacobian(x, applied, params)
        d_x = ca.mtimes(d_step, ca.vertcat(d_x, ca.horzcat(ca.MX.zeros(m, n), ca.MX.eye(m))))
    d_core = ca.vertcat(ca.horzcat(d_x[:, :n], ca.MX.zeros(n, CORE - n + len(MEASURED)))
                        + ca.mtimes(d_x[:, n:], d_law[:m, :]), d_law[m:, :])
    jacobian = ca.Function("sampled_jacobian", arguments,
                           [ca.vertcat(x, xhat_next), _outputs(core, r, command),
                            ca.densify(d_core[:, :CORE]), ca.densify(d_core[:, CORE:])])
    return [tick, jacobian]


@cache
def _field() -> tuple[ca.Function, ca.Function]:
    """d/dt (x, x̂) of the continuous-time loop and the unsaturated command, (s, r, params) →
    (rate, command), and with ∂rate/∂s."""
    core, _, r, params = _symbols(REFERENCE.size)
    rate, command = _continuous_field(_Params(params), core, r)
    return _with_jacobian("field", [core, r, params], [rate, command], rate, core)


def _continuous_field(p: _Params, s: ca.SX, r: ca.SX) -> tuple[ca.SX, ca.SX]:
    """d/dt (x, x̂) of the continuous-time loop and the unsaturated command (T, τ): the
    generated step's law (its first output does not depend on the observer's matrices)."""
    x = symbols()
    command = _law(p, ca.vertcat(s[0], s[1], s[4], s[5]), s[6:15], r)[0]
    env = {x.p[0]: s[0], x.p[1]: s[1], x.v[0]: s[2], x.v[1]: s[3], x.psi: s[4], x.w: s[5],
           x.c: ca.cos(s[4]), x.s: ca.sin(s[4]), x.T: command[0], x.tau: command[1],
           x.f_v[0]: 0, x.f_v[1]: 0, x.f_w: 0}
    env |= dict(zip(state_symbols(), ca.vertsplit(s[6:15]))) | p.constants
    true_plant = env | {x.m: p.theta[0], x.J: p.theta[1]}
    plant, observer = plant_rhs(x), observer_rhs(x, a=3, b=3, zeta_v=x.zeta_v, zeta_w=x.zeta_w)
    rates = [to_casadi(plant[v], true_plant) for v in (*x.p, *x.v, x.psi, x.w)]
    rates += [to_casadi(observer[v], env) for v in state_symbols()]
    return ca.vertcat(*rates), command


def _continuous() -> list[ca.Function]:
    """The continuous-time loop of Theorem 3 (no sampling, no saturation), one RK4 step of
    h; r = the reference at t, t + h/2 and t + h; y is not used (the law reads the state).
    Its Jacobian by the chain rule through the four stages."""
    field, field_jacobian = _field()
    core, y, r, params = arguments = _arguments(LOOPS["continuous"][1])
    w = REFERENCE.size
    h, at = params[LOOP_PARAMETERS.offset("h")], (r[:w], r[w:2 * w], r[w:2 * w], r[2 * w:])
    scales = (h / 2, h / 2, h, None)
    state, rates, command = core, [], None
    for stage, (ref, scale) in enumerate(zip(at, scales)):
        rate, out = field(state, ref, params)
        command = out if stage == 0 else command
        rates.append(rate)
        state = core + scale * rate if scale is not None else state
    k1, k2, k3, k4 = rates
    core_next = core + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    outputs = _outputs(core, r, command)
    tick = ca.Function("continuous_tick", arguments, [core_next, outputs])
    state, stretch, total = core, ca.MX.eye(CORE), ca.MX.zeros(CORE, CORE)
    weights = (1, 2, 2, 1)
    for ref, scale, weight in zip(at, scales, weights):
        rate, _, d_rate = field_jacobian(state, ref, params)
        k = ca.mtimes(d_rate, stretch)  # ∂k_i/∂s
        total += weight * k
        if scale is not None:
            state, stretch = core + scale * rate, ca.MX.eye(CORE) + scale * k
    jacobian = ca.Function("continuous_jacobian", arguments,
                           [core_next, outputs, ca.densify(ca.MX.eye(CORE) + h / 6 * total),
                            ca.densify(ca.MX.zeros(CORE, len(MEASURED)))])
    return [tick, jacobian]


def _measure() -> ca.Function:
    core = ca.SX.sym("core", CORE)
    heading = MEASUREMENT.offset("psi")
    y = ca.vertcat(*(wrap_angle(core[i]) if k == heading else core[i]
                     for k, i in enumerate(MEASURED)))
    return ca.Function("measure", [core], [y, ca.densify(ca.jacobian(y, core))])


@cache
def loop_functions(substeps: int) -> list[ca.Function]:
    """measure, then each loop's tick and tick_jacobian (sampled with the simulator's RK4 of
    `substeps`, continuous)."""
    return [_measure(), *_sampled(substeps), *_continuous()]
