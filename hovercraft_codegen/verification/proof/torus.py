"""The quasi-periodic flight (a reference whose lap is not a whole number of ticks): what
is built of its proof, and where it stops.

Built: the steady flight's invariant torus X(φ) fitted with harmonics of the reference's
phase φ (the headings less their whole turns per lap), its one-tick defect
‖F(X(φ), φ) − X(φ + νh)‖ measured in floating point; the phase-dependent metric
P_k = J_kᵀP_(k+1)J_k/ρ² + I run backwards along the flight; and, with it, the tube over one
lap of ticks of the flight proved in balls (`orbit.tube`: each tick maps its cell into the
next, contracting by ρ), a claim over a finite horizon. Not built: the tube over phase
cells covering the lap (Taylor models in φ, the torus refined beyond double precision), so
the invariant torus is reported "not proved", never as a proof.
"""

from __future__ import annotations

import math

import numpy as np
from flint import arb

from ..analysed_loops import CORE, LINK, fly
from ..shooting import lap_difference
from ..steady import AnalysedFlight, headings
from .balls import Tick, precision
from .orbit import RHO_SHARE, Ticks, tube
from .result import Progress, Step

__all__ = ["torus_steps", "finite_tube", "HARMONICS", "FIT_LAPS", "METRIC_AHEAD", "fit_torus",
           "torus_defect"]

HARMONICS = 20   # of the phase, per component
FIT_LAPS = 5     # laps of the steady flight the torus is fitted to
METRIC_AHEAD = 4  # the metric runs backwards from this many times the tube's ticks ahead


def _basis(phases: np.ndarray) -> np.ndarray:
    m = np.arange(1, HARMONICS + 1)
    return np.hstack([np.ones((len(phases), 1)), np.cos(np.outer(phases, m)), np.sin(np.outer(phases, m))])


def fit_torus(flight: AnalysedFlight, lap_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(coefficients (2H+1 × n), turns per lap of each component) of X(φ) fitted by least
    squares to FIT_LAPS laps flown from here (copies); φ = 2π t / lap_s."""
    ticks = int(math.ceil(FIT_LAPS * lap_s / flight.h))
    times = flight.t + np.arange(ticks) * flight.h
    rows = np.hstack([flight.r(times), np.full((ticks, 1), LINK["measured"])])
    states = [flight.s[:CORE].copy()]
    for row in rows[:-1]:
        states.append(fly(flight.substeps, flight.loop, states[-1], row[None, :], flight.params)[0])
    phase = 2 * math.pi * times / lap_s
    x, head = np.array(states), headings(CORE)
    x[:, head] = np.unwrap(x[:, head], axis=0)  # the estimate's heading is kept in [-π, π)
    turns = np.zeros(CORE)
    turns[head] = np.round((x[-1, head] - x[0, head]) / (phase[-1] - phase[0]))
    coefficients = np.linalg.lstsq(_basis(phase), x - np.outer(phase, turns), rcond=None)[0]
    return coefficients, turns


def _torus(coefficients: np.ndarray, turns: np.ndarray, phases: np.ndarray) -> np.ndarray:
    return _basis(phases) @ coefficients + np.outer(phases, turns)


def torus_defect(tick: Tick, flight: AnalysedFlight, lap_s: float, coefficients: np.ndarray,
                 turns: np.ndarray, samples: int = 200) -> float:
    """max over `samples` phases of ‖F(X(φ), φ) − X(φ + νh)‖ (floating point)."""
    phases = 2 * math.pi * (np.arange(samples) + 0.5) / samples
    rows = flight.r(phases * lap_s / (2 * math.pi))
    start, end = _torus(coefficients, turns, phases), _torus(coefficients, turns,
                                                            phases + 2 * math.pi * flight.h / lap_s)
    worst = 0.0
    for x, row, target in zip(start, rows, end):
        nxt = tick.floats(x, np.append(row, LINK["measured"]), flight.params)[0]
        worst = max(worst, float(np.linalg.norm(lap_difference(nxt, target, headings(CORE)))))
    return worst


def _sweep(jacobians: np.ndarray, rho: float) -> list[np.ndarray]:
    """P_0 … P_K by P_k = J_kᵀP_(k+1)J_k/ρ² + I backwards from P_K = I, symmetrised."""
    out = [np.eye(CORE)]
    for j in jacobians[::-1]:
        p = j.T @ out[0] @ j / rho**2 + np.eye(CORE)
        out.insert(0, (p + p.T) / 2)
    return out


def _rate(jacobians: np.ndarray) -> float:
    """The mean per-tick multiplier of the Jacobians' product: its spectral radius^(1/K)
    (the product kept scaled)."""
    product, logs = np.eye(CORE), 0.0
    for j in jacobians:
        product = j @ product
        scale = float(np.abs(product).max())
        product, logs = product / scale, logs + math.log(scale)
    radius = float(np.abs(np.linalg.eigvals(product)).max())
    return math.exp((logs + math.log(radius)) / len(jacobians))


def finite_tube(tick: Tick, flight: AnalysedFlight, cells: int, *, progress: Progress | None = None
                ) -> Step:
    """The tube over the next `cells` ticks of the flight proved in balls, the metric run
    backwards from METRIC_LAPS × cells ticks ahead."""
    ahead = Ticks(tick, flight, METRIC_AHEAD * cells)
    states = ahead.states([arb(float(v)) for v in flight.s[:CORE]])
    jacobians = np.array(ahead.jacobians(states[:-1]))
    mean = _rate(jacobians)
    rho = mean + RHO_SHARE * (1 - mean)
    metrics = _sweep(jacobians, rho)
    norms = [float(np.linalg.norm(np.linalg.cholesky(metrics[k + 1]).T @ j @
                                  np.linalg.inv(np.linalg.cholesky(metrics[k]).T), 2))
             for k, j in enumerate(jacobians[:cells])]
    radius, why = tube(ahead, states, states[1:cells + 1], metrics, rho, progress)
    figures = {"rho": rho, "cells": cells, "float_norm_max": max(norms), "tube_radius": radius}
    if radius is None:
        return Step("finite tube", False, why, figures)
    return Step("finite tube", True, f"over the next {cells} ticks of the steady flight each tick "
                f"maps its cell ‖x − X_k‖_(P_k) ≤ {radius:g} into the next, contracting by ρ = "
                f"{rho:.7g} (the phase metric's per-tick norms ≤ {max(norms):.6g} in floating "
                "point): a finite horizon, not the torus", figures)


def torus_steps(tick: Tick, flight: AnalysedFlight, lap_s: float, *, bits: int,
                progress: Progress | None = None) -> tuple[list[Step], int]:
    """The torus fitted and measured, one lap's tube proved; the torus's tube over phase
    cells not (see the module's docstring). The cells used."""
    coefficients, turns = fit_torus(flight, lap_s)
    defect = torus_defect(tick, flight, lap_s, coefficients, turns)
    fitted = Step("torus fit", True, f"the steady flight fits an invariant torus X(φ) of "
                  f"{HARMONICS} harmonics with a one-tick defect {defect:.2g} (floating point, "
                  f"not an enclosure)", {"harmonics": HARMONICS, "float_defect": defect,
                                         "ticks_per_lap": lap_s / flight.h})
    cells = int(math.ceil(lap_s / flight.h))
    with precision(bits):
        horizon = finite_tube(tick, flight, cells, progress=progress)
    return [fitted, horizon, Step("torus tube", False, "the tube over phase cells covering the "
                                  "lap (Taylor models in the phase, the torus refined beyond double "
                                  "precision) is not built in this version: no enclosure of the "
                                  "invariant torus")], cells
