"""What a simulated flight shows, as one typed record: the tracking statistics over the
steady window, the command's peaks and flags, and the verdict with its reasons.

`FlightSummary.as_json()` holds the keys of `summary.json` that users read (`rmse_z1` …
`sd_vtilde`, `steady_from_s`, peaks, saturation, `verdict`); the per-run lists end in
`_runs` and stay out of the file.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..design import Design, Scenario
from ..layout import COASTING, GATED, INVALID_INPUT, SAFE, SATURATED
from ..outputs import strict_values
from .tracking import predicted_neighbourhood, steady_window
from .verdict import flight_verdicts

__all__ = ["FlightSummary", "summarise", "PERCENTILES"]

PERCENTILES = (5, 25, 50, 75, 95)  # of the runs' RMSE, for a Monte Carlo


@dataclass(frozen=True)
class FlightSummary:
    """One flight, or the median over `runs` of them (each run's values in the `*_runs`
    fields). Errors are named as `tracking.ERRORS`: z1, z2, z3, vtilde."""

    scenario: str
    runs: int
    duration_s: float
    rate_hz: float
    steady_from_s: float
    seed: int
    rmse: dict[str, float]                 # steady-state RMSE of each error
    sd: dict[str, float]                   # its standard deviation
    rmse_runs: dict[str, list[float]]      # each run's RMSE
    rmse_percentiles: dict[str, dict[str, float]] | None  # over the runs (runs > 1)
    peak_thrust: float                     # N, over the whole flight
    peak_torque: float                     # N m
    saturated_fraction: float              # of every tick
    steady_saturated_fraction: float       # of the steady-state ticks (median over runs)
    invalid_fraction: float                # ticks refused as non-finite input
    coasting_fraction: float
    gated_fraction: float
    safe_fraction: float
    finite: bool
    max_z1_steady: float                   # m
    z1_neighbourhood_predicted: float      # m, ‖δ‖/k1
    verdict: str                           # "pass" or "fail"
    reasons: list[str]
    failed_fraction: float
    verdict_runs: list[str]
    steady_saturated_fraction_runs: list[float]
    max_z1_steady_runs: list[float]
    warnings: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return self.verdict == "pass"

    def as_json(self) -> dict[str, Any]:
        """The summary under the documented JSON keys, in their order."""
        head = {k: getattr(self, k) for k in ("scenario", "runs", "duration_s", "rate_hz",
                                              "steady_from_s", "seed")}
        errors: dict[str, Any] = {}
        for name in self.rmse:
            errors |= {f"rmse_{name}": self.rmse[name], f"sd_{name}": self.sd[name],
                       f"rmse_{name}_runs": self.rmse_runs[name]}
            if self.rmse_percentiles is not None:
                errors[f"rmse_{name}_percentiles"] = self.rmse_percentiles[name]
        tail = {k: getattr(self, k) for k in TAIL}
        return head | errors | tail

    def __getitem__(self, key: str) -> Any:
        """The value of a documented JSON key (`summary["rmse_z1"]`)."""
        return self.as_json()[key]


TAIL = ("peak_thrust", "peak_torque", "saturated_fraction", "steady_saturated_fraction",
        "invalid_fraction", "coasting_fraction", "gated_fraction", "safe_fraction", "finite",
        "max_z1_steady", "z1_neighbourhood_predicted", "verdict", "reasons", "failed_fraction",
        "verdict_runs", "steady_saturated_fraction_runs", "max_z1_steady_runs", "warnings")


def _statistics(errors: dict[str, np.ndarray], window: np.ndarray, runs: int) -> dict[str, Any]:
    """RMSE and SD of each error over the steady window (the median over the runs)."""
    rmse, sd, each, percentiles = {}, {}, {}, {}
    for name, values in errors.items():
        steady = values[window]                       # (W, N)
        r, s = np.sqrt(np.mean(steady**2, axis=0)), np.std(steady, axis=0)
        rmse[name] = float(np.median(r)) if runs > 1 else float(r[0])
        sd[name] = float(np.median(s)) if runs > 1 else float(s[0])
        each[name] = r.tolist()
        percentiles[name] = {f"p{q}": float(np.percentile(r, q)) for q in PERCENTILES}
    return dict(rmse=rmse, sd=sd, rmse_runs=each, rmse_percentiles=percentiles if runs > 1 else None)


def _flags(statuses: np.ndarray) -> dict[str, float]:
    flags = statuses.astype(int)
    return dict(saturated_fraction=float(np.mean(flags & SATURATED != 0)),
                invalid_fraction=float(np.mean(flags & INVALID_INPUT != 0)),
                coasting_fraction=float(np.mean(flags & COASTING != 0)),
                gated_fraction=float(np.mean(flags & GATED != 0)),
                safe_fraction=float(np.mean(flags & SAFE != 0)))


def summarise(design: Design, scenario: Scenario, time: np.ndarray, errors: dict,
              commands: np.ndarray, statuses: np.ndarray, states: np.ndarray, runs: int,
              seed: int) -> FlightSummary:
    """The summary of `runs` flights (time series indexed (tick, run, ...))."""
    steady_from, window = steady_window(design, time)
    saturated = ((statuses.astype(int) & SATURATED) != 0)[window[:-1]].mean(axis=0)  # (N,)
    finite = (np.all(np.isfinite(states), axis=(0, 2)) & np.all(np.isfinite(commands), axis=(0, 2))
              & np.all([np.all(np.isfinite(v), axis=0) for v in errors.values()], axis=0))
    max_z1 = errors["z1"][window].max(axis=0)
    verdicts = flight_verdicts(design, finite, max_z1, saturated)
    failed = [v for v in verdicts if not v.passed]
    summary = FlightSummary(
        scenario=scenario.name, runs=runs, duration_s=float(time[-1]),
        rate_hz=1 / (time[1] - time[0]), steady_from_s=float(steady_from), seed=seed,
        **_statistics(errors, window, runs),
        peak_thrust=float(np.abs(commands[..., 0]).max()),
        peak_torque=float(np.abs(commands[..., 1]).max()),
        steady_saturated_fraction=float(np.median(saturated)), **_flags(statuses),
        finite=bool(finite.all()), max_z1_steady=float(np.median(max_z1)),
        z1_neighbourhood_predicted=predicted_neighbourhood(design),
        verdict="fail" if failed else "pass",
        reasons=sorted({r for v in failed for r in v.reasons}) if runs > 1 else
        list(verdicts[0].reasons),
        failed_fraction=len(failed) / runs, verdict_runs=[v.word for v in verdicts],
        steady_saturated_fraction_runs=saturated.tolist(), max_z1_steady_runs=max_z1.tolist())
    if summary.finite and strict_values(summary.as_json())[1]:
        return dataclasses.replace(summary, finite=False)
    return summary
