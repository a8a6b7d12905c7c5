"""Certified gain tuning."""

import tomllib

import numpy as np
import pytest

from hovercraft_codegen.analysis.conditions import certify, feasible_eps
from hovercraft_codegen.cli import main
from hovercraft_codegen.design import DesignError, load_design, parse_design
from hovercraft_codegen.emit.kernels import tuning_parameters
from hovercraft_codegen.simulation.sim import run, simulate
from hovercraft_codegen.simulation.tracking import error_gains
from hovercraft_codegen.tuning.search import (
    SEARCHED,
    CandidateBatch,
    LocalStart,
    cluster,
    pareto_front,
    screen_values,
    search,
)

BUDGET = 16


@pytest.fixture(scope="module")
def serial(design):
    return search(design, budget=BUDGET, seed=1)


def test_screen_agrees_with_the_exact_conditions(design):
    rng = np.random.default_rng(0)
    gains = {"k1": rng.uniform(0.2, 5, 40), "k2": rng.uniform(0.2, 10, 40),
             "k3": rng.uniform(0.5, 100, 40), "sigma_v": rng.uniform(5, 100, 40),
             "sigma_omega": rng.uniform(5, 100, 40), "zeta_v": rng.uniform(0.05, 5, 40),
             "zeta_omega": rng.uniform(0.05, 5, 40)}
    low, high = feasible_eps(screen_values(design, gains))
    for i in range(40):
        one = design.replace(controller={k: gains[k][i] for k in ("k1", "k2", "k3")},
                             observer={k: gains[k][i] for k in SEARCHED[3:]})
        assert certify(one).conditions.feasible == bool(low[i] < high[i])


def test_candidate_batch_flies_like_the_generated_c(design):
    ctrl = CandidateBatch(design, np.array([tuning_parameters(design)] * 2))
    batch = run(design, design.scenario("constant"), ctrl, 10.0, 2, 1, randomize=False,
                gains=np.array([error_gains(design)] * 2))
    single = simulate(design, duration=10.0, scenario="constant")
    assert np.allclose(batch.errors["z1"][:, 0], single.errors["z1"], atol=1e-8)
    assert np.allclose(batch.errors["z1"][:, 1], single.errors["z1"], atol=1e-8)


def test_the_c_tuning_step_flies_like_the_casadi_map(design):
    """The generated C of the tuning step, in the C loop, against the CasADi virtual machine
    mapped over the candidates, in the Python loop: the same flights."""
    other = design.replace(controller={"k1": 1.2, "k3": 6.0}, observer={"sigma_v": 20.0})
    params = np.array([tuning_parameters(design), tuning_parameters(other)])
    gains = np.array([error_gains(design), error_gains(other)])
    ctrl = CandidateBatch(design, params)
    for scenario in ("experiment", "random"):
        python = run(design, design.scenario(scenario), ctrl, 20.0, 2, 1, randomize=False,
                     gains=gains)
        c = run(design, design.scenario(scenario), ctrl, 20.0, 2, 1, randomize=False,
                gains=gains, loop=ctrl.loop)
        assert np.abs(python.command - c.command).max() <= 1e-12
        assert np.array_equal(python.status, c.status)
        for name in python.errors:
            assert np.abs(python.errors[name] - c.errors[name]).max() <= 1e-12


@pytest.mark.slow
def test_search_is_deterministic_and_certified(design, serial):
    again = search(design, budget=BUDGET, seed=1)
    assert [c.gains for c in again.candidates] == [c.gains for c in serial.candidates]
    assert len(serial.candidates) == BUDGET
    w = serial.winner
    assert w is not None and w.eligible and w.bound > 0
    assert all(w.bound <= c.bound for c in serial.candidates if c.eligible)
    front = pareto_front(serial.candidates)
    assert front and all(c.eligible for c in front)


@pytest.mark.slow
def test_fixed_gains_are_held(design):
    result = search(design, budget=8, seed=1, fix=("k1", "zeta_v"))
    assert all(c.gains["k1"] == 2.0 and c.gains["zeta_v"] == 0.01 for c in result.candidates)
    with pytest.raises(DesignError, match="fix = .k9.: not a searched gain"):
        search(design, budget=8, fix=("k9",))


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_result(design, serial, monkeypatch):
    monkeypatch.setattr(LocalStart, "STARTUP_CPU", -1.0)  # started whatever was measured
    with cluster(workers=2) as client:
        assert client is not None
        parallel = search(design, budget=BUDGET, seed=1, client=client)
    assert [c.gains for c in parallel.candidates] == [c.gains for c in serial.candidates]
    assert parallel.winner.gains == serial.winner.gains
    assert parallel.executor.startswith("dask local cluster (2 workers) beside this process")


def test_a_local_cluster_that_would_not_pay_is_not_started_and_says_so(design, serial,
                                                                       monkeypatch):
    monkeypatch.setattr(LocalStart, "STARTUP_CPU", float("inf"))
    with cluster(workers=2) as client:
        result = search(design, budget=BUDGET, seed=1, client=client)
        assert client.ready() is None and client.on_cluster == 0
    assert [c.gains for c in result.candidates] == [c.gains for c in serial.candidates]
    assert result.executor.startswith("serial: the local cluster was not started")
    assert result.note.startswith("the local cluster was not used (not started: measured")


def test_without_the_extra_it_runs_serially(monkeypatch, capsys):
    import builtins

    real = builtins.__import__

    def no_distributed(name, *args, **kwargs):
        if name == "distributed":
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_distributed)
    with pytest.warns(UserWarning, match="not installed"), cluster(workers=2) as client:
        assert client is None


@pytest.mark.slow
def test_cli_writes_a_design_that_verify_passes(tmp_path, capsys):
    out = tmp_path / "tuned.toml"
    assert main(["tune", "--budget", str(BUDGET), "--seed", "1", "--workers", "0",
                 "--out", str(out)]) == 0
    assert f"tune: {BUDGET}/{BUDGET} candidates" in capsys.readouterr().err  # off a terminal
    tuned = parse_design(tomllib.loads(out.read_text()), str(out))
    assert main(["verify", str(out)]) == 0
    assert main(["generate", str(out), "--out", str(tmp_path / "gen")]) == 0
    report = (tmp_path / "tuned_report.md").read_text()
    assert "no certificate" in report and "certified bound" in report
    assert (tmp_path / "tuned_pareto.png").stat().st_size > 0
    assert tuned.controller.delta == load_design("design/hovercraft.toml").controller.delta
    assert main(["tune", "--fix", "nope", "--out", str(tmp_path / "x.toml")]) == 2


def test_tune_says_on_stderr_why_a_local_cluster_was_not_used(design_path, tmp_path,
                                                              monkeypatch, capsys):
    monkeypatch.setattr(LocalStart, "STARTUP_CPU", float("inf"))
    code = main(["tune", str(design_path), "--budget", str(BUDGET), "--seed", "1",
                 "--out", str(tmp_path / "tuned.toml")])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "tune: the local cluster was not used (not started: measured" in err
    assert "candidates (serial: the local cluster was not started, see above)" in out
