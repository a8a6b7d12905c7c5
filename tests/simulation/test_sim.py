"""Closed-loop simulation with the generated controller."""

import json

import numpy as np
import pytest

from hovercraft_codegen.cli import main
from hovercraft_codegen.design import DesignError
from hovercraft_codegen.layout import PLANT
from hovercraft_codegen.simulation.scenario import disturbance, draw_disturbance
from hovercraft_codegen.simulation.sim import simulate

PSI = PLANT.offset("psi")






def test_nominal_settles_in_the_predicted_neighbourhood(design):
    s = simulate(design, duration=60).summary
    assert s["finite"] and s["runs"] == 1
    assert s["max_z1_steady"] <= s["z1_neighbourhood_predicted"] * 1.05
    assert s["rmse_vtilde"] < 0.01


def test_summary_keys(design):
    s = simulate(design, duration=10).summary
    for key in ("rmse_z1", "rmse_z2", "rmse_z3", "rmse_vtilde", "sd_z1", "sd_z2", "sd_z3",
                "sd_vtilde", "steady_from_s"):
        assert isinstance(s[key], float)


def test_random_disturbance_has_the_bounded_derivative(design):
    scenario = design.scenario("random")
    draw = draw_disturbance(scenario, 3, np.random.default_rng(0))
    t = np.broadcast_to(np.linspace(0, 50, 200001), (3, 200001))
    f = disturbance(scenario, t, draw)
    rate = np.abs(np.diff(f, axis=1)) / (t[0, 1] - t[0, 0])
    bound = np.abs([*scenario.fv, scenario.fomega]) * scenario.frequency
    assert np.all(rate.max(axis=(0, 1)) <= bound * 1.001)


def test_delay_noise_and_plant_mismatch_change_the_result(design):
    base = simulate(design, duration=30, scenario="constant").summary["rmse_z1"]
    assert simulate(design, duration=30, scenario="mismatch").summary["rmse_z1"] != base
    delayed = design.replace(scenarios=(design.scenario("nominal").__class__(name="d", delay=2),))
    assert simulate(delayed, duration=30, scenario="d").summary["rmse_z1"] != pytest.approx(
        simulate(design, duration=30).summary["rmse_z1"], rel=1e-9)


def test_monte_carlo_is_vectorised_and_seeded(design):
    a = simulate(design, duration=10, scenario="random", runs=6, seed=3)
    b = simulate(design, duration=10, scenario="random", runs=6, seed=3)
    assert a.errors["z1"].shape == (len(a.time), 6) and a.state is None
    assert a.summary["rmse_z1_runs"] == b.summary["rmse_z1_runs"]
    assert len(set(a.summary["rmse_z1_runs"])) == 6
    assert set(a.summary["rmse_z1_percentiles"]) == {"p5", "p25", "p50", "p75", "p95"}


def test_heading_wrap_causes_no_transient(design):
    wrapped = simulate(design, duration=40, wrap_heading=True)
    unwrapped = simulate(design, duration=40, wrap_heading=False)
    assert np.abs(wrapped.state[:, PSI]).max() > 4 * np.pi  # the heading turned several times
    assert np.allclose(wrapped.command, unwrapped.command, atol=1e-9)


@pytest.mark.slow
def test_one_hour_endurance(design):
    result = simulate(design, duration=3600, scenario="offset")
    s = result.summary
    assert s["finite"] and s["saturated_fraction"] > 0
    assert np.abs(result.state[:, PSI]).max() > 100 * 2 * np.pi  # hundreds of turns
    late = result.time > 600
    assert result.errors["z1"][late].max() < 0.1


def test_bad_arguments(design):
    with pytest.raises(DesignError, match="scenario = 'windy': no such scenario"):
        simulate(design, duration=1, scenario="windy")
    with pytest.raises(DesignError, match="runs"):
        simulate(design, duration=1, runs=0)
    with pytest.raises(DesignError, match="duration"):
        simulate(design, duration=float("nan"))


def test_cli_writes_outputs(tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--duration", "20", "--scenario", "experiment", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "experiment"
    for name in ("fig4_path.png", "fig5_errors.png", "fig6_velocity.png", "fig7_disturbance.png",
                 "report.md", "timeseries.npz"):
        assert (out / name).stat().st_size > 0
    assert main(["simulate", "--duration", "5", "--runs", "3", "--out", str(tmp_path / "mc")]) == 0
    assert (tmp_path / "mc" / "mc_histogram.png").exists()
    assert main(["simulate", "--scenario", "nope", "--out", str(tmp_path / "x")]) == 2


def test_an_oversized_run_is_refused_before_allocating(design):
    with pytest.raises(DesignError, match="GiB"):
        simulate(design, duration=1e5, runs=1000)
    with pytest.raises(DesignError, match=r"must be 2 to 1e\+07 \(0.0444444 s to 222222 s\)"):
        simulate(design, duration=1e6)
