"""The focus stage (CMA-ES on the winner's objective) on a synthetic problem whose optimum
and constraint are known: a bowl in the log-gains with its minimum at OPTIMUM, certified
only below K1_CEILING."""

import math

import pytest

from hovercraft_codegen.tuning import focus as focus_module
from hovercraft_codegen.tuning import optimise as optimise_module
from hovercraft_codegen.tuning.executor import Serial
from hovercraft_codegen.tuning.search import SEARCHED, Candidate, CandidateFlight

OPTIMUM = {"k1": 3.0, "k2": 0.5, "k3": 0.8, "sigma_v": 120.0, "sigma_omega": 60.0,
           "zeta_v": 0.008, "zeta_omega": 0.03}
K1_CEILING = 3.5  # "Theorem 3" holds for k1 below it


def _flight(rmse: float) -> CandidateFlight:
    return CandidateFlight(rmse, 0.0, 1.0, 0.1, 1.0, 0.1, 0.0, "pass")


def _candidate(gains: dict[str, float], optimum: dict[str, float] = OPTIMUM) -> Candidate:
    """RMSE 0.03 m at `optimum`, growing with the squared log-distance from it."""
    distance = sum(math.log(gains[g] / optimum[g]) ** 2 for g in SEARCHED)
    feasible = gains["k1"] < K1_CEILING
    return Candidate(gains=dict(gains), feasible=feasible, bound=1.0, lambda_max_qv=1.0,
                     lambda_max_qw=1.0, spectral_radius=0.9,
                     simulated={"nominal": _flight(0.03 + 0.01 * distance)} if feasible else {},
                     min_theta=math.log(K1_CEILING / gains["k1"]))


@pytest.fixture
def synthetic(monkeypatch):
    """The problem every candidate is evaluated on; its optimum can be moved."""
    problem = {"optimum": OPTIMUM}

    def evaluate_all(design, points, executor, progress):
        return [_candidate(p, problem["optimum"]) for p in points]

    monkeypatch.setattr(focus_module, "evaluate_all", evaluate_all)
    monkeypatch.setattr(optimise_module, "evaluate_all", evaluate_all)
    return problem


def _start(**changes: float) -> Candidate:
    """0.7× the optimum (k1 at 2), inside the box, or as changed."""
    return _candidate({**{g: 0.7 * v for g, v in OPTIMUM.items()}, "k1": 2.0, **changes})


def _focus(design, start: list[Candidate], n: int, seed: int = 0) -> list[Candidate]:
    return focus_module.focus(design, start, list(SEARCHED), n, objective="tracking", seed=seed,
                              population=25, client=Serial(), progress=lambda n: None)


def test_focus_finds_the_known_optimum_from_the_best_start(design, synthetic):
    """From about 0.7× the optimum, 16 generations come within 2 % of its RMSE; the start is
    the best screened candidate, not the first or an unscreened one."""
    far = _start(k1=0.5)
    infeasible = _candidate({**OPTIMUM, "k1": 4.0})
    found = _focus(design, [far, infeasible, _start()], 400)
    assert len(found) == 400
    for g in SEARCHED:  # the first generation is drawn around the start (σ 0.4 in log)
        mean = sum(math.log(c.gains[g]) for c in found[:25]) / 25
        assert abs(mean - math.log(_start().gains[g])) < 0.3
    best = min((c for c in found if c.screened), key=lambda c: c.rmse)
    assert best.rmse <= 0.03 * 1.02
    assert all(best.gains[g] == pytest.approx(OPTIMUM[g], rel=0.2) for g in SEARCHED)


def test_focus_stays_in_the_box_and_is_deterministic_for_a_seed(design, synthetic):
    first = _focus(design, [_start()], 60, seed=3)
    assert [c.gains for c in first] == [c.gains for c in _focus(design, [_start()], 60, seed=3)]
    assert [c.gains for c in first] != [c.gains for c in _focus(design, [_start()], 60, seed=4)]
    for c in first:
        for g in SEARCHED:
            low, high = design.tuning.box(g)
            assert low * (1 - 1e-12) <= c.gains[g] <= high * (1 + 1e-12)


def test_focus_ranks_the_constraint_above_the_objective(design, synthetic):
    """The optimum moved beyond the certificate's ceiling (k1 = 5): the focus stays
    certified and ends just below the ceiling."""
    synthetic["optimum"] = {**OPTIMUM, "k1": 5.0}
    found = _focus(design, [_candidate({**OPTIMUM, "k1": 2.0}, synthetic["optimum"])], 400)
    best = min((c for c in found if c.screened), key=lambda c: c.rmse)
    assert 3.2 < best.gains["k1"] < K1_CEILING


def test_nothing_screened_leaves_the_budget_to_the_exploration(design, synthetic):
    """No screened candidate to start from: focus flies nothing, and `optimise` still
    spends its whole budget (with the exploration)."""
    assert _focus(design, [_candidate({**OPTIMUM, "k1": 9.0})], 50) == []
    boxed = design.replace(controller={"k1": 4.0}, tuning={"k1": [3.6, 10.0]})  # all beyond
    result = optimise_module.optimise(boxed, budget=optimise_module.explored(200) + 30, seed=1)
    assert len(result.candidates) == optimise_module.explored(200) + 30
    assert not any(c.screened for c in result.candidates)


def test_the_exploration_takes_its_share_of_the_budget():
    """30 % of the budget, at least the start-up trials and one batch, at most all of it."""
    assert optimise_module.explored(500) == 150
    assert optimise_module.explored(200) == 125
    assert optimise_module.explored(60) == 60
    assert optimise_module.explored(1000) == 300
