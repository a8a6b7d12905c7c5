"""Numeric stage: the design's control law, sampled observer and reference as CasADi Functions.

Arguments are flat vectors in the order of the C layout (`hovercraft_codegen.layout`), split
into the header's struct fields at code generation: y the measurement (p, ψ, ω), x̂ the
observer state, r the reference (p_d, ṗ_d, p̈_d, p⃛_d); the reference's derivatives add p_d⁽⁴⁾.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from ..analysis.discretise import DiscreteObserver, discretise
from ..analysis.trajectory import reference_trajectory
from ..analysis.values import symbol_values
from ..design import Design
from ..layout import COMMAND, ESTIMATE, MEASUREMENT, REFERENCE
from ..symbolic.backstepping import control_law as derived_law
from ..symbolic.model import field_symbols, symbols
from ..symbolic.observer_form import observer_form
from ..symbolic.reference import ExpressionTrajectory
from .casadi_bridge import to_casadi
from .reference import reference_function

__all__ = ["Kernels", "build_kernels", "tuning_step", "tuning_parameters", "TUNING_PARAMETERS",
           "wrap_angle", "ObserverMatrices", "step_graph", "predicted_measurement"]

def wrap_angle(angle: ca.SX) -> ca.SX:
    """The representative of `angle` in [-π, π) (a product by 1/2π, not a division)."""
    return angle - 2 * ca.pi * ca.floor((angle + ca.pi) * (0.5 / ca.pi))


@dataclass(frozen=True)
class Kernels:
    """CasADi Functions of one design, ready for code generation."""

    init: ca.Function          # y → x̂ from a first measurement
    control_law: ca.Function   # (y, x̂, r) → (T, τ), the continuous-time law, unsaturated
    step: ca.Function          # (y, x̂, r) → (command, applied command, x̂ next)
    coast: ca.Function         # (x̂, r) → the same without a measurement: law and model on
                               # the predicted measurement, the observer's correction removed
    reference: ca.Function | None  # phases θ or t → (p_d, ..., p_d⁽⁴⁾); None: a table in the C
    observer: DiscreteObserver


def _environment(y: ca.SX, xhat: ca.SX, r: ca.SX) -> dict[sp.Symbol, ca.SX]:
    """The symbols of the law and the observer bound to the kernel arguments' elements."""
    x = symbols()
    env = {}
    for struct, vector in ((MEASUREMENT, y), (ESTIMATE, xhat), (REFERENCE, r)):
        env |= dict(zip(field_symbols(struct), ca.vertsplit(vector)))
    psi = y[MEASUREMENT.offset("psi")]
    return env | {x.c: ca.cos(psi), x.s: ca.sin(psi)}


def _rounded(matrix: np.ndarray) -> np.ndarray:
    """To 12 significant digits, so that the emitted text does not depend on the last bits
    of the linear algebra library."""
    return np.vectorize(lambda v: float(f"{v:.12g}"))(matrix)


def _constant(matrix: np.ndarray) -> ca.DM:
    return ca.sparsify(ca.DM(_rounded(matrix)))


def _compact(expr: sp.Expr) -> sp.Expr:
    """The expanded law nested in the heading and the yaw rate, with terms of equal
    coefficients sharing one product: fewer operations, the same value."""
    x = symbols()
    return _nested(sp.expand(expr), [x.c, x.s, x.w])


def _nested(expr: sp.Expr, variables: list[sp.Symbol]) -> sp.Expr:
    """expr = Σ_k m_k · q_k, the m_k monomials of the first variable, each q_k nested in
    the remaining ones."""
    if not variables:
        return _shared_coefficients(expr)
    head, *rest = variables
    parts = sp.collect(expr, head, evaluate=False)
    return sp.Add(*(_nested(q, rest) if m == 1 else sp.Mul(m, _nested(q, rest), evaluate=False)
                    for m, q in sorted(parts.items(), key=lambda item: sp.default_sort_key(item[0]))),
                  evaluate=False)


def _shared_coefficients(expr: sp.Expr) -> sp.Expr:
    """1.5 a + 1.5 b - 1.5 c + 0.5 d → 1.5 (a + b - c) + 0.5 d, each such sum in one sign
    (c - a - b and a + b - c are the same node), so that sums recurring across the law's
    components are computed once."""
    groups: dict[sp.Expr, list[sp.Expr]] = {}
    for term in sp.Add.make_args(expr):
        groups.setdefault(abs(term.as_coeff_Mul()[0]), []).append(term)
    return sp.Add(*(terms[0] if len(terms) == 1 else _scaled_sum(c, terms)
                    for c, terms in groups.items()), evaluate=False)


def _scaled_sum(scale: sp.Expr, terms: list[sp.Expr]) -> sp.Expr:
    """Σ terms, all of coefficient ±scale, as scale · (Σ ±monomial)."""
    total = sp.Add(*(rest if c > 0 else -rest for c, rest in (t.as_coeff_Mul() for t in terms)))
    if total.could_extract_minus_sign():
        scale, total = -scale, -total
    return sp.Mul(scale, total, evaluate=False)


def _clamp(value: ca.SX, low: float | ca.SX, high: float | ca.SX) -> ca.SX:
    """Saturation by comparisons (compiled to selects; fmin/fmax would be library calls);
    a bound that is a symbol is always compared (an infinite one then changes nothing)."""
    if isinstance(high, ca.SX) or np.isfinite(high):
        value = ca.if_else(value > high, high, value)
    if isinstance(low, ca.SX) or np.isfinite(low):
        value = ca.if_else(value < low, low, value)
    return value


def _step_graph(design: Design, obs: DiscreteObserver | ObserverMatrices, y: ca.SX, xhat: ca.SX,
                r: ca.SX, gains: dict[sp.Symbol, ca.SX],
                L: ca.SX | ca.DM) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(command, applied command, next estimate) of one tick; `gains` maps the symbols
    left free (the rest take the design's values), L is the observer's injection gain;
    Φ, Γ are the observer's (constants), or symbols of an `ObserverMatrices`."""
    values = {k: v for k, v in symbol_values(design).items() if k not in gains}
    laws = [_compact(e.subs(values)) for e in (derived_law().T, derived_law().tau)]
    limits = design.limits
    return _graph(laws, values, gains, (limits.thrust_min, limits.thrust_max, limits.torque_max),
                  obs, y, xhat, r, L)


def _graph(laws: list[sp.Expr], values: dict[sp.Symbol, float], gains: dict[sp.Symbol, ca.SX],
           limits: tuple[float | ca.SX, float | ca.SX, float | ca.SX],
           obs: DiscreteObserver | ObserverMatrices, y: ca.SX, xhat: ca.SX, r: ca.SX,
           L: ca.SX | ca.DM) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The tick of `_step_graph` from the law's (T, τ) with `values` substituted, the
    remaining symbols bound by `gains`, and the limits (thrust_min, thrust_max, torque_max)."""
    x = symbols()
    env = _environment(y, xhat, r) | gains
    command = ca.vertcat(*(to_casadi(e, env) for e in laws))
    thrust_min, thrust_max, torque_max = limits
    applied = ca.vertcat(_clamp(command[0], thrust_min, thrust_max),
                         _clamp(command[1], -torque_max, torque_max))
    env_applied = env | {x.T: applied[0], x.tau: applied[1]}
    w = ca.vertcat(*(to_casadi(e.subs(values), env_applied) for e in observer_form().w))
    innovation = ca.vertcat(*_innovation(y, xhat))
    Phi, Gamma = (m if isinstance(m, ca.SX) else _constant(m) for m in (obs.Phi, obs.Gamma))
    nxt = ca.mtimes(Phi, xhat) + ca.mtimes(Gamma, w) \
        + ca.mtimes(L, innovation)
    nxt = _wrapped(nxt)
    shared = ca.cse(ca.vertcat(command, applied, nxt))  # one elimination over all outputs
    n = COMMAND.size
    return shared[0:n], shared[n:2 * n], shared[2 * n:2 * n + ESTIMATE.size]


def _innovation(y: ca.SX, xhat: ca.SX) -> list[ca.SX]:
    """y - H x̂ of the observer's outputs (p, ψ), angles wrapped: each measured field
    minus its estimate, for the fields the observer form injects (all but ω)."""
    out = []
    for name in ("p_hat", "psi_hat"):
        field = ESTIMATE.field(name)
        for i, j in zip(range(*MEASUREMENT.slice(field.measured).indices(MEASUREMENT.size)),
                        range(*ESTIMATE.slice(name).indices(ESTIMATE.size))):
            out.append(wrap_angle(y[i] - xhat[j]) if field.angle else y[i] - xhat[j])
    return out


def _wrapped(xhat: ca.SX) -> ca.SX:
    """The observer state with its angle fields in [-π, π)."""
    angles = set(ESTIMATE.indices([f.name for f in ESTIMATE.fields if f.angle]))
    return ca.vertcat(*(wrap_angle(xhat[i]) if i in angles else xhat[i]
                        for i in range(ESTIMATE.size)))


def predicted_measurement(xhat: ca.SX) -> ca.SX:
    """The measurement the estimate predicts: each measured field's estimate (for a tick
    without a measurement, whose innovation is then zero)."""
    by_measured = {f.measured: f.name for f in ESTIMATE.fields if f.measured is not None}
    return ca.vertcat(*(xhat[ESTIMATE.slice(by_measured[name])] for name in MEASUREMENT.names))


def _first_estimate(y: ca.SX) -> ca.SX:
    """x̂ from a first measurement: each estimate of a measured field starts there (angles
    wrapped), the rest at zero."""
    parts = []
    for field in ESTIMATE.fields:
        if field.measured is None:
            parts += [0] * field.width
        else:
            measured = y[MEASUREMENT.slice(field.measured)]
            parts += ca.vertsplit(wrap_angle(measured) if field.angle else measured)
    return ca.vertcat(*parts)


@dataclass(frozen=True)
class ObserverMatrices:
    """Φ, Γ of a sampled observer as symbols (inputs of a Function valid at every rate)."""

    Phi: ca.SX
    Gamma: ca.SX


def step_graph(obs: ObserverMatrices, L: ca.SX, y: ca.SX, xhat: ca.SX, r: ca.SX,
               constants: dict[sp.Symbol, ca.SX],
               limits: tuple[ca.SX, ca.SX, ca.SX]) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(command, applied command, next estimate) of one tick of any design: the observer's
    matrices, every parameter of the law (`constants`, by symbol) and the limits
    (thrust_min, thrust_max, torque_max) free."""
    law = derived_law()
    return _graph([law.T, law.tau], {}, constants, limits, obs, y, xhat, r, L)


def _symbols_in() -> tuple[ca.SX, ca.SX, ca.SX]:
    return (ca.SX.sym("y", MEASUREMENT.size), ca.SX.sym("xhat", ESTIMATE.size),
            ca.SX.sym("r", REFERENCE.size))


def init_function() -> ca.Function:
    """x̂ from the first measurement, the same for every design (no law, no observer)."""
    y = ca.SX.sym("y", MEASUREMENT.size)
    return ca.Function("init", [y], [_first_estimate(y)], ["y"], ["xhat"])


def build_kernels(design: Design) -> Kernels:
    """Convert the derived law and the sampled observer of `design` to CasADi."""
    y, xhat, r = _symbols_in()
    obs = discretise(design)
    command, applied, nxt = _step_graph(design, obs, y, xhat, r, {}, _constant(obs.L))
    trajectory = reference_trajectory(design)
    names = dict(input_names=["y", "xhat", "r"])
    outputs = ["u", "u_applied", "xhat_next"]
    return Kernels(
        init=init_function(),
        control_law=ca.Function("control_law", [y, xhat, r], [command], *names.values(), ["u"]),
        step=ca.Function("step", [y, xhat, r], [command, applied, nxt], *names.values(), outputs),
        coast=ca.Function("coast", [xhat, r], list(_step_graph(
            design, obs, predicted_measurement(xhat), xhat, r, {}, ca.DM(*obs.L.shape))),
            ["xhat", "r"], outputs),
        reference=reference_function(trajectory) if isinstance(trajectory, ExpressionTrajectory)
        else None,
        observer=obs,
    )


TUNING_PARAMETERS = 3 + 27  # k1, k2, k3, then L (9×3) row by row


def tuning_step(design: Design) -> ca.Function:
    """The step kernel with k1, k2, k3 and the observer gain L as inputs, so that many
    candidate gains run through one function; δ, vehicle, rate and limits are the design's."""
    x = symbols()
    y, xhat, r = _symbols_in()
    params = ca.SX.sym("params", TUNING_PARAMETERS)
    gains = {x.k1: params[0], x.k2: params[1], x.k3: params[2]}
    L = ca.vertcat(*(ca.horzcat(*(params[3 + 3 * i + j] for j in range(3))) for i in range(9)))
    command, applied, nxt = _step_graph(design, discretise(design), y, xhat, r, gains, L)
    return ca.Function("tuning_step", [y, xhat, r, params], [command, applied, nxt],
                       ["y", "xhat", "r", "params"], ["u", "u_applied", "xhat_next"])


def tuning_parameters(design: Design, observer: DiscreteObserver | None = None) -> np.ndarray:
    """The `tuning_step` parameters of a design (`observer`: its discretise(), if known)."""
    c = design.controller
    observer = discretise(design) if observer is None else observer
    return np.concatenate([[c.k1, c.k2, c.k3], _rounded(observer.L).ravel()])
