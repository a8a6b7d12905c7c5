"""The candidates' objectives side by side: the Pareto front of worst-scenario RMSE ‖z1‖
against the certified bound, its hypervolume, its knee, and each objective's ranking.

Hypervolume is measured in the plane (RMSE ‖z1‖ in m, log10 of the certified bound), up to
the reference point HV_REFERENCE: a fixed point, so that two searches (or two budgets)
compare by one number; a candidate beyond it adds nothing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from .search import Candidate

__all__ = ["pareto_front", "hypervolume", "hypervolume_history", "knee", "ranked", "HV_REFERENCE"]

HV_REFERENCE = (0.2, 2.0)  # RMSE ‖z1‖ 0.2 m (4× the paper's gains), bound 10²


def _point(c: Candidate) -> tuple[float, float]:
    return c.rmse, math.log10(c.bound)


def pareto_front(candidates: Sequence[Candidate],
                 admit: Callable[[Candidate], bool] = lambda c: c.screened) -> list[Candidate]:
    """The admitted candidates not dominated in (worst RMSE ‖z1‖, certified bound), by
    increasing bound; of equal points, the first evaluated."""
    front, best = [], math.inf
    for c in sorted((c for c in candidates if admit(c)), key=lambda c: (c.bound, c.rmse)):
        if c.rmse < best:
            front.append(c)
            best = c.rmse
    return front


def hypervolume(front: Sequence[Candidate]) -> float:
    """The area dominated by the front up to HV_REFERENCE (m × decades of the bound)."""
    area, ceiling = 0.0, HV_REFERENCE[0]
    rmse_ref, bound_ref = HV_REFERENCE
    for c in front:  # by increasing bound, decreasing RMSE
        rmse, bound = _point(c)
        if bound < bound_ref and rmse < ceiling:
            area += (ceiling - rmse) * (bound_ref - bound)
            ceiling = rmse
    return area


def hypervolume_history(candidates: Sequence[Candidate], step: int) -> list[tuple[int, float]]:
    """(evaluations, hypervolume of the front so far) every `step` evaluations and at the end."""
    ends = sorted({*range(step, len(candidates), step), len(candidates)})
    return [(n, hypervolume(pareto_front(candidates[:n]))) for n in ends]


def knee(front: Sequence[Candidate]) -> Candidate:
    """The front's point nearest the ideal point, each objective (RMSE, log10 bound) scaled
    to [0, 1] over the front."""
    return min(front, key=_balance(front))


def _balance(front: Sequence[Candidate]) -> Callable[[Candidate], float]:
    """The distance to the front's ideal point, objectives scaled over the front."""
    points = [_point(c) for c in front]
    low = [min(p[i] for p in points) for i in (0, 1)]
    span = [max(p[i] for p in points) - low[i] or 1.0 for i in (0, 1)]
    return lambda c: math.hypot(*((v - low[i]) / span[i] for i, v in enumerate(_point(c))))


RANKINGS: dict[str, Callable[[Sequence[Candidate]], Callable[[Candidate], tuple]]] = {
    "tracking": lambda front: lambda c: (c.rmse, c.bound),
    "bound": lambda front: lambda c: (c.bound, c.rmse),
    "balanced": lambda front: (lambda scale: lambda c: (scale(c), c.rmse))(_balance(front)),
}


def ranked(candidates: Sequence[Candidate], objective: str) -> list[Candidate]:
    """The screened candidates, best first by the objective: tracking (worst-scenario RMSE),
    bound (certified bound, today's rule) or balanced (distance to the ideal point, scaled
    over the front: the knee first)."""
    screened = [c for c in candidates if c.screened]
    if not screened:
        return []
    return sorted(screened, key=RANKINGS[objective](pareto_front(screened)))
