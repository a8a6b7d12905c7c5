"""What `replay` writes: the commands of every tick of a log (commands.csv), a report and a
figure of the measured and estimated position and the commands, lost and gated ticks marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..design import Design
from ..layout import COASTING, COMMAND, GATED, OBSERVER, SAFE
from ..outputs import output_folder
from ..simulation.replay import ReplayResult
from .drawing import pyplot, save
from .flight_figures import link_marks

__all__ = ["write_replay", "commands_csv", "replay_summary"]


def commands_csv(result: ReplayResult) -> str:
    """t, T, tau, status of each tick (exact reals)."""
    lines = ["t,T,tau,status"]
    lines += [f"{t!r},{float(c[0])!r},{float(c[1])!r},{int(s)}"
              for t, c, s in zip(result.time, result.command, result.status)]
    return "\n".join(lines) + "\n"


def replay_summary(result: ReplayResult) -> dict:
    """Ticks, and the share of the ticks that coasted, were gated or got the safe command."""
    status = result.status
    missing = np.isnan(result.log.measurement[1:]).any(axis=1)
    return {"log": result.log.source, "ticks": int(status.size),
            "duration_s": float(result.time[-1] - result.log.time[0]),
            "missing_fraction": float(missing.mean()),
            **{f"{name}_fraction": float(np.mean(status & bit != 0)) for name, bit in
               (("coasting", COASTING), ("gated", GATED), ("safe", SAFE))},
            "peak_thrust": float(np.abs(result.command[:, COMMAND.offset("thrust")]).max()),
            "peak_torque": float(np.abs(result.command[:, COMMAND.offset("torque")]).max())}


def _figure(result: ReplayResult, out: Path) -> str:
    plt = pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), dpi=110, sharex=True)
    t_log, y = result.log.time, result.log.measurement
    p_hat = result.estimate[:, OBSERVER.slice("p_hat")]
    for i, ax in enumerate(axes[:2]):
        ax.plot(t_log, y[:, i], ".", ms=2, color="0.4", label=f"measured p_{'xy'[i]}")
        ax.plot(t_log, p_hat[:, i], color=f"C{i}", lw=1, label=rf"estimate $\hat p_{'xy'[i]}$")
        ax.set_ylabel(f"p_{'xy'[i]} (m)")
    for ax, i, label in ((axes[2], COMMAND.offset("thrust"), "T (N)"),
                         (axes[3], COMMAND.offset("torque"), "τ (N m)")):
        ax.plot(result.time, result.command[:, i], color="C2" if i == 0 else "C4", lw=1,
                label=label.split()[0])
        ax.set_ylabel(label)
    link_marks(axes[0], result.time, result.status)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Replay of {Path(result.log.source).name}: {result.time.size} ticks")
    return save(fig, out / "replay.png")


def _report(result: ReplayResult, design: Design, summary: dict, figure: str) -> str:
    s = summary
    return "\n".join([
        f"# Replay of `{s['log']}`", "",
        f"Design `{design.source}` (sha256 {design.digest[:12]}) at {design.loop.rate_hz:g} Hz: "
        f"{s['ticks']} ticks ({s['duration_s']:g} s) through the generated controller.", "",
        f"Measurements missing on {100 * s['missing_fraction']:.2f} % of the ticks; coasting on "
        f"{100 * s['coasting_fraction']:.2f} % (missing or gated), gated on "
        f"{100 * s['gated_fraction']:.2f} %, the safe command on {100 * s['safe_fraction']:.2f} %.",
        "", f"Peak |T| = {s['peak_thrust']:.3f} N, peak |τ| = {s['peak_torque']:.4f} N m.", "",
        "Commands of every tick: `commands.csv` (t, T, tau, status).", "",
        f"![{figure}]({figure})", ""])


def write_replay(result: ReplayResult, design: Design, out: Path, *,
                 force: bool = False) -> list[str]:
    """Replace the folder `out` with commands.csv, report.md and replay.png (atomically)."""
    summary = replay_summary(result)
    with output_folder(out, force=force) as staging:
        (staging / "commands.csv").write_text(commands_csv(result), encoding="utf-8")
        figure = _figure(result, staging)
        (staging / "report.md").write_text(_report(result, design, summary, figure),
                                           encoding="utf-8")
    return ["commands.csv", "report.md", figure]
