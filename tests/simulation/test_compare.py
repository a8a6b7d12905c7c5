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
