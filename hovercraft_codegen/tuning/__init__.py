"""Certified gain search."""

MIN_BUDGET = 4  # candidates: two screened, then at least one per refinement round
