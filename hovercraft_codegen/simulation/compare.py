"""What sampling costs: each observer discretisation at the design's rate against the
continuous-time loop (a variable-step ODE solution), and the same law and exact observer at
high rates to show the sampled loop converging to it, all in closed loop."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..analysis.discretise import discretise
from ..design import Design, check_argument, number
from .continuous import continuous_errors
from .sim import estimate, simulate
from .tracking import steady_window

__all__ = ["SamplingRow", "sampling_table", "check_comparison", "best_scheme", "render_markdown",
           "CONTINUOUS_RATES", "row_count"]

CONTINUOUS_RATES = (1000.0, 2000.0)  # Hz: sampled loops that should approach continuous time
# s: at most an hour of each of the 15 flights, minutes of CPU in all
COMPARE_DURATION = number(0.0, 3600.0, "s", open_low=True)


@dataclass(frozen=True)
class SamplingRow:
    label: str
    rate_hz: float
    scheme: str
    scenario: str
    spectral_radius: float
    rmse_vtilde: float
    rmse_z1: float


def _row(design: Design, label: str, rate: float, scheme: str, scenario: str,
         duration: float) -> SamplingRow:
    variant = design.replace(loop={"rate_hz": rate, "discretisation": scheme})
    s = simulate(variant, duration=duration, scenario=scenario).summary
    return SamplingRow(label, rate, scheme, scenario, discretise(variant).spectral_radius,
                       s.rmse["vtilde"], s.rmse["z1"])


def _continuous_row(design: Design, scenario: str, duration: float) -> SamplingRow:
    errors = continuous_errors(design, scenario, duration)
    time = np.arange(len(errors["z1"])) / design.loop.rate_hz
    window = steady_window(design, time)[1]
    rmse = {k: float(np.sqrt(np.mean(v[window] ** 2))) for k, v in errors.items()}
    return SamplingRow("continuous time (DOP853)", float("inf"), "continuous", scenario, 0.0,
                       rmse["vtilde"], rmse["z1"])


NOISE_FREE = ("nominal", "constant", "offset")  # white noise per sample has no continuous limit


def row_count(scenarios: tuple[str, ...] = NOISE_FREE) -> int:
    """Rows of `sampling_table`: continuous time, the high rates, two schemes per scenario."""
    return len(scenarios) * (1 + len(CONTINUOUS_RATES) + 2)


def check_comparison(design: Design, duration: float) -> None:
    """DesignError when `duration` is out of range or a flight of the table would not fit."""
    check_argument("duration", duration, COMPARE_DURATION)
    for rate in (design.loop.rate_hz, *CONTINUOUS_RATES):  # every flight fits, before any runs
        estimate(design.replace(loop={"rate_hz": rate}), duration=duration)


def sampling_table(design: Design, scenarios: tuple[str, ...] = NOISE_FREE,
                   duration: float = 200.0,
                   progress: Callable[[str], None] = lambda label: None) -> list[SamplingRow]:
    """One row per (configuration, scenario) of the design; the first rows are the
    continuous-time limit. progress(label) is called as each row is done."""
    check_comparison(design, duration)
    defined = {s.name for s in design.scenarios}
    rows = []
    for scenario in (name for name in scenarios if name in defined):
        rows.append(_continuous_row(design, scenario, duration))
        progress(f"{scenario}, {rows[-1].label}")
        for rate in CONTINUOUS_RATES:
            rows.append(_row(design, f"{rate:g} Hz, exact", rate, "exact", scenario, duration))
            progress(f"{scenario}, {rows[-1].label}")
        for scheme in ("exact", "euler"):
            rows.append(_row(design, f"{design.loop.rate_hz:g} Hz, {scheme}",
                             design.loop.rate_hz, scheme, scenario, duration))
            progress(f"{scenario}, {rows[-1].label}")
    return rows


def best_scheme(rows: list[SamplingRow], rate_hz: float) -> str:
    """The scheme with the smaller ‖ṽ‖ RMSE summed over the scenarios at the design rate."""
    totals: dict[str, float] = {}
    for row in rows:
        if row.rate_hz == rate_hz:
            totals[row.scheme] = totals.get(row.scheme, 0.0) + row.rmse_vtilde
    return min(totals, key=totals.__getitem__)


def render_markdown(rows: list[SamplingRow]) -> str:
    lines = ["| scenario | loop | discrete spectral radius | RMSE ‖ṽ‖ (m/s) | RMSE ‖z1‖ (m) |",
             "|---|---|---|---|---|"]
    lines += [f"| {r.scenario} | {r.label} | "
              f"{'—' if r.scheme == 'continuous' else f'{r.spectral_radius:.6f}'} | "
              f"{r.rmse_vtilde:.5f} | {r.rmse_z1:.5f} |" for r in rows]
    return "\n".join(lines)
