"""What sampling costs: discretisations against the continuous-time limit."""

from hovercraft_codegen.compare import best_scheme, render_markdown, sampling_table


def test_exact_discretisation_beats_euler_and_approaches_the_limit(design):
    rows = sampling_table(design, scenarios=("nominal",), duration=30.0)
    by_label = {r.label: r for r in rows}
    limit = by_label["continuous limit (2000 Hz)"]
    exact, euler = by_label["45 Hz, exact"], by_label["45 Hz, euler"]
    assert best_scheme(rows, 45.0) == "exact"
    assert limit.rmse_vtilde < exact.rmse_vtilde < euler.rmse_vtilde
    assert abs(by_label["continuous limit (1000 Hz)"].rmse_z1 - limit.rmse_z1) < 1e-3
    assert all(r.spectral_radius < 1 for r in rows)
    assert render_markdown(rows).count("\n") == len(rows) + 1
