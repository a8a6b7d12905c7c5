"""What a scenario of the design file makes of a flight: the disturbance (f_v, f_ω) over
time, its per-run randomness, and the initial state of the true plant."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import Scenario
from ..layout import PLANT

__all__ = ["DisturbanceDraw", "RANDOM_COMPONENTS", "draw_disturbance", "disturbance",
           "initial_state"]

RANDOM_COMPONENTS = 4  # sinusoids summed by a `random` disturbance


@dataclass(frozen=True)
class DisturbanceDraw:
    """Per-run randomness of a disturbance: amplitude scale, phases, frequencies."""

    scale: np.ndarray   # (N, 1)
    phase: np.ndarray   # (N, 3, K)
    freq: np.ndarray    # (N, 3, K) rad/s


def draw_disturbance(scenario: Scenario, runs: int, rng: np.random.Generator) -> DisturbanceDraw:
    """Phases, frequencies and (for more than one run) amplitude scales of `runs` flights."""
    k = RANDOM_COMPONENTS if scenario.disturbance == "random" else 1
    if runs == 1:
        phase = np.zeros((1, 3, k)) if k == 1 else rng.uniform(0, 2 * np.pi, (1, 3, k))
        scale = np.ones((1, 1))
    else:
        phase = rng.uniform(0, 2 * np.pi, (runs, 3, k))
        scale = rng.uniform(0.5, 1.0, (runs, 1))
    freq = np.full((runs, 3, k), scenario.frequency)
    if k > 1:
        freq = rng.uniform(0.1, 1.0, (runs, 3, k)) * scenario.frequency
    return DisturbanceDraw(scale, phase, freq)


def disturbance(scenario: Scenario, times: np.ndarray, draw: DisturbanceDraw) -> np.ndarray:
    """(f_v, f_ω) at `times` (N, ...) → (N, ..., 3); the derivative is bounded by
    amplitude × frequency for every kind."""
    amplitude = np.array([*scenario.fv, scenario.fomega])
    bias = np.array([*scenario.fv_bias, scenario.fomega_bias])
    shape = times.shape + (3,)
    if scenario.disturbance == "none":
        varying = np.zeros(shape)
    elif scenario.disturbance == "constant":
        varying = np.broadcast_to(amplitude, shape)
    else:
        extra = (1,) * (times.ndim - 1)
        phase = draw.phase.reshape(draw.phase.shape[0], *extra, 3, -1)
        freq = draw.freq.reshape(draw.freq.shape[0], *extra, 3, -1)
        waves = np.sin(freq * times[..., None, None] + phase).mean(axis=-1)
        varying = amplitude * waves
    scale = draw.scale.reshape(draw.scale.shape[0], *(1,) * times.ndim)
    return bias + scale * varying


def initial_state(scenario: Scenario, pd0: np.ndarray, runs: int,
                  rng: np.random.Generator | None = None) -> np.ndarray:
    """(runs, PLANT.size) plant states at t = 0: the scenario's offsets from p_d(0), and
    random offsets of position, velocity and heading when `rng` is given."""
    x = np.zeros((runs, PLANT.size))
    p, v, psi = PLANT.slice("p"), PLANT.slice("v"), PLANT.offset("psi")
    x[:, p] = pd0 + np.array(scenario.p_offset)
    x[:, v] = scenario.v0
    x[:, psi] = scenario.psi0
    x[:, PLANT.offset("omega")] = scenario.omega0
    if rng is not None:
        x[:, p] += rng.uniform(-0.5, 0.5, (runs, 2))
        x[:, v] += rng.uniform(-0.3, 0.3, (runs, 2))
        x[:, psi] += rng.uniform(-np.pi, np.pi, runs)
    return x
