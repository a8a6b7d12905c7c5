"""The closed loops that are analysed, as CasADi Functions of one tick: the loop that flies
(the simulator's RK4 plant over one period with the command held, the design's sampled
observer, the law, saturation, a measurement delay) and the continuous-time loop of
Theorem 3 (true plant, observers (6)-(7), the unsaturated law) on a fine RK4 grid.

A tick maps (s, t, params) to the next state s; it also gives ‖z1‖ and the unsaturated
command (T, τ) at the tick. Its tangent map carries an orthonormal frame Q (n × k) with it,
J Q by forward automatic differentiation (CasADi `jtimes`), re-orthonormalised by modified
Gram-Schmidt, and returns log of the k stretch factors (the diagonal of R in J Q = Q⁺ R).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache, cached_property

import casadi as ca
import numpy as np

from ..analysis.discretise import DiscreteObserver, discretise
from ..analysis.trajectory import reference_trajectory
from ..analysis.values import symbol_values
from ..design import Design
from ..emit.casadi_bridge import to_casadi
from ..emit.kernels import ObserverMatrices, step_graph, wrap_angle
from ..emit.reference import reference_casadi
from ..simulation.plant import rk4
from ..symbolic.model import observer_rhs, plant_rhs, symbols
from ..symbolic.observer_form import state_symbols

__all__ = ["LoopMap", "sampled_loop", "continuous_loop", "continuous_step", "sampled_parameters",
           "sampled_observer", "DIRECTIONS", "CHUNK", "MEASURED"]

DIRECTIONS = 4   # columns of the tangent frame: the leading Lyapunov exponents
CHUNK = 64       # ticks per call of the compiled map (mapaccum)
MEASURED = [0, 1, 4, 5]  # p_x, p_y, ψ, ω of the plant state
OBSERVER_INPUTS = 3      # w = (T R u1 / m, τ / J)


@dataclass(frozen=True)
class LoopMap:
    """One tick of a closed loop and its tangent map, advanced n ticks per call.

    tick: (s, t, params) → (s⁺, outputs: ‖z1‖, T, τ)
    tangent: (s, Q, t, params) → (s⁺, Q⁺, outputs, log stretches (k)), Q orthonormal n × k
    jacobian: (s, t, params) → ∂s⁺/∂s (n × n)
    """

    name: str
    size: int
    tick: ca.Function
    _maps: dict = field(default_factory=dict, compare=False, repr=False)

    @cached_property
    def tangent(self) -> ca.Function:
        s, t, params = (ca.SX.sym(n, self.tick.size1_in(i)) for i, n in enumerate("stp"))
        s_next, outputs = self.tick(s, t, params)
        Q = ca.SX.sym("Q", self.size, min(DIRECTIONS, self.size))
        Q_next, logs = _gram_schmidt(ca.jtimes(s_next, s, Q))
        return ca.Function(f"{self.name}_tangent", [s, Q, t, params],
                           [s_next, Q_next, outputs, logs])

    @cached_property
    def jacobian(self) -> ca.Function:
        s, t, params = (ca.SX.sym(n, self.tick.size1_in(i)) for i, n in enumerate("stp"))
        return ca.Function(f"{self.name}_jacobian", [s, t, params],
                           [ca.jacobian(self.tick(s, t, params)[0], s)])

    def advance(self, s: np.ndarray, frame: np.ndarray | None, t: np.ndarray, params: np.ndarray,
                kind: str = "tick") -> tuple[np.ndarray, np.ndarray | None, np.ndarray,
                                             np.ndarray | None]:
        """Fly the ticks at times t (n,) with `kind` = tick, tangent (frame Q re-orthonormalised
        each tick) or product (frame P ← J P, the plain product of the tick Jacobians): the
        states (size × n) after each tick, the frame after the last, the outputs (3 × n) and,
        for tangent, the log stretches (k × n)."""
        states, outputs, logs = [], [], []
        for first, size in _chunks(len(t)):
            times = t[first:first + size][None, :]
            if kind == "tangent":
                history, frames, out, stretch = self._map(times.shape[1], True)(s, frame, times,
                                                                                  params)
                frame = np.array(frames)[:, -frame.shape[1]:]
                logs.append(np.array(stretch))
            else:
                history, out = self._map(times.shape[1], False)(s, times, params)
            history = np.array(history)
            if kind == "product":
                before = np.hstack([np.asarray(s).reshape(-1, 1), history[:, :-1]])
                frame = _chained(self._jacobians(times.shape[1])(before, times, params),
                                 self.size) @ frame
            s = history[:, -1]
            states.append(history)
            outputs.append(np.array(out))
        return (np.concatenate(states, axis=1), frame, np.concatenate(outputs, axis=1),
                np.concatenate(logs, axis=1) if logs else None)

    def _map(self, n: int, tangent: bool) -> ca.Function:
        if (n, tangent) not in self._maps:
            base = self.tangent if tangent else self.tick
            accumulated = [0, 1] if tangent else [0]
            self._maps[n, tangent] = base.mapaccum(f"{base.name()}_{n}", n, accumulated,
                                                   accumulated)
        return self._maps[n, tangent]

    def _jacobians(self, n: int) -> ca.Function:
        if (n, "jacobian") not in self._maps:
            self._maps[n, "jacobian"] = self.jacobian.map(n)
        return self._maps[n, "jacobian"]


def _chunks(n: int) -> list[tuple[int, int]]:
    """(first, size) of calls covering n ticks: CHUNK-sized, then powers of two, so that a
    few compiled maps serve every window length."""
    sizes = [CHUNK] * (n // CHUNK) + [1 << b for b in reversed(range(CHUNK.bit_length()))
                                      if n % CHUNK & (1 << b)]
    return list(zip(np.cumsum([0, *sizes[:-1]]).tolist(), sizes))


def _chained(jacobians: ca.DM, n: int) -> np.ndarray:
    """J_m ⋯ J_1 of the horizontally stacked J_1, …, J_m (pairwise, by halves)."""
    stack = np.array(jacobians).reshape(n, -1, n).transpose(1, 0, 2)
    while len(stack) > 1:
        if len(stack) % 2:
            stack = np.concatenate([stack, np.eye(n)[None]])
        stack = stack[1::2] @ stack[0::2]
    return stack[0]


def _reference(design: Design, t: ca.SX) -> ca.SX:
    """(p_d, ṗ_d, p̈_d, p⃛_d) at t, from the design's reference trajectory."""
    return reference_casadi(reference_trajectory(design), t)[:8]


def _gram_schmidt(W: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Q, log diag R of W = Q R (modified Gram-Schmidt)."""
    columns, logs = [], []
    for j in range(W.shape[1]):
        v = W[:, j]
        for q in columns:
            v = v - ca.dot(q, v) * q
        norm = ca.norm_2(v)
        logs.append(ca.log(norm))
        columns.append(v / norm)
    return ca.horzcat(*columns), ca.vertcat(*logs)


def _loop_map(name: str, s: ca.SX, t: ca.SX, params: ca.SX, s_next: ca.SX,
              outputs: ca.SX) -> LoopMap:
    tick = ca.Function(f"{name}_tick", [s, t, params], [s_next, outputs])
    return LoopMap(name, s.shape[0], tick)


@cache
def _law(design: Design) -> ca.Function:
    """(y, x̂, r, Φ, Γ, L) → (command, applied command, x̂⁺): the generated step's graph."""
    y, xhat, r = ca.SX.sym("y", 4), ca.SX.sym("xhat", 9), ca.SX.sym("r", 8)
    Phi, Gamma = ca.SX.sym("Phi", 9, 9), ca.SX.sym("Gamma", 9, OBSERVER_INPUTS)
    L = ca.SX.sym("L", 9, 3)
    outs = step_graph(design, ObserverMatrices(Phi, Gamma), L, y, xhat, r)
    return ca.Function("law", [y, xhat, r, Phi, Gamma, L], list(outs))


PARAMETERS = 1 + 81 + 9 * OBSERVER_INPUTS + 27 + 2  # h, Φ, Γ, L (column-major), m, J ratios


def sampled_parameters(observer: DiscreteObserver, mass_ratio: float = 1.0,
                       inertia_ratio: float = 1.0) -> np.ndarray:
    """The parameter vector of `sampled_loop` for one sampled observer and plant."""
    return np.concatenate([[observer.period], observer.Phi.ravel("F"),
                           observer.Gamma.ravel("F"), observer.L.ravel("F"),
                           [mass_ratio, inertia_ratio]])


@cache
def sampled_loop(design: Design, delay: int = 0) -> LoopMap:
    """The loop that flies, with `delay` whole samples of measurement delay.

    s = (plant x (6), estimate x̂ (9), the last `delay` measurements, oldest first);
    params = `sampled_parameters`: the period, the observer's matrices at that period and
    the plant's mass and inertia as ratios to the design's (the controller is unchanged).
    """
    n = 15 + 4 * delay
    s, t, params = ca.SX.sym("s", n), ca.SX.sym("t"), ca.SX.sym("params", PARAMETERS)
    h, rest = params[0], params[1:]
    Phi = ca.reshape(rest[:81], 9, 9)
    Gamma = ca.reshape(rest[81:81 + 9 * OBSERVER_INPUTS], 9, OBSERVER_INPUTS)
    L = ca.reshape(rest[81 + 9 * OBSERVER_INPUTS:-2], 9, 3)
    ratios = rest[-2:]
    x, xhat, past = s[:6], s[6:15], s[15:]
    now = ca.vertcat(x[0], x[1], wrap_angle(x[4]), x[5])  # the heading sensor's [-π, π)
    y = past[:4] if delay else now
    r = _reference(design, t)
    command, applied, xhat_next = _law(design)(y, xhat, r, Phi, Gamma, L)
    theta = ca.vertcat(design.vehicle.mass * ratios[0], design.vehicle.inertia * ratios[1])
    substeps = design.simulation.substeps
    x_next = rk4(x, applied, theta, ca.DM.zeros(3 * (2 * substeps + 1)), substeps, h)
    s_next = ca.vertcat(x_next, xhat_next, past[4:], now) if delay else ca.vertcat(x_next, xhat_next)
    outputs = ca.vertcat(ca.norm_2(x[:2] - r[:2]), command)
    return _loop_map(f"sampled{delay}", s, t, params, s_next, outputs)


def _continuous_field(design: Design, s: ca.SX, t: ca.SX, ratios: ca.SX) -> tuple[ca.SX, ca.SX]:
    """d/dt (x, x̂) of the continuous-time loop and the unsaturated command (T, τ): the
    generated step's law (its first output does not depend on the observer's matrices)."""
    x = symbols()
    values = symbol_values(design)
    y = ca.vertcat(s[0], s[1], s[4], s[5])
    command = _law(design)(y, s[6:15], _reference(design, t), ca.DM.zeros(9, 9),
                           ca.DM.zeros(9, OBSERVER_INPUTS), ca.DM.zeros(9, 3))[0]
    env = {x.p[0]: s[0], x.p[1]: s[1], x.v[0]: s[2], x.v[1]: s[3], x.psi: s[4], x.w: s[5],
           x.c: ca.cos(s[4]), x.s: ca.sin(s[4]), x.T: command[0], x.tau: command[1],
           x.f_v[0]: 0, x.f_v[1]: 0, x.f_w: 0}
    env |= dict(zip(state_symbols(), ca.vertsplit(s[6:15])))
    true_plant = env | {x.m: design.vehicle.mass * ratios[0], x.J: design.vehicle.inertia * ratios[1]}
    plant, observer = plant_rhs(x), observer_rhs(x, a=3, b=3, zeta_v=x.zeta_v, zeta_w=x.zeta_w)
    rates = [to_casadi(plant[v], true_plant) for v in (*x.p, *x.v, x.psi, x.w)]
    rates += [to_casadi(observer[v].subs(values), env) for v in state_symbols()]
    return ca.vertcat(*rates), command


def continuous_step(design: Design) -> float:
    """The RK4 step of the continuous-time loop: |λ| h ≤ 1 for the fastest observer pole
    (|σ eig C| < 1.75 σ), inside RK4's stability region (2.78) and accurate for the slow
    modes that set the leading exponent; at most 20 ms."""
    fastest = 1.75 * max(design.observer.sigma_v, design.observer.sigma_omega)
    return min(0.02, 1.0 / fastest)


@cache
def continuous_loop(design: Design, step: float) -> LoopMap:
    """The continuous-time loop of Theorem 3 (no sampling, no saturation), one RK4 step of
    `step` seconds per tick; params = (m, J ratios)."""
    s, t, params = ca.SX.sym("s", 15), ca.SX.sym("t"), ca.SX.sym("params", 2)
    field = ca.Function("field", [s, t, params], list(_continuous_field(design, s, t, params)))
    f = lambda state, time: field(state, time, params)[0]  # noqa: E731
    k1 = f(s, t)
    k2 = f(s + step / 2 * k1, t + step / 2)
    k3 = f(s + step / 2 * k2, t + step / 2)
    k4 = f(s + step * k3, t + step)
    s_next = s + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    command = field(s, t, params)[1]
    r = _reference(design, t)
    outputs = ca.vertcat(ca.norm_2(s[:2] - r[:2]), command)
    return _loop_map("continuous", s, t, params, s_next, outputs)


def sampled_observer(design: Design, rate_hz: float) -> DiscreteObserver:
    """The design's sampled observer at another rate."""
    return discretise(design.replace(loop={"rate_hz": rate_hz}))
