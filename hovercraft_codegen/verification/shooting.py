"""The periodic steady flight of a sampled loop, found rather than waited for: Newton's
method on the period map x ↦ Φ_N(x) − x, the map's Jacobian (the monodromy matrix, the
product of the tick Jacobians over the N ticks) flown with it; the monodromy matrix's
eigenvalues at the fixed point (the Floquet multipliers) decide its local stability.

Headings are angles: a flight that turns once per lap comes back to its heading plus 2π,
so their differences are taken modulo 2π.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Orbit", "LapMap", "periodic_flight", "SHOOT_TOLERANCE", "MAX_NEWTON"]

SHOOT_TOLERANCE = 1e-10   # ‖Φ_N(x) − x‖ relative to max(1, ‖x‖) at the fixed point
MAX_NEWTON = 12           # iterations before the shooting gives up
MAX_STEP = 0.5            # largest Newton step (state units), larger ones are shortened

# x ↦ (Φ_N(x), outputs over the N ticks (3 × N), ∂Φ_N/∂x), or None when the flight is lost
LapMap = Callable[[np.ndarray], "tuple[np.ndarray, np.ndarray, np.ndarray] | None"]


@dataclass(frozen=True)
class Orbit:
    """A fixed point of the period map: the state at the lap's start, the multipliers
    (by modulus, descending) and their eigenvectors, the outputs along the lap."""

    state: np.ndarray
    multipliers: np.ndarray
    vectors: np.ndarray
    outputs: np.ndarray
    iterations: int
    residual: float

    @property
    def radius(self) -> float:
        """The largest multiplier's modulus: below 1, the periodic flight is locally stable."""
        return float(np.abs(self.multipliers[0]))

    @property
    def stable(self) -> bool:
        return self.radius < 1.0

    def leading_direction(self) -> np.ndarray:
        """A real unit vector of the largest multiplier's eigenspace."""
        vector = self.vectors[:, 0]
        part = vector.real if np.linalg.norm(vector.real) >= np.linalg.norm(vector.imag) else vector.imag
        return part / np.linalg.norm(part)


def lap_difference(end: np.ndarray, start: np.ndarray, headings: Sequence[int]) -> np.ndarray:
    """Φ_N(x) − x, the headings' differences in [-π, π)."""
    g = end - start
    index = list(headings)
    g[index] = np.remainder(g[index] + math.pi, 2 * math.pi) - math.pi
    return g


def periodic_flight(lap: LapMap, start: np.ndarray, headings: Sequence[int],
                    tolerance: float = SHOOT_TOLERANCE) -> Orbit | None:
    """Newton from `start` on the period map; the orbit, or None when the iteration does
    not reach `tolerance` within MAX_NEWTON steps (or the flight is lost on the way)."""
    x = np.array(start, dtype=float)
    eye = np.eye(len(x))
    for iteration in range(MAX_NEWTON + 1):
        flown = lap(x)
        if flown is None:
            return None
        end, outputs, monodromy = flown
        g = lap_difference(end, x, headings)
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(monodromy))):
            return None
        residual = float(np.linalg.norm(g)) / max(1.0, float(np.linalg.norm(x)))
        if residual <= tolerance:
            values, vectors = np.linalg.eig(monodromy)
            order = np.argsort(-np.abs(values))
            return Orbit(x, values[order], vectors[:, order], outputs, iteration, residual)
        if iteration == MAX_NEWTON:
            return None
        step = np.linalg.lstsq(monodromy - eye, -g, rcond=None)[0]
        size = float(np.linalg.norm(step))
        x = x + (step if size <= MAX_STEP else step * (MAX_STEP / size))
    return None
