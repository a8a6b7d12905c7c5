"""Outputs of a simulation: time series (NPZ), summary.json, the equivalents of the
paper's Figs. 4-7 (PNG), a Monte Carlo histogram, and a markdown report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..design import Design
from ..simulation.sim import SimulationResult
from ..simulation.tracking import ERRORS
from ..symbolic import paper

__all__ = ["write_outputs", "write_scenario_table"]

LABELS = {"z1": "‖z1‖ (m)", "z2": "‖z2‖ (m/s)", "z3": "|z3| (rad/s)", "vtilde": "‖ṽ‖ (m/s)"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path.name


def _figures(result: SimulationResult, out: Path) -> list[str]:
    plt = _pyplot()
    t, x, est, ref = result.time, result.state, result.estimate, result.reference
    steady = t >= result.summary["steady_from_s"]
    names = []
    fig, ax = plt.subplots(figsize=(5.5, 5))
    ax.plot(ref[steady, 0], ref[steady, 1], "k--", label="desired")
    ax.plot(x[steady, 0], x[steady, 1], label="actual")
    ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title="Path in steady state (Fig. 4)")
    ax.legend()
    names.append(_save(fig, out / "fig4_path.png"))
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for ax, name in zip(axes, ERRORS[:3]):
        ax.plot(t, result.errors[name])
        ax.set_ylabel(LABELS[name])
    axes[0].set_title("Tracking errors (Fig. 5)")
    axes[-1].set_xlabel("time (s)")
    names.append(_save(fig, out / "fig5_errors.png"))
    early = t <= min(20.0, t[-1])
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for i, ax in enumerate(axes[:2]):
        ax.plot(t[early], x[early, 2 + i], label="true v")
        ax.plot(t[early], est[early, 2 + i], "--", label="estimate v̂")
        ax.set_ylabel(f"v_{'xy'[i]} (m/s)")
    axes[0].legend()
    axes[2].plot(t[early], result.errors["vtilde"][early])
    axes[2].set(ylabel=LABELS["vtilde"], xlabel="time (s)")
    axes[0].set_title("Velocity estimate (Fig. 6)")
    names.append(_save(fig, out / "fig6_velocity.png"))
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    c, s = np.cos(x[:, 4]), np.sin(x[:, 4])
    body = np.stack([c * est[:, 4] + s * est[:, 5], -s * est[:, 4] + c * est[:, 5]], axis=1)
    for i in range(2):
        axes[0].plot(t, est[:, 4 + i], label=f"f̂_v,{'xy'[i]}")
        axes[0].plot(t, result.disturbance[:, i], ":", label=f"f_v,{'xy'[i]}")
        axes[1].plot(t, body[:, i], label=f"(Rᵀf̂_v)_{i + 1}")
    axes[2].plot(t, est[:, 8], label="f̂_ω")
    axes[2].plot(t, result.disturbance[:, 2], ":", label="f_ω")
    for ax, unit in zip(axes, ("m/s²", "m/s²", "rad/s²")):
        ax.set_ylabel(unit)
        ax.legend(loc="upper right", fontsize=7)
    axes[0].set_title("Disturbance estimates (Fig. 7)")
    axes[-1].set_xlabel("time (s)")
    names.append(_save(fig, out / "fig7_disturbance.png"))
    return names


def _histogram(result: SimulationResult, out: Path) -> list[str]:
    plt = _pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(12, 3))
    for ax, name in zip(axes, ERRORS):
        ax.hist(result.summary[f"rmse_{name}_runs"], bins=30)
        ax.set(xlabel=f"RMSE {LABELS[name]}", ylabel="runs")
    fig.suptitle(f"Steady-state RMSE over {result.summary['runs']} runs")
    return [_save(fig, out / "mc_histogram.png")]


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _table(summary: dict, design: Design) -> list[str]:
    lines = ["| error | simulated RMSE | simulated SD | paper, experiment (RMSE / SD) |",
             "|---|---|---|---|"]
    for name in ERRORS:
        rmse, sd = paper.TABLE_2[name]
        lines.append(f"| {_cell(LABELS[name])} | {summary[f'rmse_{name}']:.4f} | "
                     f"{summary[f'sd_{name}']:.4f} | {rmse} / {sd} |")
    return lines


def _report(result: SimulationResult, design: Design, figures: list[str]) -> str:
    s = result.summary
    lines = [f"# Simulation: scenario `{s['scenario']}`", "",
             f"Design `{design.source}` (sha256 {design.digest[:12]}), {s['runs']} run(s) of "
             f"{s['duration_s']:g} s at {s['rate_hz']:g} Hz; statistics over t ≥ "
             f"{s['steady_from_s']:g} s" + (" (medians over runs)." if s["runs"] > 1 else "."), "",
             *_table(s, design), "",
             f"Analysis: with z2 = z3 = 0 and exact estimates, ‖z1‖ settles within ‖δ‖/k1 = "
             f"{s['z1_neighbourhood_predicted']:.4f} m; the simulated steady-state maximum is "
             f"{s['max_z1_steady']:.4f} m.", "",
             f"Peak |T| = {s['peak_thrust']:.3f} N, peak |τ| = {s['peak_torque']:.4f} N m, "
             f"saturated on {100 * s['saturated_fraction']:.2f} % of the ticks; "
             f"all values finite: {s['finite']}.", ""]
    if s["runs"] > 1:
        lines += ["| error | p5 | p25 | p50 | p75 | p95 |", "|---|---|---|---|---|---|"]
        for name in ERRORS:
            p = s[f"rmse_{name}_percentiles"]
            lines.append(f"| RMSE {_cell(LABELS[name])} | " + " | ".join(f"{p[k]:.4f}" for k in p)
                         + " |")
        lines.append("")
    lines += [f"![{name}]({name})" for name in figures]
    return "\n".join(lines) + "\n"


def write_outputs(result: SimulationResult, design: Design, out: Path) -> list[str]:
    """Write everything for `result` into `out`; returns the file names."""
    out.mkdir(parents=True, exist_ok=True)
    series = {"time": result.time, **{f"err_{k}": v for k, v in result.errors.items()}}
    if result.state is not None:
        series |= {"state": result.state, "estimate": result.estimate, "command": result.command,
                   "status": result.status, "reference": result.reference,
                   "disturbance": result.disturbance}
    np.savez_compressed(out / "timeseries.npz", **series)
    figures = _figures(result, out) if result.state is not None else _histogram(result, out)
    summary = {k: v for k, v in result.summary.items() if not k.endswith("_runs")}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "report.md").write_text(_report(result, design, figures))
    return ["timeseries.npz", "summary.json", "report.md", *figures]


def write_scenario_table(results: list[SimulationResult], design: Design, out: Path) -> Path:
    """Table 2 for every scenario: simulated RMSE / SD next to the experiment's values."""
    head = "| scenario | " + " | ".join(f"{_cell(LABELS[n])} RMSE / SD" for n in ERRORS) + " |"
    lines = [f"# Steady-state errors per scenario (`{design.source}`)", "", head,
             "|---|" + "---|" * len(ERRORS)]
    for r in results:
        s = r.summary
        lines.append(f"| {s['scenario']} | " + " | ".join(
            f"{s[f'rmse_{n}']:.4f} / {s[f'sd_{n}']:.4f}" for n in ERRORS) + " |")
    lines.append("| paper, experiment (Table 2) | " + " | ".join(
        f"{paper.TABLE_2[n][0]} / {paper.TABLE_2[n][1]}" for n in ERRORS) + " |")
    s = results[0].summary
    lines += ["", f"Analysis: ‖z1‖ ≤ ‖δ‖/k1 = {s['z1_neighbourhood_predicted']:.4f} m once z2, z3 "
              "and the estimation errors vanish. Each scenario's figures are in its folder.", ""]
    path = out / "scenarios.md"
    path.write_text("\n".join(lines))
    return path
