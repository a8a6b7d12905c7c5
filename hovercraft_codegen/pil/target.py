"""The target as the simulation loop's controller: each tick the measurement goes over the
link, and the command the target computed (with its own reference) is what the plant gets."""

from __future__ import annotations

import numpy as np

from ..runtime.wrapper import GeneratedController
from .link import TargetSession

__all__ = ["TargetController"]


class TargetController:
    """A `simulation.sim.BatchController` for one vehicle, backed by the emulated core.

    The target computes its reference at tick k from k / rate in float32, as the firmware
    of a real vehicle would; `reference` gives the host's double reference, which the loop
    uses only to score the tracking errors."""

    def __init__(self, session: TargetSession, host: GeneratedController):
        self._session = session
        self._host = host
        self.period = host.period
        self.reference_counts: list[int] = []
        self.step_counts: list[int] = []

    def reference(self, t):
        return self._host.reference(t)

    def init(self, p, psi, omega) -> np.ndarray:
        y = np.concatenate([np.ravel(p), np.ravel(psi), np.ravel(omega)])
        status, observer = self._session.init(y)
        if status & self._host.INVALID_INPUT:
            raise ValueError("init: the first measurement is not finite")
        return observer.astype(float)[None, :]

    def step_rows(self, state: np.ndarray, y: np.ndarray, r: np.ndarray, out: np.ndarray,
                  status: np.ndarray) -> None:
        """One tick on the target for the single vehicle in row 0 (r is not sent)."""
        tick = self._session.step(len(self.step_counts), y[0])
        state[0] = tick.observer
        out[0] = tick.command
        status[0] = tick.status
        self.reference_counts.append(tick.reference_counts)
        self.step_counts.append(tick.step_counts)

    def replay(self, first: np.ndarray, measurements: list[np.ndarray]) -> np.ndarray:
        """The target started anew from `first` and stepped through `measurements`, open
        loop (its commands go nowhere): the commands (K × 2). Its calls are counted too."""
        status, _ = self._session.init(first)
        if status & self._host.INVALID_INPUT:
            raise ValueError("init: the first measurement is not finite")
        commands = np.empty((len(measurements), 2))
        for k, y in enumerate(measurements):
            tick = self._session.step(k, y)
            commands[k] = tick.command
            self.reference_counts.append(tick.reference_counts)
            self.step_counts.append(tick.step_counts)
        return commands

    def instructions(self) -> tuple[np.ndarray, np.ndarray]:
        """Instructions per reference_at and per step, tick by tick."""
        to = self._session.instructions
        return (np.array([to(c) for c in self.reference_counts]),
                np.array([to(c) for c in self.step_counts]))
