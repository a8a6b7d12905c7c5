"""Simulation figures: windows stated, envelopes of long flights, markers for points."""

from types import SimpleNamespace

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hovercraft_codegen.reports import flight_figures as figures_module  # noqa: E402
from hovercraft_codegen.reports.flight_figures import (  # noqa: E402
    _envelope,
    _reference_markers,
    _Spans,
    link_marks,
)
from hovercraft_codegen.reports.simulation import (  # noqa: E402
    _report,
    flies_the_papers_ellipse,
    write_outputs,
)
from hovercraft_codegen.simulation.sim import simulate  # noqa: E402


def test_long_flights_show_the_transient_the_whole_and_the_end():
    short, long = _Spans.of(np.arange(0, 60.01, 0.5)), _Spans.of(np.arange(0, 60.51, 0.5))
    assert [c[0] for c in short.columns] == ["0–60 s"] and short.whole is short.columns[0]
    assert [c[0] for c in long.columns] == ["transient, 0–20 s",
                                            "whole flight, 0–60.5 s (min–max per 10 s)",
                                            "end, 40.5–60.5 s"]
    assert long.columns[0][1].sum() == 41 and long.columns[2][1].sum() == 41  # 0..20, 40.5..60.5
    assert [c[2] for c in long.columns] == [False, True, False] and long.whole is long.columns[1]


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


@pytest.fixture(scope="module")
def long_flight(design):
    return simulate(design, duration=70.0, scenario="experiment")


def drawn(result, design, monkeypatch, tmp_path) -> dict:
    """The figures of a flight as matplotlib figures (drawn here, not saved), by file name."""
    kept = {}

    def keep(fig, path):
        fig.canvas.draw()
        kept[path.name] = fig
        return path.name

    monkeypatch.setattr(figures_module, "save", keep)
    monkeypatch.setattr(figures_module, "render", lambda figures: [f() for f in figures])
    figures_module.flight_figures(result, design, tmp_path)
    return kept


def test_legends_sit_off_the_data(long_flight, design, monkeypatch, tmp_path):
    """No legend of any figure overlaps any axes: each sits beside its row."""
    figures = drawn(long_flight, design, monkeypatch, tmp_path)
    assert len(figures) == 5
    for name, fig in figures.items():
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        assert legends, name
        for legend in legends:
            box = legend.get_window_extent()
            for ax in fig.axes:
                assert not box.overlaps(ax.get_window_extent()), (name, ax.get_ylabel())
    plt.close("all")


def test_x_and_y_envelopes_are_told_apart(long_flight, design, monkeypatch, tmp_path):
    """Fig. 7's whole-flight column: x filled, y hatched, in two colours, both in the legend."""
    fig = drawn(long_flight, design, monkeypatch, tmp_path)["fig7_disturbance.png"]
    inertial = fig.axes[1]  # row 1, column 2 of 3: the envelope of the whole flight
    assert inertial.get_title().startswith("whole flight")
    bands = {c.get_label(): c for c in inertial.collections if c.get_label().startswith("$")}
    x, y = bands[r"$\hat f_{v,x}$"], bands[r"$\hat f_{v,y}$"]
    assert not x.get_hatch() and y.get_hatch() == figures_module.HATCH
    assert tuple(x.get_edgecolor()[0][:3]) != tuple(y.get_edgecolor()[0][:3])
    legend = [text.get_text() for text in fig.axes[2].get_legend().get_texts()]
    assert r"$\hat f_{v,x}$" in legend and r"$\hat f_{v,y}$" in legend
    plt.close("all")


def test_the_papers_column_only_for_the_papers_ellipse(design):
    assert flies_the_papers_ellipse(design)  # dx = 1.1 m as printed
    assert not flies_the_papers_ellipse(design.replace(reference={"dx": 1.1001}))
    assert not flies_the_papers_ellipse(design.replace(reference={"center": (0.0, -0.1999)}))
    result = simulate(design, duration=5.0, scenario="nominal")
    assert "paper, experiment (RMSE / SD)" in _report(result, design, [])
    other = design.replace(reference={"dx": 1.2})
    report = _report(result, other, [])
    assert "paper" not in report and "| error | RMSE | SD |" in report


def test_monte_carlo_statistics_say_what_they_are_of(design):
    result = simulate(design, duration=5.0, scenario="experiment", runs=3)
    report = _report(result, design, [])
    assert "| error | median over 3 runs of RMSE | median over 3 runs of SD |" in report
    assert "then their medians over the 3 runs" in report
    assert "percentiles of each run's steady-state RMSE (p50 is the median above)" in report
    one = _report(simulate(design, duration=5.0, scenario="experiment"), design, [])
    assert "median" not in one and "percentiles" not in one
