"""An analysed loop flown window by window from a state (`AnalysedFlight`): the reference's
rows kept over its period, the lap map for shooting, the flight's own direction and, for a
time-invariant loop, the directions along its family of steady flights."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..layout import ESTIMATE, MEASUREMENT
from .analysed_loops import CORE, LOOP_STATE, LoopName, Mode, fly
from .shooting import LapMap

__all__ = ["AnalysedFlight", "check_outputs", "headings", "NEUTRAL"]

NEUTRAL = 1e-9  # relative size below which a motion or a multiplier's distance to 1 is nil


@dataclass
class AnalysedFlight:
    """A loop ("sampled" or "continuous") flown window by window from a start; r(t) the
    reference (p_d … p⃛_d) at an array of times."""

    loop: LoopName
    substeps: int
    params: np.ndarray
    h: float
    r: Callable[[np.ndarray], np.ndarray]
    s: np.ndarray
    t: float
    limits: tuple[float, float, float] = (-math.inf, math.inf, math.inf)
    allowed_saturation: float = 1.0  # of the steady ticks, as `simulate`'s verdict allows
    period_ticks: int | None = None  # the reference's period in whole ticks, if it has one
    _kept: dict = field(default_factory=dict, repr=False)

    @property
    def size(self) -> int:
        return len(self.s)

    def window(self, ticks: int, kind: Mode = "tick",
               frame: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None,
                                                         np.ndarray | None]:
        """Fly `ticks` ticks: the outputs (3 × ticks), the frame after them and, for the
        tangent, the log stretches (k × ticks)."""
        self.s, outputs, frame, logs = fly(self.substeps, self.loop, self.s,
                                           self._references(ticks), self.params, kind, frame)
        self.t += ticks * self.h
        return outputs.T, frame, None if logs is None else logs.T

    def lap_map(self, ticks: int) -> LapMap:
        """x ↦ (state after `ticks` ticks from x, outputs, their Jacobian) at the flight's
        time, flown on copies; None when the lap is lost."""
        reference, eye = self._references(ticks), np.eye(self.size)

        def lap(x: np.ndarray):
            end, out, jacobian, _ = fly(self.substeps, self.loop, x, reference, self.params,
                                        "product", eye)
            return None if check_outputs(out.T, self.t, math.inf) else (end, out.T, jacobian)

        return lap

    def saturated(self, out: np.ndarray) -> float:
        """The fraction of the ticks of `out` whose command [limits] clip."""
        low, high, torque = self.limits
        clipped = (out[1] < low) | (out[1] > high) | (np.abs(out[2]) > torque)
        return float(clipped.mean()) if out.shape[1] else 0.0

    def _references(self, ticks: int) -> np.ndarray:
        """The reference rows of the next `ticks` ticks; kept when the reference is periodic
        in whole ticks (`period_ticks`): the same rows come back every period."""
        key = None if not self.period_ticks else (round(self.t / self.h) % self.period_ticks, ticks)
        if key in self._kept:
            return self._kept[key]
        times = self.t + np.arange(ticks) * self.h
        rows = self.r(times) if self.loop == "sampled" else np.hstack(
            [self.r(times), self.r(times + self.h / 2), self.r(times + self.h)])
        if key is not None:
            self._kept[key] = rows
        return rows

    def motion(self) -> np.ndarray:
        """The flight's own direction: d/dtick of the state, by two ticks flown on copies."""
        r = self._references(2)
        s1 = fly(self.substeps, self.loop, self.s, r[:1], self.params)[0]
        s2 = fly(self.substeps, self.loop, s1, r[1:], self.params)[0]
        return (-3 * self.s + 4 * s1 - s2) / 2

    def neutral(self) -> np.ndarray | None:
        """An orthonormal basis (n × m) of the directions along the family of steady flights
        through the state, for a time-invariant loop, or None when there are none: the
        flight's own direction when it moves (an orbit: its phase), else, at rest, the
        one-tick Jacobian's generalised eigenspace of multiplier 1 when it holds the rotation
        about the point (a hover at rest can be turned about the point, and spun at any
        slow rate: the rotation and the spin are a Jordan pair at 1). Flown on copies."""
        r = self._references(2)
        scale = max(1.0, float(np.linalg.norm(self.s)))
        direction = self.motion()
        if np.linalg.norm(direction) > NEUTRAL * scale:
            return (direction / np.linalg.norm(direction))[:, None]
        n = self.size
        M = fly(self.substeps, self.loop, self.s, r[:1], self.params, "product", np.eye(n))[2]
        A = M - np.eye(n)
        _, values, rows = np.linalg.svd(A @ A)
        basis = rows[values < NEUTRAL * max(1.0, values[0])].T
        if basis.shape[1] == 0 or not _spans(basis, _rotation(self.s, r[0, :2])):
            return None
        return basis


def _spans(basis: np.ndarray, direction: np.ndarray) -> bool:
    """Whether `direction` lies in the span of the orthonormal `basis` (n × m), to 1e-6 of
    its length. Written so that it holds only on a comparison that holds: a NaN in either
    makes it False, never True."""
    residual = np.linalg.norm(direction - basis @ (basis.T @ direction))
    return bool(residual <= 1e-6 * np.linalg.norm(direction))


def _rotation(state: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """d/dθ of the state turned by θ about the point `centre`: positions about it, velocities
    and the estimated force as vectors, headings by 1 (core, then the delayed measurements)."""
    g = np.zeros_like(state)
    parts = [(LOOP_STATE, 0)] + [(MEASUREMENT, k) for k in range(CORE, len(state), MEASUREMENT.size)]
    for struct, start in parts:
        for name in struct.names:
            at = slice(start + struct.slice(name).start, start + struct.slice(name).stop)
            if name in TURNED:
                x, y = state[at] - (centre if TURNED[name] else 0.0)
                g[at] = (-y, x)
            elif name in HEADINGS:
                g[at] = 1.0
    return g


# What a turn about the reference's point moves: positions (about the point) and vectors,
# by name in the loop's core and measurements; headings turn by the angle itself.
TURNED = {"p": True, "p_hat": True, "v": False, "v_hat": False, "fv_hat": False}
HEADINGS = ("psi", "psi_hat")


def check_outputs(out: np.ndarray, t: float, bound: float) -> str | None:
    """Why the outputs (3 × ticks, up to time t) are lost: non-finite, or ‖z1‖ beyond the
    bound; None when they are not."""
    if not np.all(np.isfinite(out)):
        return f"non-finite values by t = {t:.4g} s"
    if out[0].max() > bound:
        return f"‖z1‖ reaches {out[0].max():.3g} m by t = {t:.4g} s (bound {bound:.3g} m)"
    return None


def headings(size: int) -> list[int]:
    """The angles of a loop's state: the plant's ψ, the estimate's ψ̂ and each delayed ψ."""
    angles = LOOP_STATE.indices(["psi", *(f.name for f in ESTIMATE.fields if f.angle)])
    return [*angles, *range(CORE + MEASUREMENT.offset("psi"), size, MEASUREMENT.size)]
