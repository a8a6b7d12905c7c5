"""Simulation figures: windows stated, envelopes of long flights, markers for points."""

from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hovercraft_codegen.reports.flight_figures import (  # noqa: E402
    _envelope,
    _reference_markers,
    _Spans,
    link_marks,
)
from hovercraft_codegen.reports.simulation import write_outputs  # noqa: E402
from hovercraft_codegen.simulation.sim import simulate  # noqa: E402


def test_long_flights_show_the_whole_and_a_window():
    short, long = _Spans.of(np.arange(0, 60.01, 0.5)), _Spans.of(np.arange(0, 400.01, 0.5))
    assert [c[0] for c in short.columns] == ["0–60 s"]
    assert [c[0] for c in long.columns] == ["whole flight, 0–400 s (min–max per 10 s)",
                                            "window 380–400 s"]
    assert long.columns[1][1].sum() == 41 and long.columns[0][2] and not long.columns[1][2]


def test_envelope_holds_every_bin_extreme():
    t = np.linspace(0, 100, 4501)
    y = np.sin(3 * t) * (1 + t / 100)
    edges, lo, hi = _envelope(t, y)
    assert len(edges) == 11 and edges[0] == 0 and edges[-1] == 100
    for k in range(10):
        inside = (t >= edges[k]) & ((t < edges[k + 1]) | (k == 9))  # the last bin is closed
        assert lo[k] == y[inside].min() and hi[k] == y[inside].max()


def _labels(ax) -> list[str]:
    return [line.get_label() for line in ax.get_lines()]


def test_hover_targets_and_waypoints_are_marked():
    still = SimpleNamespace(reference=np.tile([0.3, -0.2, *[0.0] * 8], (5, 1)))
    fig, ax = plt.subplots()
    _reference_markers(ax, still, SimpleNamespace(reference=SimpleNamespace(kind="point")))
    assert "hover target" in _labels(ax)
    moving = SimpleNamespace(reference=np.column_stack([np.linspace(0, 1, 5)] * 10))
    design = SimpleNamespace(reference=SimpleNamespace(kind="waypoints",
                                                      points=[[0, 0], [1, 1], [2, 0]]))
    fig, ax = plt.subplots()
    _reference_markers(ax, moving, design)
    assert _labels(ax) == ["waypoints"] and len(ax.texts) == 3
    plt.close("all")


def test_a_flight_writes_the_command_figure(design, tmp_path):
    result = simulate(design, duration=5.0, scenario="experiment")
    names = write_outputs(result, design, tmp_path)
    assert "fig8_commands.png" in names and (tmp_path / "fig8_commands.png").stat().st_size > 0
    assert "![fig8_commands.png]" in (tmp_path / "report.md").read_text()


def test_lost_gated_and_safe_ticks_are_marked_apart():
    """A lost tick (COASTING alone), a gated one (COASTING | GATED), a safe one: three
    sets of marks, each at its own ticks, labelled with its share of the ticks."""
    fig, ax = plt.subplots()
    t = np.arange(8.0)
    status = np.array([0, 8, 8 | 16, 0, 32, 8 | 1, 0, 0])
    link_marks(ax, t, status)
    marks = {c.get_label(): sorted(s[0][0] for s in c.get_segments()) for c in ax.collections}
    assert marks == {"lost, coasting (25.0 % of the ticks)": [1.0, 5.0],
                     "gated (12.5 % of the ticks)": [2.0],
                     "safe command (12.5 % of the ticks)": [4.0]}
    plt.close(fig)
