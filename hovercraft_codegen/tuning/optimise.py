"""The gain search of `tune`, in two stages on the same budget.

Exploration: a constrained multi-objective search on Optuna's ask-and-tell interface. A
batch of trials is asked, flown together in one C loop (`search.evaluate`, chunks on Dask
when a client is given), and told two objectives (worst-scenario steady RMSE ‖z1‖ and
log10 of the certified bound; the steady peaks |T| and |τ|, the other two objectives, are
reported, not searched: told them too, the sampler spread its trials over four dimensions
and tracked worse) and its three cheap constraints (Theorem 3 feasible, sampled observer
stable, every flight passes, the tuning scenarios' and the other scenarios' guards; each a
number ≤ 0 when it holds, larger the worse it fails). The design's own gains are the first
trial, screened Latin-hypercube points (Theorem 3's vectorised screen) the rest of the
start-up. It flies `explored(budget)` candidates: EXPLORE_FRACTION of the budget.

Focus: CMA-ES on the winner's objective from the exploration's best (`tuning.focus`), the
rest of the budget. When the exploration screened nothing, it goes on instead.

Deterministic for a seed: the samplers are seeded, the batches are told in order, and a
batch's results do not depend on where it was evaluated. The earlier hand-written search
(`refine`) stays for comparison; `benchmarks/bench_tune.py` sets them side by side.
"""

from __future__ import annotations

import math
import warnings

from ..design import OBJECTIVES, Design, check_argument, one_of
from . import STRATEGIES
from .executor import Executor
from .focus import focus
from .refine import search
from .search import (
    Candidate,
    TuneResult,
    current_gains,
    evaluate_all,
    screened,
    start_search,
    violations,
)

__all__ = ["optimise", "explored", "STRATEGIES", "BATCH", "objectives", "violations"]

BATCH = 25     # trials asked, flown and told together (NSGA-II: its population)
STARTUP = 100  # the first trials: the design's gains and screened points
EXPLORE_FRACTION = 0.3  # of the budget explored before the focus stage
WORST = 1e6    # an objective's value for a candidate without it (not flown, no bound)


def objectives(c: Candidate) -> list[float]:
    """Worst-scenario RMSE ‖z1‖, certified bound, steady peak |T|, |τ| (all minimised)."""
    values = [c.rmse, c.bound if c.bound is not None else math.inf, *c.peaks]
    return [v if math.isfinite(v) else WORST for v in values]


def searched(c: Candidate) -> list[float]:
    """What the sampler minimises: RMSE ‖z1‖ and log10 of the bound, the plane of the front
    and of its hypervolume."""
    rmse, bound = objectives(c)[:2]
    return [rmse, math.log10(bound)]


def _sampler(strategy: str, seed: int):
    import optuna

    if strategy == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=STARTUP)
    with warnings.catch_warnings():  # SBX is "experimental" since Optuna 3.0: not the user's
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        crossover = optuna.samplers.nsgaii.SBXCrossover()
    return optuna.samplers.NSGAIISampler(population_size=BATCH, seed=seed, crossover=crossover)


def _study(design: Design, strategy: str, free: list[str], seed: int):
    """A study whose first trials are the design's gains and screened points."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(directions=["minimize"] * 2,
                                sampler=_sampler(strategy, seed))
    first = current_gains(design)
    with warnings.catch_warnings():  # the design's own gains may lie outside the box
        warnings.simplefilter("ignore")
        study.enqueue_trial({g: first[g] for g in free}, skip_if_exists=False)
    for point in screened(design, free, STARTUP - 1, seed):
        study.enqueue_trial({g: point[g] for g in free})
    return study


def _ask(design: Design, study, free: list[str], n: int) -> tuple[list, list[dict[str, float]]]:
    base = current_gains(design)
    trials = [study.ask() for _ in range(n)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        points = [{**base, **{g: t.suggest_float(g, *design.tuning.box(g), log=True)
                              for g in free}} for t in trials]
    return trials, points


def _explore(design: Design, study, free: list[str], candidates: list[Candidate], until: int,
             client: Executor, progress) -> list[Candidate]:
    """The study's trials asked, flown and told a batch at a time, up to `until` candidates."""
    while len(candidates) < until:
        trials, points = _ask(design, study, free, min(BATCH, until - len(candidates)))
        batch = evaluate_all(design, points, client, progress)
        for trial, c in zip(trials, batch):
            for name, value in zip(("theorem3", "observer", "flights"), violations(c)):
                trial.set_constraint(name, value)
            study.tell(trial, searched(c))
        candidates = candidates + batch
    return candidates


def explored(budget: int) -> int:
    """How many of the budget's candidates the exploration flies before the focus stage:
    EXPLORE_FRACTION of it, at least the start-up trials and a batch."""
    return min(budget, max(STARTUP + BATCH, round(EXPLORE_FRACTION * budget)))


def optimise(design: Design, *, budget: int | None = None, fix: tuple[str, ...] = (),
             seed: int = 0, strategy: str = "tpe", objective: str | None = None,
             client: Executor | None = None, progress=lambda n: None) -> TuneResult:
    """The candidates of ``tune``'s search: exploration, then the focus stage.

    The exploration is a constrained multi-objective search; the focus stage, CMA-ES on
    the winner's objective (``tuning.focus``).

    Parameters
    ----------
    design : Design
        The design whose ``[tuning]`` box is searched.
    budget : int, optional
        Candidates flown; by default ``[tuning] budget``.
    fix : tuple of str
        Gains held at the design's values.
    seed : int
        Seed of the samplers; the search is deterministic for a seed.
    strategy : {"tpe", "nsga2", "refine"}
        The exploration: Optuna's TPE or NSGA-II sampler (then the focus stage), or the
        hand-written search alone.
    objective : {"tracking", "bound", "balanced"}, optional
        What the focus stage improves; by default ``[tuning] objective``.
    client : Executor, optional
        Where the candidates fly; by default in this process.
    progress : callable
        Called with the number of candidates each time a chunk has flown.

    Returns
    -------
    TuneResult
        Every candidate flown, in order, and where they ran.

    Raises
    ------
    DesignError
        For a budget, gain name, seed, strategy or objective out of range.
    """
    budget = design.tuning.budget if budget is None else budget
    check_argument("strategy", strategy, one_of(*STRATEGIES))
    objective = design.tuning.objective if objective is None else objective
    check_argument("objective", objective, one_of(*OBJECTIVES))
    if strategy == "refine":
        return search(design, budget=budget, fix=fix, seed=seed, client=client, progress=progress)
    free, client = start_search(budget=budget, fix=fix, seed=seed, client=client)
    if not free:
        return TuneResult(evaluate_all(design, [current_gains(design)], client, progress), free,
                          client.executor, client.note)
    study = _study(design, strategy, free, seed)
    candidates = _explore(design, study, free, [], explored(budget), client, progress)
    candidates += focus(design, candidates, free, budget - len(candidates), objective=objective,
                        seed=seed, population=BATCH, client=client, progress=progress)
    # nothing screened to focus from: the exploration goes on
    candidates = _explore(design, study, free, candidates, budget, client, progress)
    return TuneResult(candidates, free, client.executor, client.note)
