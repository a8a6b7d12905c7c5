"""The winner of a search: the screened candidates, best first by the design's objective,
are given the compiled-loop certificate (`verification.sampled`: locally stable at the
design's rate, steady commands within [limits], delay margin and lowest stable rate
against the [tuning] floors), and the first that meets it is re-checked over the design's
full duration (`verify` passes; every tuning scenario's flight of [simulation] duration
passes its verdict). The first to pass everything wins; those ranked above it are listed
with why they were passed over. The certificate costs about 0.5 s a candidate, 30 flights'
worth, so it is given in ranking order only, to at most [tuning] checks candidates.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from collections.abc import Sequence
from dataclasses import dataclass

from ..analysis.discretise import discretise
from ..design import OBJECTIVES, Design, check_argument, one_of
from ..emit.codegen import render
from ..verification.report import verify
from ..verification.sampled import certify_sampled
from ..verification.sampled_report import limits_entry
from .front import ranked
from .search import Candidate, SampledCheck, candidate_design, fly_candidates

__all__ = ["Selection", "select", "sampled_check", "recheck", "CONSTRAINTS", "ruled_out"]

CONSTRAINTS: dict[str, str] = {
    "theorem3": "Theorem 3 feasible",
    "observer": "sampled observer stable",
    "flights": "every tuning flight passes its verdict",
    "sampled": "sampled loop locally stable at the design's rate",
    "limits": "steady nominal commands within [limits]",
    "delay_margin": "delay margin ≥ [tuning] min_delay_margin",
    "rate": "lowest stable rate ≤ [tuning] max_rate_fraction × rate",
    "recheck": "verify and every tuning flight over the design's duration pass",
}


@dataclass(frozen=True)
class Selection:
    candidates: list[Candidate]             # as evaluated, the checked ones with their checks
    winner: Candidate | None
    passed_over: list[tuple[Candidate, str]]  # ranked above the winner, and why not taken


def sampled_check(design: Design, c: Candidate) -> SampledCheck:
    """The candidate's compiled-loop certificate against the design's floors."""
    tuned = candidate_design(design, c.gains)
    cert = certify_sampled(tuned)
    t = design.tuning
    delay, rate = cert.delay_margin_samples, cert.min_rate_hz
    return SampledCheck(
        stable=cert.stable, limits_within=limits_entry(tuned, cert)["within"],
        delay_margin=delay, min_rate_hz=rate,
        delay_ok=delay is not None and delay >= t.min_delay_margin,
        rate_ok=rate is not None and rate <= t.max_rate_fraction * design.loop.rate_hz)


def recheck(design: Design, c: Candidate) -> str:
    """"pass", or why the candidate fails over the design's full duration: a tuning
    scenario's flight (as `simulate` flies it), or a check of `verify`, or `generate`."""
    tuned = candidate_design(design, c.gains)
    flights = fly_candidates(design, [tuned], [discretise(tuned)],
                             duration=design.simulation.duration,
                             steady_from=design.simulation.steady_from,
                             seeds=[design.simulation.seed])[0]
    failed = [name for name, f in flights.items() if not f.passed]
    if failed:
        return (f"the {design.simulation.duration:g} s flight of {', '.join(failed)} fails "
                "its verdict")
    with contextlib.redirect_stdout(io.StringIO()):
        report = verify(tuned)
    if not report.passed:
        return "verify fails: " + ", ".join(report.failed)
    render(tuned)  # generate accepts it
    return "pass"


def _why(check: SampledCheck) -> str:
    names = [n for n, ok in (("sampled", check.stable), ("limits", check.limits_within),
                             ("delay_margin", check.delay_ok), ("rate", check.rate_ok)) if not ok]
    return "fails " + ", ".join(f"{n} ({CONSTRAINTS[n]})" for n in names)


def select(design: Design, candidates: Sequence[Candidate], *,
           objective: str | None = None) -> Selection:
    """The winner by the objective, re-checked over the full duration.

    The rule is the module's docstring's.

    Parameters
    ----------
    design : Design
        The design the candidates were searched for.
    candidates : sequence of Candidate
        The candidates of a search (``optimise`` or ``search``).
    objective : {"tracking", "bound", "balanced"}, optional
        What the winner is chosen for; by default ``[tuning] objective``.

    Returns
    -------
    Selection
        The candidates with their checks, the winner (None when none passes) and those
        passed over, with why.

    Raises
    ------
    DesignError
        For an unknown objective.
    """
    if objective is not None:
        check_argument("objective", objective, one_of(*OBJECTIVES))
    out, passed_over = list(candidates), []
    index = {id(c): i for i, c in enumerate(out)}
    for c in ranked(candidates, objective or design.tuning.objective)[:design.tuning.checks]:
        check = sampled_check(design, c)
        if check.holds:
            check = dataclasses.replace(check, recheck=recheck(design, c))
        checked = dataclasses.replace(c, sampled=check)
        out[index[id(c)]] = checked
        if check.recheck == "pass":
            return Selection(out, checked, passed_over)
        passed_over.append((checked, _why(check) if not check.holds else check.recheck))
    return Selection(out, None, passed_over)


def ruled_out(selection: Selection) -> dict[str, int]:
    """How many candidates each constraint rules out (a candidate can fail several; the
    sampled ones and the re-check count among those checked only)."""
    counts = dict.fromkeys(CONSTRAINTS, 0)
    for c in selection.candidates:
        s = c.sampled
        fails = {"theorem3": not c.feasible, "observer": not c.stable,
                 "flights": c.feasible and c.stable and not c.flies,
                 "sampled": s is not None and not s.stable,
                 "limits": s is not None and not s.limits_within,
                 "delay_margin": s is not None and not s.delay_ok,
                 "rate": s is not None and not s.rate_ok,
                 "recheck": s is not None and s.recheck not in (None, "pass")}
        for name, failed in fails.items():
            counts[name] += failed
    return counts
