"""What a radio link and real actuators do to a flight: lost measurements (in bursts, a
Gilbert-Elliott chain), position outliers, heading marker swaps (ψ + π), jitter of the
sample time, and first-order actuator lag.

Lost measurements, outliers and swaps are written into the measurement noise (NaN for a
lost packet, an offset for the others), so the Python and the C loop see them alike; the
jitter and the lag need the loop's state and are applied there. Each kind of fault draws
from its own generator seeded from the flight's seed, so the flight's other randomness is
the same with or without faults and the draws do not depend on how the ticks are chunked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..design import Scenario
from ..layout import MEASUREMENT, PLANT

__all__ = ["LinkFaults", "lag_factors", "lagged", "RATES", "switch_probabilities"]

P, PSI = MEASUREMENT.slice("p"), MEASUREMENT.offset("psi")
# Each measured real's rate in the plant state (p: v, ψ: ω; ω's rate is not in the state),
# for a sample taken δ late: y(t + δ) ≈ y(t) + ẏ(t) δ.
_RATE_OF = {"p": "v", "psi": "omega"}
RATES = [(i, PLANT.indices([_RATE_OF[f.name]])[j])
         for f in MEASUREMENT.fields if f.name in _RATE_OF
         for j, i in enumerate(range(*MEASUREMENT.slice(f.name).indices(MEASUREMENT.size)))]


def switch_probabilities(loss: float, burst: float) -> tuple[float, float]:
    """Gilbert-Elliott chain with stationary loss `loss` and mean burst `burst` ticks:
    (P(good → lost), P(lost → good)) per tick."""
    leave = 1.0 / burst
    return loss * leave / (1.0 - loss), leave


@dataclass
class LinkFaults:
    """The link faults of one flight of `runs` noise streams, drawn chunk by chunk."""

    scenario: Scenario
    runs: int
    seed: int
    _lost: np.ndarray = field(init=False)
    _rngs: dict = field(init=False)

    def __post_init__(self) -> None:
        self._rngs = {kind: np.random.default_rng([self.seed, k]) for k, kind in
                      enumerate(("loss", "outlier", "angle", "flip", "jitter"), start=1)}
        self._lost = self._rngs["loss"].random(self.runs) < self.scenario.loss

    def apply(self, noise: np.ndarray) -> np.ndarray | None:
        """Write the faults of the next len(noise) ticks into `noise` (ticks, runs, 4) in
        place; the sample-time offsets δ (ticks, runs) in s, or None without jitter."""
        s, ticks = self.scenario, noise.shape[0]
        if s.loss > 0:
            noise[self._losses(ticks)] = np.nan
        if s.outliers > 0:
            hit = self._rngs["outlier"].random((ticks, self.runs)) < s.outliers
            angle = self._rngs["angle"].uniform(0.0, 2 * np.pi, (ticks, self.runs))
            offset = s.outlier_m * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
            noise[..., P] = np.where(hit[..., None], noise[..., P] + offset, noise[..., P])
        if s.heading_flip > 0:
            flip = self._rngs["flip"].random((ticks, self.runs)) < s.heading_flip
            noise[..., PSI] = np.where(flip, noise[..., PSI] + np.pi, noise[..., PSI])
        if s.jitter > 0:
            return self._rngs["jitter"].uniform(-s.jitter / 2, s.jitter / 2, (ticks, self.runs))
        return None

    def _losses(self, ticks: int) -> np.ndarray:
        """(ticks, runs): whether each tick's measurement is lost, the chain carried on."""
        enter, leave = switch_probabilities(self.scenario.loss, self.scenario.loss_burst)
        draws = self._rngs["loss"].random((ticks, self.runs))
        lost = chain_states(self._lost, draws >= leave, draws < enter)
        if ticks:
            self._lost = lost[-1]
        return lost


def chain_states(start: np.ndarray, stays: np.ndarray, enters: np.ndarray) -> np.ndarray:
    """(ticks, runs) states of the two-state chain s_j = stays_j if s_{j-1} else enters_j,
    from `start` (runs,), without a loop over the ticks.

    Where stays_j = enters_j the state is set whatever it was; where only enters_j holds it
    flips; otherwise it holds. So each state is the value of the last setting tick (or
    `start`) flipped once per flip since."""
    ticks = stays.shape[0]
    sets = np.vstack([np.ones_like(start, bool), stays == enters])
    values = np.vstack([start, stays])
    flips = np.cumsum(np.vstack([np.zeros_like(start, bool), enters & ~stays]), axis=0)
    rows = np.arange(ticks + 1)[:, None] * np.ones(start.shape, int)
    last = np.maximum.accumulate(np.where(sets, rows, 0), axis=0)
    columns = np.arange(start.size)[None, :]
    states = values[last, columns] ^ ((flips - flips[last, columns]) % 2 == 1)
    return states[1:]


def lag_factors(scenario: Scenario, period: float) -> np.ndarray | None:
    """Per command channel, the fraction α = 1 - e^{-h/τ} by which the actuator moves to
    the command each tick (1 for no lag), or None when neither channel lags."""
    if not any(scenario.actuator_lag):
        return None
    return np.array([1.0 - np.exp(-period / tau) if tau > 0 else 1.0
                     for tau in scenario.actuator_lag])


def lagged(actuators: np.ndarray, command: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """The actuators (runs, 2) moved towards `command` by α, in place (α = 1: the command
    itself, to the bit): what the plant receives over the tick."""
    actuators[:] = np.where(alpha == 1.0, command, actuators + alpha * (command - actuators))
    return actuators
