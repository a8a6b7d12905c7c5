"""The quasi-periodic flight's torus and metric, in floating point: what `graph` proves with.

The torus X̃(φ) (HARMONICS harmonics of the reference's phase φ = ωt, each heading less its
whole turns per lap) is fitted by least squares to FIT_LAPS laps of the steady flight, then
refined by Gauss-Newton on its coefficients (collocation of the invariance equation
F(X̃(φ), φ) = X̃(φ + νh) at twice as many phases as unknowns per component). The metric field
M(φ) is the phase metric P_k = J_kᵀP_(k+1)J_k/ρ_M² + I run backwards along the rotation's
orbit on the torus (SWEEP_TICKS ticks from P = I), fitted with METRIC_HARMONICS harmonics
of the phase, then taken affine on each phase cell (its value and slope at the cell's
centre). Nothing here is an enclosure: `graph` proves the claims in balls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..analysed_loops import CORE, LINK, fly
from ..steady import AnalysedFlight, headings
from .balls import Tick
from .phase import HARMONICS, basis

__all__ = ["Torus", "fit_torus", "refine", "metric_field", "FIT_LAPS", "SWEEP_TICKS",
           "METRIC_HARMONICS", "NEWTON"]

FIT_LAPS = 5            # laps of the steady flight the torus is first fitted to
NEWTON = 3              # Gauss-Newton steps of the collocation
SWEEP_TICKS = 24_000    # the metric's backward sweep along the torus
METRIC_KEEP = 3_000     # its first ticks, the fit's samples (the sweep forgets P = I by then)
METRIC_HARMONICS = 12


@dataclass(frozen=True)
class Torus:
    """X̃(φ) = basis(φ) · coefficients + φ τ; ω the phase's rate (rad/s), νh = ω h a tick's."""

    coefficients: np.ndarray  # (2H+1) × n
    turns: np.ndarray         # τ, whole turns per lap of each component
    omega: float
    h: float

    @property
    def step(self) -> float:
        return self.omega * self.h

    def at(self, phases: np.ndarray) -> np.ndarray:
        return basis(phases) @ self.coefficients + np.outer(phases, self.turns)

    def vector(self) -> np.ndarray:
        """The phase function's coefficient input: the coefficients column-major, then τ."""
        return np.concatenate([self.coefficients.ravel(order="F"), self.turns])


def fit_torus(flight: AnalysedFlight, lap_s: float) -> Torus:
    """X̃ fitted by least squares to FIT_LAPS laps flown from here (on copies)."""
    ticks = int(math.ceil(FIT_LAPS * lap_s / flight.h))
    times = flight.t + np.arange(ticks) * flight.h
    rows = np.hstack([flight.r(times), np.full((ticks, 1), LINK["measured"])])
    states = [flight.s[:CORE].copy()]
    for row in rows[:-1]:
        states.append(fly(flight.substeps, flight.loop, states[-1], row[None, :], flight.params)[0])
    omega = 2 * math.pi / lap_s
    phase = omega * times
    x, head = np.array(states), headings(CORE)
    x[:, head] = np.unwrap(x[:, head], axis=0)  # the estimate's heading is kept in [-π, π)
    turns = np.zeros(CORE)
    turns[head] = np.round((x[-1, head] - x[0, head]) / (phase[-1] - phase[0]))
    coefficients = np.linalg.lstsq(basis(phase), x - np.outer(phase, turns), rcond=None)[0]
    return Torus(coefficients, turns, omega, flight.h)


def _wrapped(d: np.ndarray) -> np.ndarray:
    """d with each heading's difference taken in [-π, π)."""
    head = headings(CORE)
    d[..., head] = np.remainder(d[..., head] + math.pi, 2 * math.pi) - math.pi
    return d


def residual(tick: Tick, flight: AnalysedFlight, torus: Torus, phases: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """F(X̃(φ), φ) − X̃(φ + νh) (headings mod 2π) and ∂F/∂x at the phases, floating point."""
    rows = flight.r(phases / torus.omega)
    values, jacobians = zip(*(tick.floats(x, np.append(row, LINK["measured"]), flight.params)
                              for x, row in zip(torus.at(phases), rows)))
    return _wrapped(np.array(values) - torus.at(phases + torus.step)), np.array(jacobians)


def refine(tick: Tick, flight: AnalysedFlight, torus: Torus) -> tuple[Torus, float]:
    """NEWTON Gauss-Newton steps of the collocation; the torus and its largest residual."""
    size = 2 * HARMONICS + 1
    phases = 2 * math.pi * (np.arange(2 * size) + 0.5) / (2 * size)
    here, there = basis(phases), basis(phases + torus.step)
    for _ in range(NEWTON):
        g, jacobians = residual(tick, flight, torus, phases)
        slope = np.vstack([np.kron(j, b) - np.kron(np.eye(CORE), c)
                           for j, b, c in zip(jacobians, here, there)])
        step = np.linalg.lstsq(slope, g.ravel(), rcond=None)[0]
        torus = Torus(torus.coefficients - step.reshape(CORE, size).T, torus.turns, torus.omega,
                      torus.h)
    return torus, float(np.abs(residual(tick, flight, torus, phases)[0]).max())


@dataclass(frozen=True)
class MetricField:
    """M(φ) from Fourier coefficients of its upper triangle."""

    coefficients: np.ndarray  # (2K+1) × n(n+1)/2

    def at(self, phase: float, order: int = 0) -> np.ndarray:
        """M(φ) (order 0) or dM/dφ (order 1), symmetric."""
        m = np.arange(1, METRIC_HARMONICS + 1)
        if order == 0:
            row = np.concatenate([[1.0], np.cos(m * phase), np.sin(m * phase)])
        else:
            row = np.concatenate([[0.0], -m * np.sin(m * phase), m * np.cos(m * phase)])
        values, out = row @ self.coefficients, np.zeros((CORE, CORE))
        upper = np.triu_indices(CORE)
        out[upper] = values
        out.T[upper] = values
        return out


def metric_field(tick: Tick, flight: AnalysedFlight, torus: Torus, rho: float) -> MetricField:
    """The phase metric of weight ρ along the rotation's orbit on X̃, fitted in the phase."""
    phases = np.remainder(np.arange(SWEEP_TICKS) * torus.step, 2 * math.pi)
    rows = np.hstack([flight.r(phases / torus.omega), np.full((SWEEP_TICKS, 1), LINK["measured"])])
    states = torus.at(phases)
    eye, p, kept = np.eye(CORE), np.eye(CORE), []
    for k in range(SWEEP_TICKS - 1, -1, -1):
        j = tick.floats(states[k], rows[k], flight.params)[1]
        p = j.T @ p @ j / rho**2 + eye
        p = (p + p.T) / 2
        if k < METRIC_KEEP:
            kept.append(p[np.triu_indices(CORE)])
    samples = phases[:METRIC_KEEP]
    fitted = np.linalg.lstsq(basis(samples, METRIC_HARMONICS), np.array(kept[::-1]), rcond=None)[0]
    return MetricField(fitted)
