"""The focus stage of `tune`'s search: CMA-ES (the `cmaes` library, which Optuna's own
CMA-ES sampler runs on) in the logarithms of the free gains, on the objective the winner
is chosen by, started at the exploration's best screened candidate for it.

The exploration (multi-objective TPE) maps the front; the certified designs that track
best lie in a narrow ridge of the box (a larger k1 and σ_v with a smaller ζ_v), which a
sampler spreading its trials over the whole front reaches slowly. CMA-ES follows it. Its
constraints are a ranking: in each generation the screened candidates come first, by the
objective's ranking (`front.RANKINGS`, scaled over the exploration's front), then the
others by how far they violate the constraints; CMA-ES uses only that order. The search
box bounds every step. Deterministic for a seed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..design import Design
from .executor import Executor
from .front import RANKINGS, pareto_front
from .search import Candidate, current_gains, evaluate_all, violations

__all__ = ["focus", "SIGMA"]

SIGMA = 0.4  # the first step in log-gain (a factor of about 1.5)


def _order(explored: Sequence[Candidate], objective: str) -> Callable[[Candidate], tuple]:
    """Sort key of a generation: screened first by the objective, then by violation."""
    rank = RANKINGS[objective](pareto_front(explored))
    return lambda c: ((0, *rank(c)) if c.screened else
                      (1, sum(max(0.0, v) for v in violations(c)), 0.0))


def focus(design: Design, explored: Sequence[Candidate], free: list[str], n: int, *,
          objective: str, seed: int, population: int, client: Executor,
          progress) -> list[Candidate]:
    """`n` more candidates by CMA-ES from the explored candidates' best screened one by
    `objective` ([] when none is screened: nothing to start from)."""
    import cmaes

    screened = [c for c in explored if c.screened]
    if not screened or n <= 0:
        return []
    order = _order(explored, objective)
    start = min(screened, key=order)
    bounds = np.log([design.tuning.box(g) for g in free])
    mean = np.clip(np.log([start.gains[g] for g in free]), bounds[:, 0], bounds[:, 1])
    optimizer = cmaes.CMA(mean=mean, sigma=SIGMA, bounds=bounds, seed=seed,
                          population_size=population)
    base, found = current_gains(design), []
    while len(found) < n:
        size = min(population, n - len(found))
        steps = [optimizer.ask() for _ in range(population)]
        points = [{**base, **dict(zip(free, map(float, np.exp(x))))} for x in steps[:size]]
        batch = evaluate_all(design, points, client, progress)
        found += batch
        if size == population:  # a whole generation: told each candidate's rank in it
            ranks = sorted(range(size), key=lambda i: order(batch[i]))
            optimizer.tell([(steps[i], float(r)) for r, i in enumerate(ranks)])
    return found
