"""The quasi-periodic flight (a reference whose lap is not a whole number of ticks): what
is built of its proof, and where it stops.

Built: the steady flight's invariant torus X(φ) fitted with harmonics of the reference's
phase φ (the headings less their whole turns per lap), and its one-tick defect
‖F(X(φ), φ) − X(φ + νh)‖ measured in floating point. Not built: the tube over phase cells
(Taylor models in φ, the torus refined beyond double precision), so the torus is reported
"not proved" with the measured defect, never as a proof.
"""

from __future__ import annotations

import math

import numpy as np

from ..flights import CORE, LINK
from ..shooting import lap_difference
from ..steady import AnalysedFlight, headings
from .balls import Tick
from .result import Step

__all__ = ["torus_steps", "HARMONICS", "FIT_LAPS", "fit_torus", "torus_defect"]

HARMONICS = 20   # of the phase, per component
FIT_LAPS = 5     # laps of the steady flight the torus is fitted to


def _basis(phases: np.ndarray) -> np.ndarray:
    m = np.arange(1, HARMONICS + 1)
    return np.hstack([np.ones((len(phases), 1)), np.cos(np.outer(phases, m)), np.sin(np.outer(phases, m))])


def fit_torus(flight: AnalysedFlight, lap_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(coefficients (2H+1 × n), turns per lap of each component) of X(φ) fitted by least
    squares to FIT_LAPS laps flown from here; φ = 2π t / lap_s."""
    ticks = int(math.ceil(FIT_LAPS * lap_s / flight.h))
    times, states = [], []
    for _ in range(ticks):
        times.append(flight.t)
        states.append(flight.s[:CORE].copy())
        flight.window(1)
    phase = 2 * math.pi * np.array(times) / lap_s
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


def torus_steps(tick: Tick, flight: AnalysedFlight, lap_s: float) -> list[Step]:
    """The torus fitted and measured; its tube not proved (see the module's docstring)."""
    coefficients, turns = fit_torus(flight, lap_s)
    defect = torus_defect(tick, flight, lap_s, coefficients, turns)
    fitted = Step("torus fit", True, f"the steady flight fits an invariant torus X(φ) of "
                  f"{HARMONICS} harmonics with a one-tick defect {defect:.2g} (floating point, "
                  f"not an enclosure)", {"harmonics": HARMONICS, "float_defect": defect,
                                         "ticks_per_lap": lap_s / flight.h})
    return [fitted, Step("torus tube", False, "the tube over phase cells (Taylor models in "
                         "the phase, the torus refined beyond double precision) is not built "
                         "in this version: no enclosure of the quasi-periodic flight")]
