"""Certified gain search."""

MIN_BUDGET = 4  # candidates: two screened, then at least one per refinement round
STRATEGIES = ("tpe", "nsga2", "refine")  # the samplers of `tune --strategy`
