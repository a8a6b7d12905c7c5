"""The loss margin of the loop that flies: the longest burst of missing measurements, once
per reference period, that it still tolerates along its steady nominal flight.

The burst is flown as the generated step flies it (`flights.LINK`): max_coast ticks
coasting on the observer's prediction, then the safe command with the estimate held, then
measurements again, at the start of every window (a reference period; WINDOW_S seconds for
a reference that is not periodic). A burst is tolerated when the flight, started on the
reference and flown through as many windows as `sampled` settles over, stays finite with
‖z1‖ within the divergence bound, and (for a moving reference) the product of the tick
Jacobians over one window, the burst inside it, has spectral radius below one: the burst
repeated every period is locally stable. For a reference that ends constant the loop is
time-invariant with neutral directions, and boundedness alone is measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..analysis.trajectory import reference_trajectory
from ..design import Design
from ..simulation.verdict import divergence_bound
from .analysed_loops import LINK, fly, parameters
from .sampled import (
    WINDOW_S,
    constant_from,
    on_reference_start,
    reference_period,
    sampled_observer,
)

__all__ = ["link_states", "tolerates", "loss_margin", "MAX_BURST_FRACTION", "with_loss_line"]

MAX_BURST_FRACTION = 0.5  # of a window: the longest burst searched
BURST_WINDOWS = 4         # windows flown with the burst, from the steady flight, the last measured


def link_states(ticks: int, burst: int, max_coast: int) -> np.ndarray:
    """The link's state of each tick of a window of `ticks` with a burst of `burst` at its
    start: coasting for the first max_coast missing ticks, safe after them."""
    states = np.full(ticks, LINK["measured"])
    states[:burst] = LINK["coasting"]
    states[max_coast:burst] = LINK["safe"]
    return states


def _window(design: Design) -> tuple[float, int, int]:
    """(window s, ticks per window, windows to settle over: as many as the steady state's
    start takes, at least 3)."""
    window = reference_period(design) or WINDOW_S
    ticks = max(1, int(round(window * design.loop.rate_hz)))
    settle = max(3, math.ceil(max(design.simulation.steady_from,
                                  constant_from(design) or 0.0) / window))
    return window, ticks, settle


@dataclass(frozen=True)
class _Steady:
    """The nominal flight settled without loss: its state at the start of window `window`."""

    s: np.ndarray
    window: int


def _windows(design: Design, s: np.ndarray, first: int, count: int, burst: int,
             product: bool) -> tuple[bool, np.ndarray, np.ndarray | None]:
    """Fly windows first .. first + count - 1 with a burst of `burst` at each start: whether
    the flight stayed finite within the divergence bound, the state after, and (product) the
    product of the tick Jacobians over the last window."""
    h, (_, ticks, _) = design.loop.period, _window(design)
    params = parameters(design, h, sampled_observer(design, design.loop.rate_hz))
    trajectory, bound = reference_trajectory(design), divergence_bound(design)
    states, frame = link_states(ticks, burst, design.loop.max_coast), None
    for w in range(first, first + count):
        times = (w * ticks + np.arange(ticks)) * h
        reference = np.column_stack([trajectory.evaluate(times)[:, :8], states])
        last = product and w == first + count - 1
        s, out, frame, _ = fly(design.simulation.substeps, "sampled", s, reference, params,
                               "product" if last else "tick", np.eye(len(s)) if last else None)
        if not (np.all(np.isfinite(out)) and out[:, 0].max() <= bound):
            return False, s, None
    return True, s, frame


def _steady(design: Design) -> _Steady | None:
    """The nominal flight after as many windows as its steady state takes, or None when it
    is lost on the way."""
    _, _, settle = _window(design)
    kept, s, _ = _windows(design, on_reference_start(design).s, 0, settle, 0, False)
    return _Steady(s, settle) if kept else None


def tolerates(design: Design, burst: int, steady: _Steady | None = None) -> bool:
    """Whether the loop that flies keeps its steady flight (from `steady`, by default the
    nominal flight settled) with a burst of `burst` missing measurements at the start of each
    of BURST_WINDOWS windows (see the module's docstring)."""
    steady = _steady(design) if steady is None else steady
    if steady is None:
        return False
    kept, _, product = _windows(design, steady.s, steady.window, BURST_WINDOWS, burst, True)
    if not kept:
        return False
    if constant_from(design) is not None:
        return True
    return bool(np.all(np.isfinite(product)) and np.abs(np.linalg.eigvals(product)).max() < 1)


def loss_margin(design: Design) -> int | None:
    """The longest burst per window that `tolerates` holds for (searched up to
    MAX_BURST_FRACTION of a window: doubling, then bisection, taking the loss to be
    tolerated less as the burst grows), or None when even no loss is not tolerated."""
    _, ticks, _ = _window(design)
    top, steady = max(1, int(MAX_BURST_FRACTION * ticks)), _steady(design)
    if steady is None or not tolerates(design, 0, steady):
        return None
    good, bad = 0, None
    while bad is None and good < top:
        trial = min(max(1, 2 * good), top)
        good, bad = (trial, None) if tolerates(design, trial, steady) else (good, trial)
    while bad is not None and bad - good > 1:
        middle = (good + bad) // 2
        good, bad = (middle, bad) if tolerates(design, middle, steady) else (good, middle)
    return good


def with_loss_line(lines: list[str], sampled: dict) -> list[str]:
    """The loop's report lines with the loss margin's after the loop's own (before the
    limits' line), when it was measured."""
    margin = sampled.get("loss_margin_samples")
    if margin is None:
        return lines
    at = next((i for i, line in enumerate(lines) if line.startswith("limits")), len(lines))
    return [*lines[:at], f"  measurement loss margin: a burst of {margin} missing samples "
            f"({margin / sampled['rate_hz'] * 1e3:.0f} ms) per {sampled['window_s']:g} s window "
            f"(coasting, then the safe command) is tolerated", *lines[at:]]
