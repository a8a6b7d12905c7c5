"""What sampling costs: discretisations against the continuous-time loop."""

import pytest

from hovercraft_codegen.simulation.compare import (
    best_scheme,
    render_markdown,
    row_count,
    sampling_table,
)


@pytest.mark.slow
def test_exact_discretisation_beats_euler_and_sampling_converges(design):
    done = []
    rows = sampling_table(design, scenarios=("nominal",), duration=30.0, progress=done.append)
    assert len(done) == len(rows) == row_count(("nominal",))
    assert done[0] == "nominal, continuous time (DOP853)"
    by_label = {r.label: r for r in rows}
    continuous = by_label["continuous time (DOP853)"]
    fast, exact, euler = by_label["2000 Hz, exact"], by_label["45 Hz, exact"], by_label["45 Hz, euler"]
    assert best_scheme(rows, 45.0) == "exact"
    assert continuous.rmse_vtilde <= fast.rmse_vtilde < exact.rmse_vtilde < euler.rmse_vtilde
    assert abs(fast.rmse_z1 - continuous.rmse_z1) < 1e-3
    assert abs(by_label["1000 Hz, exact"].rmse_z1 - continuous.rmse_z1) < 1e-3
    assert all(r.spectral_radius < 1 for r in rows)
    assert render_markdown(rows).count("\n") == len(rows) + 1


def test_a_short_table_has_its_rows_in_order_and_converges(design):
    """Eight seconds of the nominal flight (fast; the slow test flies 30 s): the rows'
    order and labels, the progress, exact discretisation (each row's spectral radius is
    e^(λh) of the same slowest observer mode), and the 2000 Hz loop at the continuous one."""
    done = []
    rows = sampling_table(design, scenarios=("nominal",), duration=8.0, progress=done.append)
    assert [r.label for r in rows] == ["continuous time (DOP853)", "1000 Hz, exact",
                                       "2000 Hz, exact", "45 Hz, exact", "45 Hz, euler"]
    assert [(r.rate_hz, r.scheme, r.scenario) for r in rows[1:]] == [
        (1000.0, "exact", "nominal"), (2000.0, "exact", "nominal"), (45.0, "exact", "nominal"),
        (45.0, "euler", "nominal")]
    assert done == [f"nominal, {r.label}" for r in rows]
    rates = [r.spectral_radius ** r.rate_hz for r in rows[1:4]]  # e^λ of one mode, per second
    assert max(rates) - min(rates) < 1e-9 and 0 < rates[0] < 1
    continuous, fast, exact, euler = rows[0], rows[2], rows[3], rows[4]
    assert abs(fast.rmse_z1 - continuous.rmse_z1) < 1e-3
    assert fast.rmse_vtilde < exact.rmse_vtilde < euler.rmse_vtilde


def _row(label, rate, scheme, scenario, vtilde):
    from hovercraft_codegen.simulation.compare import SamplingRow

    return SamplingRow(label, rate, scheme, scenario, 0.9995, vtilde, 0.05)


def test_the_best_scheme_sums_over_the_scenarios_at_the_design_rate():
    rows = [_row("45 Hz, exact", 45.0, "exact", "nominal", 0.3),
            _row("45 Hz, euler", 45.0, "euler", "nominal", 0.2),
            _row("45 Hz, exact", 45.0, "exact", "constant", 0.1),
            _row("45 Hz, euler", 45.0, "euler", "constant", 0.3),
            _row("1000 Hz, exact", 1000.0, "exact", "nominal", 5.0)]
    assert best_scheme(rows, 45.0) == "exact"  # 0.4 against 0.5; the 1000 Hz row not counted
    assert best_scheme(rows[:2], 45.0) == "euler"


def test_the_markdown_table_shows_each_row():
    continuous = _row("continuous time (DOP853)", float("inf"), "continuous", "nominal", 0.0)
    text = render_markdown([continuous, _row("45 Hz, exact", 45.0, "exact", "nominal", 0.00065)])
    assert text.splitlines() == [
        "| scenario | loop | discrete spectral radius | RMSE ‖ṽ‖ (m/s) | RMSE ‖z1‖ (m) |",
        "|---|---|---|---|---|",
        "| nominal | continuous time (DOP853) | — | 0.00000 | 0.05000 |",
        "| nominal | 45 Hz, exact | 0.999500 | 0.00065 | 0.05000 |"]
