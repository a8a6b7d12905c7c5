"""The proof for a reference whose lap is a whole number N of ticks: the periodic flight.

The periodic flight found by shooting (`shooting`) is refined in ball arithmetic (Newton on
the lap map at the working precision), then covered by a tube of N cells: the cell of tick
k is the ball ‖x − X_k‖_{P_k} ≤ r in the metric P_k = J_kᵀP_{k+1}J_k/ρ² + I (periodic in k,
solved exactly around the lap). Each tick maps its cell into the next (the mean-value form:
‖F(X_k) − X_{k+1}‖_{P_{k+1}} + ρ r ≤ r with ρ²P_k − JᵀP_{k+1}J ≻ 0 for every J of the tick's
Jacobian on the cell, by Cholesky in balls), so the lap map maps the first cell into itself,
a contraction by ρᴺ: Krawczyk's test for the lap map with C = −I. The periodic flight is
then unique in the tube and attracts it, and every multiplier |μ| ≤ ρᴺ.
"""

from __future__ import annotations

import math

import numpy as np
from flint import arb, arb_mat
from scipy.linalg import solve_discrete_lyapunov

from ..analysed_loops import CORE, LINK
from ..shooting import periodic_flight
from ..steady import AnalysedFlight, headings
from .balls import Tick, Undecided, ball_matrix, balls, precision, upper
from .linear import contraction
from .result import Progress, Step

__all__ = ["periodic_steps", "Ticks", "tube", "norm_bound", "RHO_SHARE", "RADII", "SHOOT"]

RHO_SHARE = 0.05           # ρ = a + RHO_SHARE (1 − a), a = |μ|^(1/N) the mean rate per tick
RADII = (1e-10, 1e-12, 1e-14)  # tube radii tried, in the metric's norm
SHOOT = 1e-13              # the floating-point shooting's tolerance before the refinement
REFINE = 2                 # Newton steps on the lap map in balls


class Ticks:
    """N ticks of a flight from its time now: references, the parameters, the closed tick."""

    def __init__(self, tick: Tick, flight: AnalysedFlight, ticks: int):
        self.tick, self.n = tick, ticks
        rows = flight.r(flight.t + np.arange(ticks) * flight.h)
        self.rows = np.hstack([rows, np.full((ticks, 1), LINK["measured"])])
        self.params, self.ball_params = flight.params, balls(flight.params)
        self.ball_rows = [balls(row) for row in self.rows]

    def states(self, start: list[arb]) -> list[list[arb]]:
        """X_0 … X_N in balls, each tick from the midpoint of the one before."""
        out = [start]
        for k in range(self.n):
            out.append([v.mid() for v in self.tick.value(out[-1], self.ball_rows[k], self.ball_params)[0]])
        return out

    def jacobians(self, states: list[list[arb]]) -> list[np.ndarray]:
        return [self.tick.floats(np.array([float(v) for v in x]), row, self.params)[1]
                for x, row in zip(states, self.rows)]


def _shift(end: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The whole turns (2π m) the headings gain over the lap."""
    head = headings(CORE)
    turns = np.zeros(CORE)
    turns[head] = np.round((end[head] - start[head]) / (2 * math.pi))
    return turns


def _refined(lap: Ticks, start: np.ndarray) -> tuple[list[list[arb]], np.ndarray, np.ndarray]:
    """The periodic flight's states in balls (Newton on X ↦ Φ(X) − X − 2πm in balls, the
    monodromy in floats), their Jacobians, and the turns m."""
    x = [arb(float(v)) for v in start]
    for _ in range(REFINE):
        states = lap.states(x)
        jac = lap.jacobians(states[:-1])
        monodromy = np.eye(CORE)
        for j in jac:
            monodromy = j @ monodromy
        turns = _shift(np.array([float(v) for v in states[-1]]), start)
        g = [e - s - arb.pi() * 2 * int(m) for e, s, m in zip(states[-1], x, turns)]
        step = np.linalg.solve(monodromy - np.eye(CORE), [float(v.mid()) for v in g])
        x = [(v - arb(float(d))).mid() for v, d in zip(x, step)]
    states = lap.states(x)
    end = np.array([float(v) for v in states[-1]])
    return states, np.array(lap.jacobians(states[:-1])), _shift(end, start)


def _metrics(jacobians: np.ndarray, rho: float) -> list[np.ndarray]:
    """P_0 … P_N, P_N = P_0: P_k = J_kᵀP_{k+1}J_k/ρ² + I, P_0 solved around the lap."""
    n, eye = len(jacobians), np.eye(CORE)
    sweep, lap = np.zeros((CORE, CORE)), eye
    for k in range(n - 1, -1, -1):
        sweep = jacobians[k].T @ sweep @ jacobians[k] / rho**2 + eye
        lap = lap @ jacobians[k] / rho
    out = [solve_discrete_lyapunov(lap.T, sweep)]  # P_0 = Aᵀ P_0 A + sweep, A = Φ/ρᴺ
    for k in range(n - 1, 0, -1):
        out.insert(0, jacobians[k].T @ out[0] @ jacobians[k] / rho**2 + eye)
    out = [out[-1], *out]
    return [(m + m.T) / 2 for m in out]


def norm_bound(d: list[arb], p: arb_mat) -> float:
    """An upper bound of ‖d‖_P = (dᵀPd)^½."""
    column = arb_mat([[v] for v in d])
    return math.nextafter(math.sqrt(upper((column.transpose() * p * column)[0, 0])), math.inf)


def _cell_widths(p: arb_mat, radius: float) -> list[float]:
    """Half-widths of a box holding the ball ‖v‖_P ≤ radius: radius (P⁻¹)_ii^½."""
    inverse = p.inv()
    return [radius * math.sqrt(upper(inverse[i, i])) for i in range(p.nrows())]


def _tube_step(lap: Ticks, k: int, centre: list[arb], target: list[arb], metrics: tuple[arb_mat, arb_mat],
               rho: float, radius: float) -> str | None:
    """Whether tick k maps its cell into the next (None), else why not."""
    row, params = lap.ball_rows[k], lap.ball_params
    defect = [a - b for a, b in zip(lap.tick.value(centre, row, params)[0], target)]
    slack = norm_bound(defect, metrics[1])
    if not slack + rho * radius <= radius:
        return f"tick {k}: the defect {slack:.3g} exceeds (1 − ρ) r = {(1 - rho) * radius:.3g}"
    box = [c + arb(0, w) for c, w in zip(centre, _cell_widths(metrics[0], radius))]
    try:
        jacobian = lap.tick.balls(box, row, params)[1]
    except Undecided as why:
        return f"tick {k}: {why}"
    pivot = contraction(jacobian, rho, *metrics)
    return None if pivot is None else (f"tick {k}: ρ²P_k − JᵀP_(k+1)J ≻ 0 fails (Cholesky pivot "
                                       f"{pivot}) on the cell")


def tube(lap: Ticks, states: list[list[arb]], targets: list[list[arb]], metrics: list[np.ndarray],
         rho: float, progress: Progress | None) -> tuple[float | None, str]:
    """The first radius of RADII for which each tick k < len(targets) maps its cell about
    states[k] into the cell about targets[k] (metrics P_k, P_(k+1)), or None and why the
    last radius failed."""
    exact = [ball_matrix(m) for m in metrics]
    why = ""
    for radius in RADII:
        for k, target in enumerate(targets):
            why = _tube_step(lap, k, states[k], target, (exact[k], exact[k + 1]), rho, radius)
            if progress is not None:
                progress(1, len(targets), f"r = {radius:g}")
            if why is not None:
                break
        else:
            return radius, ""
    return None, why


def _shot(flight: AnalysedFlight, ticks: int, settle_s: float) -> tuple[Step, np.ndarray | None, float]:
    """The periodic flight of one lap by shooting (floating point) after settle_s of flight."""
    for _ in range(max(1, math.ceil(settle_s / (ticks * flight.h)))):
        flight.window(ticks)
    orbit = periodic_flight(flight.lap_map(ticks), flight.s, headings(CORE), SHOOT)
    if orbit is None:
        return Step("periodic flight", False, f"shooting found no periodic flight of one lap "
                    f"({ticks} ticks) to {SHOOT:g}"), None, math.nan
    if not orbit.stable:
        return Step("periodic flight", False, f"the periodic flight of one lap has a multiplier "
                    f"|μ| = {orbit.radius:.6g} (floating point), not below 1"), None, orbit.radius
    return Step("periodic flight", True, f"found by shooting (residual {orbit.residual:.1e}), "
                f"largest multiplier |μ| = {orbit.radius:.6g} (floating point)"), orbit.state, orbit.radius


def periodic_steps(tick: Tick, flight: AnalysedFlight, ticks: int, *, bits: int, settle_s: float,
                   progress: Progress | None = None) -> tuple[list[Step], int]:
    """The periodic flight's steps: found, its tube, the lap map; and the cells used."""
    if flight.size != CORE:
        return [Step("periodic flight", False, "the prover flies no measurement delay (the "
                     "nominal scenario has one)")], 0
    first, start, mu = _shot(flight, ticks, settle_s)
    if start is None:
        return [first], 0
    lap = Ticks(tick, flight, ticks)
    with precision(bits):
        states, jacobians, turns = _refined(lap, start)
        closure = max(upper(abs(e - s - arb.pi() * 2 * int(m)))
                      for e, s, m in zip(states[-1], states[0], turns))
        mean = mu ** (1 / ticks)
        rho = mean + RHO_SHARE * (1 - mean)
        metrics = _metrics(jacobians, rho)
        closing = [x + arb.pi() * 2 * int(m) for x, m in zip(states[0], turns)]
        radius, why = tube(lap, states, [*states[1:-1], closing], metrics, rho, progress)
    refined = Step("refinement", True, f"the periodic flight refined at {bits} bits: lap residual "
                   f"≤ {closure:.2g}", {"lap_residual": closure})
    if radius is None:
        return [first, refined, Step("tube", False, why, {"rho": rho, "radii_tried": list(RADII)})], ticks
    bound = arb(rho) ** ticks
    exponent = upper(arb(rho).log() / arb(flight.h))
    figures = {"rho": rho, "tube_radius": radius, "cells": ticks, "float_multiplier": mu,
               "multiplier_bound": upper(bound), "exponent_upper_per_s": exponent,
               "metric_condition_max": max(float(np.linalg.cond(m)) for m in metrics)}
    return [first, refined,
            Step("tube", True, f"each of the {ticks} ticks maps its cell ‖x − X_k‖_(P_k) ≤ {radius:g} "
                 f"into the next, contracting by ρ = {rho:.7g}", figures),
            Step("lap map", True, f"a unique periodic flight in the first cell, attracting the "
                 f"tube; every multiplier |μ| ≤ ρᴺ = {upper(bound):.6g}, every exponent ≤ "
                 f"{exponent:.6g} /s", figures)], ticks
