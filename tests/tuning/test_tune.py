"""Certified gain tuning: the search, the winner's choice and re-check, the outputs."""

import csv
import dataclasses
import json
import re
import tomllib

import numpy as np
import pytest

from hovercraft_codegen.analysis.conditions import certify, feasible_eps
from hovercraft_codegen.cli import main
from hovercraft_codegen.design import DesignError, load_design, parse_design
from hovercraft_codegen.emit.kernels import tuning_parameters, tuning_step
from hovercraft_codegen.reports.tuning import no_winner
from hovercraft_codegen.simulation.sim import run, simulate
from hovercraft_codegen.simulation.tracking import error_gains
from hovercraft_codegen.tuning import executor as executor_module
from hovercraft_codegen.tuning import select as selection
from hovercraft_codegen.tuning.executor import LocalStart, Serial, cluster
from hovercraft_codegen.tuning.front import HV_REFERENCE, hypervolume, knee, pareto_front, ranked
from hovercraft_codegen.tuning.optimise import optimise
from hovercraft_codegen.tuning.refine import search
from hovercraft_codegen.tuning.search import (
    SEARCHED,
    Candidate,
    CandidateBatch,
    CandidateFlight,
    evaluate,
    screen_values,
)

BUDGET = 16
PAPER_GAINS = {"k1": 2.0, "k2": 1.0, "k3": 1.0, "sigma_v": 30.0, "sigma_omega": 30.0,
               "zeta_v": 0.01, "zeta_omega": 0.002}  # section 6 of the paper
PAPER_EXPERIMENT_RMSE = 0.0529  # m: the paper's gains, `simulate --scenario experiment`, 400 s
TUNED_BUDGET = 200  # the shared run on the paper's design: ~15 s


@pytest.fixture(scope="module")
def serial(design):
    return optimise(design, budget=BUDGET, seed=1)


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """`tune` on the paper's design, once for the tests of its winner and outputs."""
    out = tmp_path_factory.mktemp("tuned") / "tuned.toml"
    code = main(["tune", "--budget", str(TUNED_BUDGET), "--workers", "0", "--out", str(out)])
    return code, out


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


def test_the_tuning_step_takes_and_gives_the_step_kernels_names(design):
    """The step kernel's interface, the gains as one more input (`params`): called by name,
    its outputs are those of the call by position."""
    step = tuning_step(design)
    assert step.name_in() == ["y", "xhat", "r", "params"]
    assert step.name_out() == ["u", "u_applied", "xhat_next"]
    inputs = dict(y=[0.1, -0.2, 0.3, 0.05], xhat=np.linspace(-0.2, 0.2, 9), r=np.zeros(8),
                  params=tuning_parameters(design))
    named, positional = step(**inputs), step(*inputs.values())
    assert all(np.array_equal(named[k].full(), v.full()) for k, v in zip(step.name_out(), positional))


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
def test_search_is_deterministic_and_starts_from_the_design(design, serial):
    again = optimise(design, budget=BUDGET, seed=1)
    assert [c.gains for c in again.candidates] == [c.gains for c in serial.candidates]
    assert len(serial.candidates) == BUDGET
    assert serial.candidates[0].gains == PAPER_GAINS  # the design's own gains first
    assert not serial.candidates[0].feasible  # the paper's gains carry no certificate
    other = optimise(design, budget=BUDGET, seed=2)
    assert [c.gains for c in other.candidates] != [c.gains for c in serial.candidates]
    asked = [optimise(design, budget=60, seed=1) for _ in range(2)]  # 10 asked of the sampler
    assert [c.gains for c in asked[0].candidates] == [c.gains for c in asked[1].candidates]
    assert asked[0].candidates[:BUDGET] == serial.candidates


@pytest.mark.slow
def test_fixed_gains_are_held(design):
    result = optimise(design, budget=8, seed=1, fix=("k1", "zeta_v"))
    assert all(c.gains["k1"] == 2.0 and c.gains["zeta_v"] == 0.01 for c in result.candidates)
    with pytest.raises(DesignError, match="fix = .k9.: not a searched gain"):
        optimise(design, budget=8, fix=("k9",))


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_result(design, monkeypatch):
    monkeypatch.setattr(LocalStart, "STARTUP_CPU", -1.0)  # started whatever was measured
    monkeypatch.setattr(executor_module, "CHUNK", 4)        # chunks small enough to share
    serial = optimise(design, budget=BUDGET, seed=1)
    with cluster(workers=2) as client:
        assert client is not None
        parallel = optimise(design, budget=BUDGET, seed=1, client=client)
    assert [c.gains for c in parallel.candidates] == [c.gains for c in serial.candidates]
    assert [c.rmse for c in parallel.candidates] == [c.rmse for c in serial.candidates]
    assert parallel.executor.startswith("dask local cluster (2 workers) beside this process")


def test_a_local_cluster_that_would_not_pay_is_not_started_and_says_so(design, serial,
                                                                       monkeypatch):
    monkeypatch.setattr(LocalStart, "STARTUP_CPU", float("inf"))
    with cluster(workers=2) as client:
        result = optimise(design, budget=BUDGET, seed=1, client=client)
        assert client.ready() is None and client.on_cluster == 0
    assert [c.gains for c in result.candidates] == [c.gains for c in serial.candidates]
    assert result.executor == "serial: the local cluster was not started (its note says why)"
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
        assert isinstance(client, Serial) and client.executor == "serial"


def test_nsga2_runs_without_warnings_and_an_unknown_strategy_is_refused(design):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a library's warning would reach the user's stderr
        assert len(optimise(design, budget=8, seed=1, strategy="nsga2").candidates) == 8
    with pytest.raises(DesignError, match='strategy = .cmaes.: must be one of "tpe"'):
        optimise(design, budget=8, strategy="cmaes")


@pytest.mark.slow
def test_the_earlier_search_stays_available(design):
    result = search(design, budget=8, seed=1)
    assert len(result.candidates) == 8 and result.free == list(SEARCHED)


# --- the front -----------------------------------------------------------------------------

def _point(rmse: float, bound: float) -> Candidate:
    flight = CandidateFlight(rmse_z1=rmse, rmse_vtilde=0.0, peak_thrust=1.0, peak_torque=0.1,
                             steady_peak_thrust=1.0, steady_peak_torque=0.1,
                             steady_saturation=0.0, verdict="pass")
    return Candidate(dict(PAPER_GAINS), True, bound, 1.0, 1.0, 0.5, {"nominal": flight})


def test_front_and_hypervolume_against_a_hand_computed_case():
    a, b, c, dominated = _point(0.1, 1.0), _point(0.05, 10.0), _point(0.02, 100.0), \
        _point(0.1, 10.0)
    assert pareto_front([dominated, c, a, b]) == [a, b, c]
    # reference (0.2 m, 10²): strips of (0.2 - 0.1) × 2 + (0.1 - 0.05) × 1 decades; c sits on it
    assert hypervolume([a, b, c]) == pytest.approx(0.1 * 2 + 0.05 * 1)
    assert HV_REFERENCE == (0.2, 2.0)


def test_the_knee_is_the_point_nearest_the_scaled_ideal_point():
    """Front (RMSE, log10 bound): (0.10, 0), (0.04, 1), (0.02, 2): scaled to [0, 1] each,
    (1, 0), (0.25, 0.5), (0, 1); distances to (0, 0) 1, 0.559, 1: the middle one."""
    front = [_point(0.10, 1.0), _point(0.04, 10.0), _point(0.02, 100.0)]
    assert knee(front) is front[1]
    assert ranked(front, "balanced")[0] is front[1]
    assert ranked(front, "tracking")[0] is front[2] and ranked(front, "bound")[0] is front[0]


def test_a_failed_guard_violates_the_flights_constraint_the_sampler_is_told():
    """The sampler is told a failed flight of a scenario outside the tuning ones (a guard,
    which `verify` flies too) as a violation: one failure 1, two 2, none -1 (holds)."""
    from hovercraft_codegen.tuning.optimise import violations

    flies = _point(0.05, 10.0)
    guarded = dataclasses.replace(flies, guards={"random": "fail", "offset": "pass"})
    both = dataclasses.replace(flies, guards={"random": "fail", "offset": "fail"})
    assert [violations(c)[2] for c in (flies, guarded, both)] == [-1.0, 1.0, 2.0]
    assert not guarded.screened and flies.screened


def test_a_failed_recheck_falls_back_to_the_next_best(design, monkeypatch):
    """The best by tracking fails its full-duration re-check: the next is taken, and the
    first is listed as passed over, with why."""
    best, second, third = _point(0.03, 20.0), _point(0.04, 10.0), _point(0.05, 5.0)
    holds = selection.SampledCheck(True, True, 4, 5.0, True, True)
    monkeypatch.setattr(selection, "sampled_check", lambda design, c: holds)
    verdicts = {id(best): "verify fails: limits.within", id(second): "pass"}
    monkeypatch.setattr(selection, "recheck", lambda design, c: verdicts[id(c)])
    chosen = selection.select(design, [third, best, second])
    assert chosen.winner.rmse == 0.04 and chosen.winner.eligible
    assert [(c.rmse, why) for c, why in chosen.passed_over] == [(0.03, "verify fails: limits.within")]
    assert chosen.candidates[0].sampled is None  # third: never checked
    capped = selection.select(design.replace(tuning={"checks": 1}), [third, best, second])
    assert capped.winner is None
    assert no_winner(design.replace(tuning={"checks": 1}), capped).endswith(
        "recheck 1; 2 more passed the screens but only the best 1 are checked ([tuning] checks)")
    assert selection.select(design, [best, second], objective="bound").winner.bound == 10.0


# --- the command line ----------------------------------------------------------------------

@pytest.mark.slow
def test_the_winner_on_the_papers_design_verifies_and_tracks_better(tuned, design_path):
    code, out = tuned
    assert code == 0
    assert main(["verify", str(design_path)]) == 1  # the paper's gains: Theorem 3 infeasible
    assert main(["verify", str(out)]) == 0
    flight = simulate(load_design(out), scenario="experiment").summary  # 400 s
    assert flight["verdict"] == "pass" and flight["duration_s"] == 400.0
    assert flight["rmse_z1"] < PAPER_EXPERIMENT_RMSE  # tracks better than the paper's gains
    tuned_design = parse_design(tomllib.loads(out.read_text()), str(out))
    assert tuned_design.controller.delta == load_design(design_path).controller.delta


HIGH_GAIN = {"k1": 3.97, "k2": 1.18, "k3": 0.991, "sigma_v": 139.0, "sigma_omega": 10.2,
             "zeta_v": 0.007, "zeta_omega": 2.81}  # certified, 0.0326 m in the experiment


@pytest.mark.slow
def test_a_winner_must_keep_every_scenario_of_the_file(tmp_path, design_path, capsys):
    """Certified gains that track the experiment at 0.0326 m (400 s) saturate the file's
    `random` scenario (twice the experiment's noise): verify fails them there, so the tuner
    (which flies every scenario of the file, the tuning ones for its objective) passes
    them over."""
    text = design_path.read_text()
    for name, value in HIGH_GAIN.items():
        text = re.sub(rf"(?m)^{name} = [0-9.]+", f"{name} = {value}", text)
    path = tmp_path / "high_gain.toml"
    path.write_text(text)
    assert main(["verify", str(path), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["conditions"]["feasible"] and report["flights"]["experiment"]["verdict"] == "pass"
    assert report["flights"]["experiment"]["rmse_z1"] < 0.035
    assert report["flights"]["random"]["verdict"] == "fail"
    (candidate,) = evaluate(load_design(design_path), [HIGH_GAIN])
    assert candidate.guards["random"] == "fail" and not candidate.flies


@pytest.mark.slow
def test_the_outputs_list_every_candidate_and_the_front(tuned):
    code, out = tuned
    rows = list(csv.DictReader(out.with_name("tuned_candidates.csv").open()))
    assert len(rows) == TUNED_BUDGET
    assert {k: float(rows[0][k]) for k in SEARCHED} == PAPER_GAINS
    assert {r["eligible"] for r in rows} <= {"yes", "no", "not checked"}
    assert rows[0]["theorem3"] == "no" and rows[0]["eligible"] == "no"
    front = json.loads(out.with_name("tuned_pareto.json").read_text())["front"]
    points = {int(r["candidate"]): (float(r["rmse_z1_worst"]), float(r["bound"])) for r in rows
              if r["theorem3"] == r["observer"] == r["flights"] == "yes"}
    close = 1 - 1e-5  # the CSV's 6 digits
    for entry in front:  # no other screened candidate dominates a point of the front
        assert entry["candidate"] in points
        assert not any(p[0] < close * entry["rmse_z1"] and p[1] < close * entry["bound"]
                       for i, p in points.items() if i != entry["candidate"])
    winner = [r for r in rows if r["recheck"] == "pass"]
    assert len(winner) == 1 and winner[0]["eligible"] == "yes"
    assert int(winner[0]["delay_margin_samples"]) >= 2
    assert float(winner[0]["min_rate_hz"]) <= 0.5 * 45.0
    for name in ("tuned_pareto.png", "tuned_hypervolume.png"):
        assert out.with_name(name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = out.with_name("tuned_report.md").read_text()
    assert "Objective `tracking`" in report
    assert not re.search(r"see (above|below)", report)  # it refers to nothing it lacks


WAYPOINTS = """
[reference]
kind = "waypoints"
points = [[0.0, 0.0], [1.5, 0.3], [2.0, 1.5], [1.0, 2.2], [-0.5, 1.8], [-1.0, 0.6]]
times = [0.0, 5.0, 11.0, 16.0, 21.0, 27.0, 32.0]
closed = true
"""


def _variant(design_path, tmp_path, replaced: str, added: str = "") -> str:
    """The paper's design file with its [reference] replaced (or kept) and text added."""
    text = design_path.read_text()
    if replaced:
        start = text.index("[reference]")
        text = text[:start] + replaced + text[text.index("[simulation]"):]
    path = tmp_path / "design.toml"
    path.write_text(text + added)
    return str(path)


@pytest.mark.slow
def test_a_closed_waypoint_path_ends_with_a_design_verify_accepts(design_path, tmp_path,
                                                                 capsys):
    """A six-waypoint, 32 s lap (where the winner of the smallest bound failed its own
    re-check, and nothing was written): a winner that verify accepts and whose flights, as
    simulate flies them, pass."""
    path = _variant(design_path, tmp_path, WAYPOINTS, "\n[tuning]\nbudget = 60\n")
    text = (tmp_path / "design.toml").read_text().replace("duration = 400.0", "duration = 64.0")
    (tmp_path / "design.toml").write_text(text.replace("steady_from = 100.0", "steady_from = 32.0"))
    out = tmp_path / "tuned.toml"
    assert main(["tune", path, "--workers", "0", "--out", str(out)]) == 0
    assert main(["verify", str(out)]) == 0
    tuned = tomllib.loads(out.read_text())["reference"]
    assert tuned["kind"] == "waypoints" and tuned["closed"] is True and len(tuned["points"]) == 6
    for scenario in ("nominal", "experiment"):
        assert simulate(load_design(out), scenario=scenario).summary["verdict"] == "pass"


def test_a_box_with_no_eligible_point_exits_1_with_the_counts(design_path, tmp_path, capsys,
                                                             design):
    box = "k1 = [0.001, 0.002]\nk2 = [0.001, 0.002]\nk3 = [0.001, 0.002]\n"
    path = _variant(design_path, tmp_path, "", f"\n[tuning]\nbudget = 8\n{box}")
    for corner in ((0.001, 0.001, 0.001), (0.002, 0.002, 0.002)):  # the oracle: certify
        low = design.replace(controller=dict(zip(("k1", "k2", "k3"), corner)))
        assert not certify(low).conditions.feasible
    out = tmp_path / "tuned.toml"
    assert main(["tune", path, "--workers", "0", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("hovercraft-codegen: no eligible candidate of 8 (0 given the "
                              "sampled certificate); ruled out by theorem3 8")
    assert not out.exists() and not (tmp_path / "tuned_candidates.csv").exists()


@pytest.mark.parametrize("added, message", [
    ("speed = 3", "unknown key [tuning] speed; allowed: budget"),
    ('objective = "fast"', '[tuning] objective = \'fast\': must be one of "tracking"'),
    ("k1 = [5.0, 1.0]", "[tuning] k1 = [5.0, 1.0]: must be [low, high] with low below high"),
    ("min_delay_margin = -1", "[tuning] min_delay_margin = -1: must be a whole number in [0, 64]"),
    ('scenarios = ["nominal", "storm"]', "[tuning] scenarios names 'storm', which the design "
                                         "file does not define"),
])
def test_a_bad_tuning_key_is_exit_2_in_one_line(design_path, tmp_path, capsys, added, message):
    path = _variant(design_path, tmp_path, "", f"\n[tuning]\n{added}\n")
    out = tmp_path / "tuned.toml"
    assert main(["tune", path, "--workers", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_a_design_without_a_tuning_scenario_is_refused_before_any_work(tmp_path, capsys, root):
    text = (root / "design" / "hovercraft.toml").read_text()
    cut = text[:text.index("[scenario.experiment]")]
    (tmp_path / "d.toml").write_text(cut)
    assert main(["tune", str(tmp_path / "d.toml"), "--workers", "0",
                 "--out", str(tmp_path / "t.toml")]) == 2
    err = capsys.readouterr().err
    assert "scenarios names 'experiment'" in err and "tune: 0/" not in err


def test_tune_says_on_stderr_why_a_local_cluster_was_not_used(design_path, tmp_path,
                                                              monkeypatch, capsys):
    monkeypatch.setattr(LocalStart, "STARTUP_CPU", float("inf"))
    code = main(["tune", str(design_path), "--budget", str(BUDGET), "--seed", "1",
                 "--out", str(tmp_path / "tuned.toml")])
    out, err = capsys.readouterr()
    assert code in (0, 1), err
    assert "tune: the local cluster was not used (not started: measured" in err


def test_select_refuses_an_unknown_objective_at_its_boundary(design):
    from hovercraft_codegen.design import DesignError
    from hovercraft_codegen.tuning.select import select

    with pytest.raises(DesignError, match="objective = 'speed': must be one of \"tracking\", \"bound\""):
        select(design, [], objective="speed")
    assert select(design, [], objective="balanced").winner is None  # known: nothing to choose from


def test_dask_logs_nothing_to_stderr_while_tune_runs():
    """Inside quiet_dask (cluster() runs the search in it) no distributed logger emits and no
    warning of distributed's is shown, and worker processes inherit a critical log level;
    outside it, as before."""
    import logging
    import os
    import warnings

    from hovercraft_codegen.tuning.executor import quiet_dask

    pytest.importorskip("distributed")
    emitted = []
    handler = logging.Handler()
    handler.emit = emitted.append
    worker = logging.getLogger("distributed.worker")
    worker.addHandler(handler)
    before = os.environ.get("DASK_LOGGING__DISTRIBUTED")
    try:
        with warnings.catch_warnings(record=True) as shown:
            warnings.simplefilter("always")
            with quiet_dask():
                worker.error("CommClosedError in a heartbeat")
                warnings.warn_explicit("port in use", UserWarning, "distributed/node.py", 1,
                                       module="distributed.node")
                warnings.warn_explicit("ours", UserWarning, "hovercraft_codegen/x.py", 1,
                                       module="hovercraft_codegen.x")
                assert os.environ["DASK_LOGGING__DISTRIBUTED"] == "critical"
        assert emitted == [] and [str(w.message) for w in shown] == ["ours"]
        assert os.environ.get("DASK_LOGGING__DISTRIBUTED") == before
        worker.error("after the search")
        assert [r.getMessage() for r in emitted] == ["after the search"]
    finally:
        worker.removeHandler(handler)
