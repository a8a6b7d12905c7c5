"""The figures of a simulated flight: the equivalents of the paper's Figs. 4-7, the commands
against the limits, and a Monte Carlo histogram. A long flight's time series are shown over
its first seconds (the transient), whole (as envelopes) and over a late window; every figure
says which span it shows, and its legends sit beside the axes, off the data."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design import Design
from ..layout import COASTING, COMMAND, GATED, LAYOUT, OBSERVER, PLANT, REFERENCE, SAFE
from ..simulation.sim import SimulationResult
from ..simulation.tracking import ERRORS
from .drawing import DPI, pyplot, render, save

__all__ = ["flight_figures", "histogram", "link_marks", "LABELS"]

# The columns of the recorded series, read from the C layout.
P, V, PSI = PLANT.slice("p"), PLANT.slice("v"), PLANT.offset("psi")
V_HAT, FV_HAT = OBSERVER.slice("v_hat"), OBSERVER.slice("fv_hat")
FOMEGA_HAT = OBSERVER.offset("fomega_hat")
PD = REFERENCE.slice("pd")
SATURATES = {flag.saturates: flag.bit for flag in LAYOUT.saturation_flags}  # command field → bit

LABELS = {"z1": "‖z1‖ (m)", "z2": "‖z2‖ (m/s)", "z3": "|z3| (rad/s)", "vtilde": "‖ṽ‖ (m/s)"}


WINDOW_S = 20.0   # s, the readable windows of a long flight: its transient and its end
LONG_S = 60.0     # s, flights longer than this get the transient, the whole flight and the end
ENVELOPE_S = 10.0  # s per bin of a long flight's min-max envelope (wider than its oscillations)
COLOURS = ("C0", "C1", "C2")
# a figure's second signal in one axes (y beside x) as a hatched envelope, so that two
# overlapping bands stay apart instead of mixing into a third colour
HATCH = "////"


def flight_figures(result: SimulationResult, design: Design, out: Path) -> list[str]:
    return render([lambda: _path_figure(result, design, out),
                    lambda: _error_figure(result, design, out),
                    lambda: _velocity_figure(result, out),
                    lambda: _disturbance_figure(result, out),
                    lambda: _command_figure(result, design, out)])


@dataclass(frozen=True)
class _Spans:
    """The time spans a figure shows: the whole flight, and for a long one its transient
    beside the whole flight's envelope and a late window."""

    time: np.ndarray
    columns: tuple[tuple[str, np.ndarray, bool], ...]  # (title, mask, as envelope)

    @property
    def whole(self) -> tuple[str, np.ndarray, bool]:
        """The column of the whole flight (an envelope for a long one)."""
        return next(column for column in self.columns if column[1].all())

    @classmethod
    def of(cls, time: np.ndarray) -> "_Spans":
        whole = np.ones(time.shape, bool)
        end = float(time[-1])
        if end <= LONG_S:
            return cls(time, ((f"0–{end:g} s", whole, False),))
        start = end - WINDOW_S
        return cls(time, ((f"transient, 0–{WINDOW_S:g} s", time <= WINDOW_S, False),
                          (f"whole flight, 0–{end:g} s (min–max per {ENVELOPE_S:g} s)", whole, True),
                          (f"end, {start:g}–{end:g} s", time >= start, False)))


def _grid(plt, rows: int, spans: _Spans, title: str):
    columns = len(spans.columns)
    ratios = [1.4] if columns == 1 else [1, 1.4, 1]
    fig, axes = plt.subplots(rows, columns, figsize=(8.5 + 4 * (columns - 1), 1.9 * rows + 1),
                             dpi=DPI, sharex="col", squeeze=False,
                             gridspec_kw={"width_ratios": ratios})
    from matplotlib.ticker import MaxNLocator

    for column, (label, _, _) in enumerate(spans.columns):
        axes[0, column].set_title(label, fontsize=9)
        axes[-1, column].set_xlabel("time (s)")
        # whole seconds, few of them: a late window's labels (3580 … 3600 s) stay apart
        axes[-1, column].xaxis.set_major_locator(MaxNLocator(nbins=5, integer=True))
    fig.suptitle(title)
    return fig, axes


def _envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Min and max of y over bins of ENVELOPE_S of t, as steps: (edges, lo, hi) with the last
    value repeated at the last edge."""
    bins = max(1, int(np.ceil((t[-1] - t[0]) / ENVELOPE_S)))
    edges = np.linspace(t[0], t[-1], bins + 1)
    index = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, bins - 1)
    lo, hi = np.full(bins, np.inf), np.full(bins, -np.inf)
    np.minimum.at(lo, index, y)
    np.maximum.at(hi, index, y)
    lo, hi = np.append(lo, lo[-1]), np.append(hi, hi[-1])
    keep = np.isfinite(lo)
    return edges[keep], lo[keep], hi[keep]


def _trace(ax, t: np.ndarray, y: np.ndarray, envelope: bool, colour: str, label: str,
           dashed: bool = False, hatched: bool = False) -> None:
    """A signal as a line, or as its min-max envelope: filled when solid (hatched, not
    filled, for the second signal of an axes), two dashed edges when dashed (a truth drawn
    over its estimate)."""
    style = "--" if dashed else "-"
    if not envelope:
        ax.plot(t, y, style, color=colour, lw=1.0 if dashed else 1.2, label=label)
        return
    edges, lo, hi = _envelope(t, y)
    if dashed:
        ax.step(edges, lo, style, where="post", color=colour, lw=0.9, label=label)
        ax.step(edges, hi, style, where="post", color=colour, lw=0.9)
    elif hatched:
        ax.fill_between(edges, lo, hi, step="post", facecolor="none", hatch=HATCH, lw=0.8,
                        edgecolor=colour, label=label)
    else:
        ax.fill_between(edges, lo, hi, step="post", color=colour, alpha=0.4, lw=0.8, ec=colour,
                        label=label)


def legend_beside(ax, handles=None, labels=None, ncol: int = 1) -> None:
    """The legend to the right of `ax`, outside it: never over the data."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                  borderaxespad=0.0, ncol=ncol)


def _each_span(spans: _Spans, axes, draw, per_tick: bool = False) -> None:
    """draw(ax_column, t, mask, envelope) for every column of spans, then each row's legend
    beside its last axes (the envelope column's entries, where there is one); per_tick: the
    series has one value per control period (K), not per instant (K + 1)."""
    for column, (_, mask, envelope) in enumerate(spans.columns):
        mask = mask[:-1] if per_tick else mask
        time = spans.time[:-1] if per_tick else spans.time
        draw(axes[:, column], time[mask], mask, envelope)
    source = next((k for k, (_, _, envelope) in enumerate(spans.columns) if envelope), -1)
    for row in axes:
        legend_beside(row[-1], *row[source].get_legend_handles_labels())


def _reference_markers(ax, result: SimulationResult, design: Design) -> None:
    """Points of the design's reference (a hover target, waypoints) and, for a reference
    that does not move, its position: each as a marker, never as an invisible line."""
    reference = design.reference
    position = getattr(reference, "position", None)
    points = getattr(reference, "points", None)
    if points:
        xy = np.asarray(points, float)
        ax.plot(xy[:, 0], xy[:, 1], "s", ms=7, mfc="none", mec="k", mew=1.5, label="waypoints")
        for k, (x, y) in enumerate(xy):
            ax.annotate(str(k), (x, y), textcoords="offset points", xytext=(5, 5), fontsize=8)
    pd = result.reference[:, PD]
    if position is not None or np.ptp(pd, axis=0).max() < 1e-9:
        target = np.asarray(position if position is not None else pd[0], float)
        ax.plot(*target, "X", ms=11, color="k", mec="w", label="hover target")


def _path_figure(result: SimulationResult, design: Design, out: Path) -> str:
    plt = pyplot()
    t, x, ref = result.time, result.state, result.reference
    steady = t >= result.summary.steady_from_s
    fig, ax = plt.subplots(figsize=(8, 6), dpi=DPI)
    p, pd = x[:, P], ref[:, PD]
    if np.ptp(pd, axis=0).max() > 0:
        ax.plot(*pd.T, "k--", lw=1.2, label="desired p_d")
    ax.plot(*p.T, color="C0", lw=0.8, alpha=0.35,
            label=f"actual, 0–{result.summary.steady_from_s:g} s")
    ax.plot(*p[steady].T, color="C0", lw=1.2,
            label=f"actual, {result.summary.steady_from_s:g}–{t[-1]:g} s")
    ax.plot(*p[0], "o", color="C2", ms=7, label="start")
    ax.plot(*p[-1], "s", color="C3", ms=6, label=f"end, {t[-1]:g} s")
    _reference_markers(ax, result, design)
    ax.set(xlabel="x (m)", ylabel="y (m)", title=f"Path, 0–{t[-1]:g} s (Fig. 4)")
    _square(ax, np.concatenate([p, pd]), 0.25)
    ax.grid(alpha=0.3)
    legend_beside(ax)
    return save(fig, out / "fig4_path.png")


def _square(ax, points: np.ndarray, half: float) -> None:
    """Equal axes around the points, at least ±half wide, so a hover is not magnified to
    its noise."""
    points = points[np.all(np.isfinite(points), axis=1)]
    low, high = (points.min(axis=0), points.max(axis=0)) if len(points) else (np.zeros(2),) * 2
    centre, span = (low + high) / 2, max(float((high - low).max()) / 2 * 1.08, half)
    if np.isfinite(span) and np.all(np.isfinite(centre)):
        ax.set_xlim(centre[0] - span, centre[0] + span)
        ax.set_ylim(centre[1] - span, centre[1] + span)
        ax.set_aspect("equal", adjustable="box")
    else:  # a lost flight beyond the doubles: let matplotlib choose the limits
        ax.set_aspect("equal", adjustable="datalim")


# Ticks without an accepted measurement, marked along the bottom of the tracking error:
# (what, colour, height in axes fraction, flags set, flags clear).
LINK_MARKS = (("lost, coasting", "0.45", 0.06, COASTING, GATED), ("gated", "C1", 0.12, GATED, 0),
              ("safe command", "C3", 0.18, SAFE, 0))


def link_marks(ax, t: np.ndarray, status: np.ndarray) -> None:
    """A short line at the bottom of `ax` at each tick (times t) whose measurement was lost
    or gated, or whose command was the safe one."""
    for label, colour, height, flags, clear in LINK_MARKS:
        hit = (status & flags != 0) & (status & clear == 0)
        if hit.any():
            ax.vlines(t[hit], 0, height, transform=ax.get_xaxis_transform(), color=colour,
                      lw=0.7, label=f"{label} ({100 * hit.mean():.1f} % of the ticks)")


def _error_figure(result: SimulationResult, design: Design, out: Path) -> str:
    plt = pyplot()
    spans = _Spans.of(result.time)
    fig, axes = _grid(plt, 3, spans, "Tracking errors (Fig. 5)")
    bound = result.summary.z1_neighbourhood_predicted
    status = result.status.astype(int)

    def draw(column, t, mask, envelope):
        for ax, name, colour in zip(column, ERRORS[:3], COLOURS):
            _trace(ax, t, result.errors[name][mask], envelope, colour, LABELS[name])
            ax.set_ylabel(LABELS[name])
            ax.grid(alpha=0.3)
        column[0].axhline(bound, color="k", ls=":", lw=1, label=f"‖δ‖/k1 = {bound:.3f} m")
        link_marks(column[0], result.time[:-1][mask[:-1]], status[mask[:-1]])

    _each_span(spans, axes, draw)
    return save(fig, out / "fig5_errors.png")


def _velocity_figure(result: SimulationResult, out: Path) -> str:
    plt = pyplot()
    t, v, v_hat = result.time, result.state[:, V], result.estimate[:, V_HAT]
    end = min(WINDOW_S, float(t[-1]))
    early = t <= end
    fig, axes = plt.subplots(3, 1, figsize=(8.5, 6.5), dpi=DPI)
    for i, (ax, colour) in enumerate(zip(axes[:2], COLOURS)):
        ax.plot(t[early], v_hat[early, i], color=colour, label=rf"estimate $\hat v_{'xy'[i]}$")
        ax.plot(t[early], v[early, i], "--", color="k", lw=1, label=f"true $v_{'xy'[i]}$")
        ax.set(ylabel=f"$v_{'xy'[i]}$ (m/s)", xlabel="time (s)")
        legend_beside(ax)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"first {end:g} s", fontsize=9)
    whole = _Spans.of(t).whole
    _trace(axes[2], t, result.errors["vtilde"], whole[2], "C3", LABELS["vtilde"])
    axes[2].set(ylabel=LABELS["vtilde"], xlabel="time (s)")
    axes[2].set_title(f"‖ṽ‖, {whole[0]}", fontsize=9)
    axes[2].grid(alpha=0.3)
    fig.suptitle("Velocity estimate (Fig. 6)")
    return save(fig, out / "fig6_velocity.png")


def _disturbance_figure(result: SimulationResult, out: Path) -> str:
    plt = pyplot()
    spans = _Spans.of(result.time)
    psi, truth = result.state[:, PSI], result.disturbance
    fv_hat, fomega_hat = result.estimate[:, FV_HAT], result.estimate[:, FOMEGA_HAT]
    c, s = np.cos(psi), np.sin(psi)
    body = np.stack([c * fv_hat[:, 0] + s * fv_hat[:, 1], -s * fv_hat[:, 0] + c * fv_hat[:, 1]],
                    axis=1)
    true_body = np.stack([c * truth[:, 0] + s * truth[:, 1], -s * truth[:, 0] + c * truth[:, 1]],
                         axis=1)
    fig, axes = _grid(plt, 3, spans, "Disturbance estimates (Fig. 7): estimate solid, truth dashed")
    rows = (((fv_hat[:, 0], truth[:, 0], r"$\hat f_{v,x}$", r"$f_{v,x}$"),
             (fv_hat[:, 1], truth[:, 1], r"$\hat f_{v,y}$", r"$f_{v,y}$")),
            ((body[:, 0], true_body[:, 0], r"$(R^\top \hat f_v)_1$", r"$(R^\top f_v)_1$"),
             (body[:, 1], true_body[:, 1], r"$(R^\top \hat f_v)_2$", r"$(R^\top f_v)_2$")),
            ((fomega_hat, truth[:, 2], r"$\hat f_\omega$", r"$f_\omega$"),))
    units = ("inertial (m/s²)", "body (m/s²)", "yaw (rad/s²)")

    def draw(column, t, mask, envelope):
        for ax, pairs, unit in zip(column, rows, units):
            for k, ((estimate, true, label, true_label), colour) in enumerate(zip(pairs,
                                                                                  COLOURS)):
                _trace(ax, t, estimate[mask], envelope, colour, label, hatched=k == 1)
                _trace(ax, t, true[mask], envelope, colour, true_label, dashed=True)
            ax.set_ylabel(unit)
            ax.grid(alpha=0.3)

    _each_span(spans, axes, draw)
    return save(fig, out / "fig7_disturbance.png")


def _command_figure(result: SimulationResult, design: Design, out: Path) -> str:
    plt = pyplot()
    spans = _Spans.of(result.time)
    limits = design.limits
    command, status = result.command, result.status.astype(int)
    fig, axes = _grid(plt, 2, spans, "Commands against the actuator limits "
                      f"(saturated on {100 * result.summary.saturated_fraction:.1f} % of the ticks)")
    rows = ((COMMAND.offset("thrust"), "T (N)", (limits.thrust_min, limits.thrust_max),
             SATURATES["thrust"]),
            (COMMAND.offset("torque"), "τ (N m)", (-limits.torque_max, limits.torque_max),
             SATURATES["torque"]))

    def draw(column, t, mask, envelope):
        for ax, (i, label, bounds, flag) in zip(column, rows):
            _trace(ax, t, command[mask, i], envelope, COLOURS[i], label.split()[0])
            for bound in bounds:
                if np.isfinite(bound):
                    ax.axhline(bound, color="C3", ls="--", lw=1)
            clipped = (status[mask] & flag) != 0
            if clipped.any():
                ax.plot(t[clipped], command[mask, i][clipped], "|", color="C3", ms=6,
                        label="saturated")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        column[0].plot([], [], "--", color="C3", lw=1, label="limits")

    _each_span(spans, axes, draw, per_tick=True)
    return save(fig, out / "fig8_commands.png")


def histogram(result: SimulationResult, out: Path) -> list[str]:
    plt = pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(12, 3), dpi=DPI)
    for ax, name in zip(axes, ERRORS):
        values = np.asarray(result.summary.rmse_runs[name], dtype=float)
        ax.hist(values[np.isfinite(values)], bins=30)
        ax.set(xlabel=f"RMSE {LABELS[name]}", ylabel="runs")
    fig.suptitle(f"Steady-state RMSE over {result.summary.runs} runs")
    return [save(fig, out / "mc_histogram.png")]


