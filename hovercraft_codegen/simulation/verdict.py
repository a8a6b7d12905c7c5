"""Whether a flight is kept or lost, and why: non-finite values, divergence, or steady-state
saturation. One verdict for `simulate`, its Monte Carlo, tuning and the sampled-loop analysis.

Divergence: once steady, ‖z1‖ must stay within DIVERGENCE_FACTOR times the neighbourhood
‖δ‖/k1 that the analysis predicts with exact estimates (0.75 m for the paper's gains).
Saturation: at most [simulation] max_saturated_fraction of the steady-state ticks may have a
command clipped by [limits].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import Design
from .tracking import predicted_neighbourhood

__all__ = ["DIVERGENCE_FACTOR", "Verdict", "divergence_bound", "flight_verdicts"]

DIVERGENCE_FACTOR = 10.0


def divergence_bound(design: Design) -> float:
    """The largest steady-state ‖z1‖ of a flight that is kept (m)."""
    return DIVERGENCE_FACTOR * predicted_neighbourhood(design)


@dataclass(frozen=True)
class Verdict:
    passed: bool
    reasons: tuple[str, ...]

    @property
    def word(self) -> str:
        return "pass" if self.passed else "fail"


def flight_verdicts(design: Design, finite: np.ndarray, max_z1_steady: np.ndarray,
                    saturated_steady: np.ndarray) -> list[Verdict]:
    """One verdict per run from its finiteness, steady-state peak ‖z1‖ and steady-state
    fraction of saturated ticks."""
    bound = divergence_bound(design)
    allowed = design.simulation.max_saturated_fraction
    verdicts = []
    for ok, z1, saturated in zip(finite, max_z1_steady, saturated_steady):
        reasons = []
        if not ok:
            reasons.append("non-finite values in the flight")
        elif not z1 <= bound:
            reasons.append(f"diverged: steady-state ‖z1‖ reaches {z1:.4g} m, beyond "
                           f"{DIVERGENCE_FACTOR:g} ‖δ‖/k1 = {bound:.4g} m")
        if saturated > allowed:
            reasons.append(f"saturated on {saturated:.1%} of the steady-state ticks "
                           f"(allowed {allowed:.1%})")
        verdicts.append(Verdict(not reasons, tuple(reasons)))
    return verdicts
