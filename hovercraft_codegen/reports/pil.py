"""Outputs of a processor-in-the-loop run: pil.json, the table, and a figure of the two
flights and of the target's instruction counts tick by tick."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..layout import COMMAND, PLANT, REFERENCE
from ..outputs import output_folder, strict_json
from ..pil.flight import PilResult
from .drawing import pyplot, save

__all__ = ["write_pil", "render_table"]

P, PD = PLANT.slice("p"), REFERENCE.slice("pd")
THRUST, TORQUE = COMMAND.offset("thrust"), COMMAND.offset("torque")


def render_table(summary: dict) -> str:
    """The markdown table of cost and differences (the README's)."""
    i_step, i_ref = summary["instructions_per_step"], summary["instructions_per_reference"]
    c = summary["cycles"]
    tick, flash = c["cycles_per_tick"], c["cycles_per_tick_flash_bound"]
    command = summary["max_command_difference"]
    replay, allowed = summary["max_replay_difference"], summary["replay_tolerance"]
    rows = [
        ("instructions per `hovercraft_f32_step` (min / mean / max)",
         f"{i_step['min']:.0f} / {i_step['mean']:.0f} / {i_step['max']:.0f}"),
        *((f"  of which {path} (min / mean / max)", f"{v['min']:.0f} / {v['mean']:.0f} / {v['max']:.0f}")
          for path, v in summary["instructions_per_step_by_path"].items() if v is not None),
        ("instructions per `hovercraft_f32_reference_at` (min / mean / max)",
         f"{i_ref['min']:.0f} / {i_ref['mean']:.0f} / {i_ref['max']:.0f}"),
        ("cycles per tick, reference + step, zero wait states (min / mean / max)",
         f"{tick['min']:.0f} / {tick['mean']:.0f} / {tick['max']:.0f}"),
        ("cycles per tick, flash bound (5 wait states per 16-byte line, max)", f"{flash['max']:.0f}"),
        (f"worst tick at {c['clock_hz'] / 1e6:g} MHz", f"{c['microseconds_per_tick_max']:.1f} µs"),
        (f"share of the {1e3 / summary['rate_hz']:.1f} ms period (zero wait / flash bound)",
         f"{100 * c['period_share_max']:.3f} % / {100 * c['period_share_max_flash_bound']:.3f} %"),
        ("stack used by init, reference_at and step (painted)", f"{summary['stack_bytes']} B"),
        ("firmware text / data / bss", f"{summary['text_bytes']} / {summary['data_bytes']} / "
                                       f"{summary['bss_bytes']} B"),
        ("controller code reachable from the API, libm included",
         f"{summary['controller_code_bytes']} B"),
        ("soft-double calls reachable", ", ".join(summary["soft_double_calls"]) or "none"),
        ("largest command difference on the host's measurements, T / τ (absolute)",
         f"{replay['T']:.2e} N / {replay['tau']:.2e} N m"),
        ("tolerance, T / τ (absolute)", f"{allowed['T']:.2e} N / {allowed['tau']:.2e} N m"),
        ("closed loops' drift: largest command difference, T / τ (relative; information)",
         f"{command['T']:.2e} / {command['tau']:.2e}"),
        ("closed loops' drift: largest position difference (information)",
         f"{summary['max_position_difference_m']:.2e} m"),
        ("verdict", summary["verdict"]),
    ]
    lines = ["| measurement | value |", "|---|---|", *(f"| {a} | {b} |" for a, b in rows)]
    return "\n".join(lines)


def _figure(result: PilResult, out: Path) -> str:
    plt = pyplot()
    target, host = result.target, result.host
    t = target.time
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    ax = axes[0, 0]
    ax.plot(*host.reference[:, PD].T, "k:", lw=1, label="reference")
    ax.plot(*host.state[:, P].T, lw=2.5, alpha=0.5, label="host double build")
    ax.plot(*target.state[:, P].T, "--", lw=1, label="Cortex-M4F (QEMU)")
    ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title="The two flights")
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    tolerance = result.summary["replay_tolerance"]
    for (i, name), colour in zip(((THRUST, "T"), (TORQUE, "tau")), ("C0", "C1")):
        label = "T (N)" if name == "T" else "τ (N m)"
        ax.semilogy(t[1:], np.maximum(np.abs(result.replayed[:, i] - host.command[:, i]), 1e-12),
                    lw=0.6, color=colour, label=f"{label}, on the host's measurements")
        ax.axhline(tolerance[name], color=colour, ls=":", lw=1.5, label=f"{label} tolerance")
    position = np.hypot(*(target.state[:, P] - host.state[:, P]).T)
    ax.semilogy(t, np.maximum(position, 1e-12), "k", lw=1, alpha=0.6,
                label="closed loops' drift ‖p_target − p_host‖ (m)")
    ax.set(xlabel="time (s)", title="Target minus host", ylim=(1e-10, 1e-1))
    ax.legend(fontsize=7, loc="upper left")
    ax = axes[1, 0]
    ax.plot(t[1:], host.command[:, THRUST], lw=2.5, alpha=0.5, label="T host")
    ax.plot(t[1:], target.command[:, THRUST], "--", lw=1, label="T target")
    ax.plot(t[1:], 10 * host.command[:, TORQUE], lw=2.5, alpha=0.5, label="10 τ host")
    ax.plot(t[1:], 10 * target.command[:, TORQUE], "--", lw=1, label="10 τ target")
    ax.set(xlabel="time (s)", ylabel="N, N m", title="Commands")
    ax.legend(fontsize=8, ncol=2)
    ax = axes[1, 1]
    ticks = len(t) - 1  # the closed-loop flight's calls (the replay's follow)
    ax.plot(t[1:], result.step_instructions[:ticks], ".", ms=2, label="hovercraft_f32_step")
    ax.plot(t[1:], result.reference_instructions[:ticks], ".", ms=2,
            label="hovercraft_f32_reference_at")
    ax.set(xlabel="time (s)", ylabel="instructions", ylim=(0, None),
           title="Instructions per call on the target (SysTick, -icount)")
    ax.legend(fontsize=8)
    return save(fig, out / "pil.png")


def write_pil(result: PilResult, out: Path) -> list[str]:
    """Replace the folder `out` with pil.json, pil.md and pil.png (atomically: a failure
    leaves the previous folder as it was)."""
    with output_folder(out) as staging:
        names = [_figure(result, staging)]
        (staging / "pil.md").write_text(render_table(result.summary) + "\n", encoding="utf-8")
        (staging / "pil.json").write_text(strict_json(result.summary), encoding="utf-8")
    return [*names, "pil.md", "pil.json"]
