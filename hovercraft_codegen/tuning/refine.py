"""The hand-written search (`tune --strategy refine`): a screened Latin hypercube, then
two rounds of log-normal refinement around the eligible candidates of smallest certified
bound. Kept beside Optuna's samplers (:mod:`.optimise`) for comparison."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..design import Design
from .executor import Executor
from .search import (
    Candidate,
    TuneResult,
    current_gains,
    evaluate_all,
    screened,
    start_search,
)

__all__ = ["search"]


def _perturb(design: Design, best: list[Candidate], free: list[str], n: int, seed: int,
             spread: float) -> list[dict[str, float]]:
    """Log-normal steps around the best candidates, clipped to the box."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        parent = best[k % len(best)].gains
        point = {}
        for name in free:
            low, high = design.tuning.box(name)
            point[name] = float(np.clip(parent[name] * math.exp(spread * rng.standard_normal()),
                                        low, high))
        out.append({**parent, **point})
    return out


def _rank(c: Candidate) -> tuple[float, float]:
    return (c.bound, c.rmse)



def search(design: Design, *, budget: int = 200, fix: tuple[str, ...] = (), seed: int = 0,
           client: Executor | None = None, progress: Callable[[int], object] = lambda n: None) -> TuneResult:
    """The hand-written search (``tune --strategy refine``), deterministic for a seed.

    Parameters
    ----------
    design : Design
        The design whose ``[tuning]`` box is searched.
    budget : int
        Candidates flown, at least 4.
    fix : tuple of str
        Gains held at the design's values.
    seed : int
        Seed of the sampling.
    client : Executor, optional
        Where the candidates fly; by default in this process.
    progress : callable
        Called with the number of candidates each time a chunk has flown.

    Returns
    -------
    TuneResult
        Every candidate flown, in order.

    Raises
    ------
    DesignError
        For a budget, gain name or seed out of range.
    """
    free, client = start_search(budget=budget, fix=fix, seed=seed, client=client)
    if not free:
        candidates = evaluate_all(design, [current_gains(design)], client, progress)
    else:
        candidates = evaluate_all(design, screened(design, free, budget // 2, seed), client,
                                   progress)
    for round_, spread in enumerate((0.3, 0.1)):
        n = (budget - budget // 2) // 2 if round_ == 0 else budget - len(candidates)
        if not free or n <= 0:
            break
        best = sorted((c for c in candidates if c.eligible), key=_rank)[:5]
        points = (_perturb(design, best, free, n, seed + 1 + round_, spread) if best else
                  screened(design, free, n, seed + 1 + round_))  # nothing yet: explore anew
        candidates += evaluate_all(design, points, client, progress)
    return TuneResult(candidates, free, client.executor, client.note)
