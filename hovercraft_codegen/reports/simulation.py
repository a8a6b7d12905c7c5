"""Outputs of a simulation: time series (NPZ, CSV), summary.json, the figures
(:mod:`.flight_figures`) and a markdown report, and the one-line summary `simulate` prints."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..design import Design
from ..layout import COMMAND, MEASUREMENT, PLANT
from ..outputs import output_folder, strict_json
from ..simulation.replay import log_text
from ..simulation.sim import SimulationResult
from ..simulation.summary import FlightSummary
from ..simulation.tracking import ERRORS
from ..symbolic import paper_data as paper
from .flight_figures import LABELS, flight_figures, histogram

__all__ = ["write_outputs", "write_scenario_table", "summary_line", "verdict_text", "series_csv"]


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def flies_the_papers_ellipse(design: Design) -> bool:
    """Whether the design's reference is the ellipse of the paper's experiment (section 6),
    the only flight Table 2's measured errors can be set beside."""
    reference, printed = design.reference, paper.EXPERIMENT["reference"]
    return reference.kind == printed["kind"] and all(
        np.allclose(getattr(reference, key), value) for key, value in printed.items()
        if key != "kind")


def _table(summary: FlightSummary, papers: bool) -> list[str]:
    """Steady-state RMSE and SD (a Monte Carlo's: their medians over the runs), and Table 2's
    for the paper's ellipse."""
    of = f"median over {summary.runs} runs of " if summary.runs > 1 else ""
    head = f"| error | {of}RMSE | {of}SD |" + (" paper, experiment (RMSE / SD) |" if papers else "")
    lines = [head, "|---|---|---|" + ("---|" if papers else "")]
    for name in ERRORS:
        paper_cell = " {} / {} |".format(*paper.TABLE_2[name]) if papers else ""
        lines.append(f"| {_cell(LABELS[name])} | {summary.rmse[name]:.4f} | "
                     f"{summary.sd[name]:.4f} |" + paper_cell)
    return lines


def _percentiles(s: FlightSummary) -> list[str]:
    """A Monte Carlo's spread: percentiles over the runs of each run's steady-state RMSE."""
    if s.rmse_percentiles is None:
        return []
    lines = [f"Spread over the {s.runs} runs: percentiles of each run's steady-state RMSE "
             "(p50 is the median above).", "",
             "| RMSE of | p5 | p25 | p50 | p75 | p95 |", "|---|---|---|---|---|---|"]
    for name in ERRORS:
        p = s.rmse_percentiles[name]
        lines.append(f"| {_cell(LABELS[name])} | " + " | ".join(f"{p[k]:.4f}" for k in p) + " |")
    return [*lines, ""]


def _link_line(s: FlightSummary) -> list[str]:
    """What the link did, for a flight that missed measurements (none for one that did not)."""
    if not (s.coasting_fraction or s.safe_fraction):
        return []
    return [f"Link: coasting on {100 * s.coasting_fraction:.2f} % of the ticks (measurement "
            f"lost or gated), gated on {100 * s.gated_fraction:.2f} %, the safe command on "
            f"{100 * s.safe_fraction:.2f} % (Fig. 5 marks them).", ""]


def _report(result: SimulationResult, design: Design, figures: list[str]) -> str:
    s = result.summary
    lines = [f"# Simulation: scenario `{s.scenario}`", "",
             f"Design `{design.source}` (sha256 {design.digest[:12]}), {s.runs} run(s) of "
             f"{s.duration_s:g} s at {s.rate_hz:g} Hz; steady-state statistics over t ≥ "
             f"{s.steady_from_s:g} s" + (f" of each run, then their medians over the {s.runs} "
                                         "runs." if s.runs > 1 else "."), "",
             *_table(s, flies_the_papers_ellipse(design)), "",
             f"Analysis: with z2 = z3 = 0 and exact estimates, ‖z1‖ settles within ‖δ‖/k1 = "
             f"{s.z1_neighbourhood_predicted:.4f} m; the simulated steady-state maximum is "
             f"{s.max_z1_steady:.4f} m.", "",
             f"Peak |T| = {s.peak_thrust:.3f} N, peak |τ| = {s.peak_torque:.4f} N m, "
             f"saturated on {100 * s.saturated_fraction:.2f} % of the ticks "
             f"({100 * s.steady_saturated_fraction:.2f} % in steady state); "
             f"all values finite: {s.finite}.", "",
             *_link_line(s),
             f"Verdict: **{s.verdict}**" + (f" ({100 * s.failed_fraction:.1f} % of the runs "
                                            "fail)" if s.runs > 1 else "")
             + "".join(f"; {r}" for r in s.reasons) + ".", ""]
    lines += _percentiles(s)
    lines += [f"![{name}]({name})" for name in figures]
    return "\n".join(lines) + "\n"


def verdict_text(summary: FlightSummary) -> str:
    """pass, or FAIL and why (for a Monte Carlo, the fraction of runs that fail)."""
    if summary.passed:
        return "pass"
    runs = (f" ({100 * summary.failed_fraction:.1f} % of {summary.runs} runs)"
            if summary.runs > 1 else "")
    return f"FAIL{runs}: " + "; ".join(summary.reasons)


def summary_line(summary: FlightSummary) -> str:
    """The line `simulate` prints for a scenario: its statistics and verdict."""
    s = summary
    return (f"scenario {s.scenario}: {s.runs} run(s) of {s.duration_s:g} s; steady state from "
            f"{s.steady_from_s:g} s: RMSE ‖z1‖ {s.rmse['z1']:.4f} m, ‖z2‖ {s.rmse['z2']:.4f} "
            f"m/s, |z3| {s.rmse['z3']:.4f} rad/s, ‖ṽ‖ {s.rmse['vtilde']:.4f} m/s; saturated "
            f"{100 * s.steady_saturated_fraction:.2f} % of the steady ticks; " + verdict_text(s))


def _drawable(result: SimulationResult) -> SimulationResult:
    """The result with every non-finite value as NaN (a gap in a curve), so that the
    figures of a lost flight still draw."""
    def finite(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else np.where(np.isfinite(a), a, np.nan)

    return dataclasses.replace(
        result, errors={k: finite(v) for k, v in result.errors.items()},
        state=finite(result.state), estimate=finite(result.estimate),
        command=finite(result.command), reference=finite(result.reference),
        disturbance=finite(result.disturbance))


def series_csv(result: SimulationResult) -> str:
    """A single run's flight as a log `replay` reads: a first row at t = -1/rate holding the
    measurement that started the observer (the true initial state), then one row per tick
    with the controller's input (empty where lost), the command, the status, the true state
    and ‖z1‖ at the tick."""
    period = float(result.time[1] - result.time[0])
    time = np.concatenate([[-period], result.time[:-1]])
    measured = np.vstack([result.state[:1, PLANT.indices(MEASUREMENT.names)], result.measurement])
    pad = lambda a: np.concatenate([[np.nan], a])  # noqa: E731  (nothing commanded yet)
    states = np.vstack([result.state[:1], result.state[:-1]])
    extra = {"T": pad(result.command[:, COMMAND.offset("thrust")]),
             "tau": pad(result.command[:, COMMAND.offset("torque")]),
             "status": pad(result.status),
             **{f"true_{n}": states[:, i] for i, n in enumerate(PLANT.element_names())},
             "z1": np.concatenate([result.errors["z1"][:1], result.errors["z1"][:-1]])}
    return log_text(time, measured, extra, whole=("status",))


def write_outputs(result: SimulationResult, design: Design, out: Path, *,
                  force: bool = False, csv: bool = False) -> list[str]:
    """Replace the folder `out` with everything for `result` (atomically: a failure leaves
    the previous folder as it was); returns the file names. csv: also the time series as
    timeseries.csv (`series_csv`, a single run only)."""
    with output_folder(out, force=force) as staging:
        if csv:
            (staging / "timeseries.csv").write_text(series_csv(result), encoding="utf-8")
        series = {"time": result.time, **{f"err_{k}": v for k, v in result.errors.items()}}
        if result.state is not None:
            series |= {"state": result.state, "estimate": result.estimate,
                       "command": result.command, "status": result.status,
                       "reference": result.reference, "disturbance": result.disturbance}
        np.savez(staging / "timeseries.npz", **series)  # uncompressed: 86 MB of Monte Carlo in 0.1 s, not 4 s
        figures = (flight_figures(_drawable(result), design, staging) if result.state is not None
                   else histogram(result, staging))
        summary = {k: v for k, v in result.summary.as_json().items() if not k.endswith("_runs")}
        (staging / "summary.json").write_text(strict_json(summary), encoding="utf-8")
        (staging / "report.md").write_text(_report(result, design, figures), encoding="utf-8")
    return ["timeseries.npz", *(["timeseries.csv"] if csv else []), "summary.json", "report.md",
            *figures]


def write_scenario_table(results: list[SimulationResult], design: Design, out: Path) -> Path:
    """Table 2 for every scenario: simulated RMSE / SD, next to the experiment's values when
    the design flies the paper's ellipse."""
    head = "| scenario | " + " | ".join(f"{_cell(LABELS[n])} RMSE / SD" for n in ERRORS) + " |"
    lines = [f"# Steady-state errors per scenario (`{design.source}`)", "", head,
             "|---|" + "---|" * len(ERRORS)]
    for r in results:
        s = r.summary
        lines.append(f"| {s.scenario} | " + " | ".join(
            f"{s.rmse[n]:.4f} / {s.sd[n]:.4f}" for n in ERRORS) + " |")
    if flies_the_papers_ellipse(design):
        lines.append("| paper, experiment (Table 2) | " + " | ".join(
            f"{paper.TABLE_2[n][0]} / {paper.TABLE_2[n][1]}" for n in ERRORS) + " |")
    s = results[0].summary
    if s.runs > 1:
        lines += ["", f"Each cell: the medians over {s.runs} runs of each run's steady-state "
                  "RMSE / SD."]
    lines += ["", f"Analysis: ‖z1‖ ≤ ‖δ‖/k1 = {s.z1_neighbourhood_predicted:.4f} m once z2, z3 "
              "and the estimation errors vanish. Each scenario's figures are in its folder.", ""]
    path = out / "scenarios.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
