"""The verification report of a design: its conditions, and the paper's claims checked."""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, fields
from functools import cache
from pathlib import Path

from ..analysis.conditions import Certificate, Conditions, certify
from ..analysis.lyapunov import LyapunovMatrix
from ..analysis.trajectory import reference_trajectory
from ..analysis.ultimate import radius_interval
from ..design import Design, parse_design
from ..errors import gathered_warnings
from ..simulation.controller import generated_for
from ..symbolic import paper
from ..symbolic.backstepping import lyapunov_analysis
from ..symbolic.certificate import NORMS
from . import proof
from .claims import paper_findings
from .demand import Demand, reference_demand
from .link import with_loss_line
from .proof.result import Progress, proof_check_value, render_proof
from .sampled import certify_sampled, prepare_sampled
from .sampled_report import limits_entry, render_sampled, sampled_entry
from .scenario_flights import ScenarioFlight, fly_scenarios, scenario_names

__all__ = ["Check", "VerificationReport", "Certificate", "certify", "verify", "render_table",
           "release_record", "FLYING_CHECKS"]

AGREEMENT = 1e-9  # closed-form Q vs the numeric solution, relative
THEOREM3_ASSUMES = "the continuous-time loop: no sampling, no saturation"


@dataclass(frozen=True)
class Check:
    """One condition of the design: its name, the value found, whether it holds, and what
    it means."""

    name: str
    value: str
    passed: bool
    meaning: str


@dataclass(frozen=True)
class VerificationReport:
    """What `verify` finds: the design's checks, the paper's claims (`findings`) and each
    section's numbers (JSON-ready dicts). `as_json()` is `verify --json`'s document, whose
    keys `report["passed"]` also reads."""

    design: dict
    observer: dict
    lyapunov_identity: bool
    lyapunov: dict
    conditions: dict
    sampled: dict
    limits: dict
    flights: dict
    reference: dict
    checks: tuple[Check, ...]
    findings: list[dict]
    warnings: list[str]
    passed: bool

    def as_json(self) -> dict:
        """The report under its documented JSON keys, in their order."""
        return {f.name: [asdict(c) for c in self.checks] if f.name == "checks" else
                getattr(self, f.name) for f in fields(self)}

    def __getitem__(self, key: str):
        """The value of a documented JSON key (`report["passed"]`)."""
        return self.as_json()[key]

    @property
    def failed(self) -> list[str]:
        """The names of the checks that fail."""
        return [c.name for c in self.checks if not c.passed]


def _observer_entry(name: str, q: LyapunovMatrix, zeta: float) -> dict:
    radius = list(radius_interval(name, 2, zeta)) if q.hurwitz else None
    return {"zeta": zeta, "hurwitz": q.hurwitz, "ultimate_radius": radius,
            "spectral_abscissa": float(q.eigenvalues_C.real.max()),
            "lambda_max_Q": q.lambda_max, "lambda_min_Q": q.lambda_min,
            "Q_closed_form_vs_control": q.mismatch, "Q": q.closed_form.tolist()}


def _theorem1_entry() -> dict:
    """Observers (3)-(4) at the paper's a = b (Remark 1): the exact ultimate radius, in f̄/σ."""
    gain = float(paper.REMARK_1_GAIN)
    return {name: {key: gain, "ultimate_radius": list(radius_interval(name, 1, gain))}
            for name, key in (("v", "a"), ("omega", "b"))}


def _checks(cert: Certificate, identity: bool, eps_given: bool) -> list[Check]:
    c = cert.conditions
    theta_ok = all(t > 0 for t in c.theta)
    checks = [
        Check("observer.v.hurwitz", f"max Re eig(C_v) = {cert.q_v.eigenvalues_C.real.max():.4g}",
              cert.q_v.hurwitz, "the linear-velocity observer error converges (ḟ_v = 0)"),
        Check("observer.omega.hurwitz",
              f"max Re eig(C_ω) = {cert.q_w.eigenvalues_C.real.max():.4g}", cert.q_w.hurwitz,
              "the yaw-rate observer error converges (ḟ_ω = 0)"),
        Check("observer.v.Q", f"λmax {cert.q_v.lambda_max:.4g}, mismatch {cert.q_v.mismatch:.1e}",
              cert.q_v.mismatch <= AGREEMENT, "closed-form Q_v(ζ_v) agrees with the numeric solution"),
        Check("observer.omega.Q",
              f"λmax {cert.q_w.lambda_max:.4g}, mismatch {cert.q_w.mismatch:.1e}",
              cert.q_w.mismatch <= AGREEMENT, "closed-form Q_ω(ζ_ω) agrees with the numeric solution"),
        Check("lyapunov_identity", "zero residual" if identity else "nonzero residual", identity,
              "V̇3 = -W3 + z1ᵀRδ + Ω1 + Ω2 along the closed loop"),
        Check("conditions.feasible",
              f"ε ∈ ({c.eps_interval[0]:.4g}, {c.eps_interval[1]:.4g})" if c.feasible else
              f"best min ϑ_i = {c.best_min_theta:.4g} at ε = {c.best_eps:.4g}", c.feasible,
              "some ε > 0 makes every re-derived ϑ_i > 0 (Theorem 3 applies)"),
    ]
    if eps_given:
        checks.append(Check("conditions.theta_at_eps", f"min ϑ_i = {min(c.theta):.4g} at ε = "
                            f"{c.eps:.4g}", theta_ok, "every ϑ_i > 0 at the given ε"))
    return checks


def _reference_checks(design: Design, demand: Demand) -> list[Check]:
    """Whether the actuator limits deliver what the reference demands of the nominal loop."""
    limits = design.limits
    thrust_ok, torque_ok = demand.within(limits.thrust_min, limits.thrust_max, limits.torque_max)
    low, high = demand.thrust_range
    span = f"t in [{demand.span[0]:g}, {demand.span[1]:g}] s"
    lost = "" if demand.lost_at is None else f"; the loop is lost at {demand.lost_at:g} s"
    return [
        Check("reference.thrust", f"T in [{low:.4g}, {high:.4g}] N (worst at {demand.thrust_at:g} s){lost}",
              thrust_ok, f"the nominal loop along the {design.reference.kind} reference, {span}, "
              f"needs no thrust outside [{limits.thrust_min:g}, {limits.thrust_max:g}] N"),
        Check("reference.torque", f"|τ| ≤ {demand.peak_torque:.4g} N m (at {demand.torque_at:g} s){lost}",
              torque_ok, f"the nominal loop along the {design.reference.kind} reference, {span}, "
              f"needs no torque beyond {limits.torque_max:g} N m"),
    ]


def _conditions_entry(c: Conditions) -> dict:
    entry = asdict(c)
    entry["theta"] = list(c.theta)
    entry["theta_names"] = [f"theta{i} ({n})" for i, n in enumerate(NORMS, 1)]
    entry["eps_interval"] = None if c.eps_interval is None else list(c.eps_interval)
    entry["v4_weights"] = list(c.v4_weights)
    return entry


@cache
def _paper_findings() -> tuple[dict, ...]:
    """The paper's claims checked: the same for every design, so computed once."""
    experiment = parse_design(paper.EXPERIMENT, "paper section 6")
    zetas = {"v": experiment.observer.zeta_v, "omega": experiment.observer.zeta_omega}
    return tuple(f.as_dict() for f in paper_findings(zetas, certify(experiment).conditions))


def _flight_checks(flown: list[ScenarioFlight]) -> list[Check]:
    """One check per scenario flown: its `simulate` verdict."""
    return [Check(f"flights.{f.scenario}", f"{f.verdict}: RMSE ‖z1‖ {f.rmse_z1:.4g} m, "
                  f"saturated {100 * f.steady_saturated_fraction:.2f} %"
                  + "".join(f"; {r}" for r in f.reasons), f.passed,
                  f"the {f.scenario} scenario, flown for {f.duration_s:g} s as `simulate` "
                  "flies it, passes its verdict") for f in flown]


def _proof_check(sampled: dict) -> list[Check]:
    """With a proof: one check, passed only when every claim is proved (a claim not proved
    fails it, exit 1; it never says the loop is unstable)."""
    if "proof" not in sampled:
        return []
    return [Check("sampled.proof", proof_check_value(sampled["proof"]), sampled["proof"]["proved"],
                  "the steady nominal flight's claims proved in ball arithmetic (`--prove`)")]


def verify(design: Design, eps: float | None = None, *, flights: str = "all",
           generated: Path | None = None, flying: Future | None = None, prove: bool = False,
           progress: Progress | None = None) -> VerificationReport:
    """The complete verification report: the paper's claims and the design's checks.

    Parameters
    ----------
    design : Design
        The design to verify.
    eps : float, optional
        Theorem 3's ε; by default the best ε is searched.
    flights : {"all", "nominal", "none"}
        Which scenarios are flown for the design's duration.
    generated : Path, optional
        The design's generated folder, when it was just written.
    flying : Future, optional
        Those flights already started (``scenario_flights.start_flights``).
    prove : bool
        Also prove the steady nominal flight in ball arithmetic (``verification.proof``;
        needs python-flint): the report's ``sampled.proof`` and its check.
    progress : callable, optional
        Told of the proof's progress: ``progress(cells done, total, note)``.

    Returns
    -------
    VerificationReport
        Its ``as_json()`` is ``verify --json``'s document; numerical warnings raised while
        computing it are listed under "warnings" and fail the "numerics" check.

    Raises
    ------
    DesignError
        For an `eps` or `flights` out of range, or a reference that cannot be built.
    """
    scenario_names(design, flights)  # an unknown choice is refused before any work
    if prove:
        proof.require()
    with gathered_warnings() as found, ThreadPoolExecutor(2) as beside:
        reference_trajectory(design)  # first: a reference that cannot be built is bad input
        prepare_sampled(design)  # the compiler runs while the derivation's checks do
        # the scenarios fly in C beside the checks (the loops release the GIL); the design's
        # controller is generated here first, when it must be
        if flying is None:
            folder = generated_for(design, generated) if scenario_names(design, flights) else None
            flying = beside.submit(fly_scenarios, design, flights, folder)
        flights_flown = flying
        # the sampled certificate (compiled loops, threads of its own) beside the checks
        certifying = beside.submit(certify_sampled, design, loss=True)
        cert = certify(design, eps)
        lyap = lyapunov_analysis()
        findings = [dict(f) for f in _paper_findings()]
        demand = reference_demand(design)
        flying = certifying.result()
        sampled, limits = sampled_entry(flying), limits_entry(design, flying)
        flown = flights_flown.result()
        sampled["loss_margin_samples"] = flying.loss_margin_samples
        if prove:
            sampled["proof"] = proof.prove(design, progress=progress).as_dict()
    checks = [*_checks(cert, lyap.identity, eps is not None), *_reference_checks(design, demand),
              *_sampled_checks(sampled, limits), *_proof_check(sampled), *_flight_checks(flown),
              Check("numerics", "no warnings" if not found else f"{len(found)} warning(s)",
                    not found, "every number above computed without overflow or NaN")]
    return VerificationReport(
        design={"source": design.source, "digest": design.digest},
        observer={"v": _observer_entry("v", cert.q_v, design.observer.zeta_v),
                  "omega": _observer_entry("omega", cert.q_w, design.observer.zeta_omega),
                  "theorem1": _theorem1_entry()},
        lyapunov_identity=lyap.identity,
        lyapunov={"V1_dot_form": lyap.V1_dot_form, "V2_dot_form": lyap.V2_dot_form,
                  "V3_dot_form": lyap.V3_dot_form, "omega1": str(lyap.omega1),
                  "omega2": str(lyap.omega2)},
        conditions=_conditions_entry(cert.conditions) | {"assumes": THEOREM3_ASSUMES},
        sampled=sampled, limits=limits, flights={f.scenario: f.as_dict() for f in flown},
        reference={"kind": design.reference.kind, **asdict(demand)},
        checks=tuple(checks), findings=findings, warnings=found,
        passed=all(c.passed for c in checks))


def _sampled_checks(sampled: dict, limits: dict) -> list[Check]:
    """The loop that flies: locally stable along its steady nominal flight, and its commands
    within [limits] there."""
    lost = sampled["exponent_per_s"] is None  # no steady flight to measure: the reason says why
    return [Check("sampled.stable", sampled["reason"] if lost else
                  f"{sampled['kind']}, largest exponent {sampled['exponent_per_s']} /s",
                  sampled["stable"], "the sampled, saturated loop is locally stable along "
                  "its steady nominal flight"),
            Check("limits.within", "no steady flight" if lost else
                  f"peak |T| {limits['peak_thrust']}, |τ| {limits['peak_torque']}",
                  limits["within"], "the steady nominal flight's commands are within [limits]")]


# the checks of whether the design flies: stability, limits and flights (a prefix ends in ".")
FLYING_CHECKS = ("observer.v.hurwitz", "observer.omega.hurwitz", "reference.thrust",
                 "reference.torque", "sampled.stable", "limits.within", "flights.")


def release_record(report: VerificationReport) -> dict:
    """What `generate` records of a verified design: whether every check holds, the failed
    checks, and those among them that say whether it flies (`FLYING_CHECKS`)."""
    failed = report.failed
    flying = [name for name in failed
              if any(name == f or f.endswith(".") and name.startswith(f) for f in FLYING_CHECKS)]
    return {"verified": report.passed, "failed_checks": failed, "failed_flying_checks": flying}


def _table(rows: list[tuple[str, str, str, str]], widths: tuple[int, ...]) -> list[str]:
    return ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows]


def _render_flights(flights: dict) -> list[str]:
    if not flights:
        return []
    return ["", "the scenarios flown for the design's duration (as `simulate` flies them):"] + [
        f"  {name}: {f['verdict'].upper() if f['verdict'] != 'pass' else 'pass'}, RMSE ‖z1‖ "
        f"{f['rmse_z1']:.4g} m over {f['duration_s']:g} s, saturated "
        f"{100 * f['steady_saturated_fraction']:.2f} % of the steady ticks"
        + "".join(f"; {r}" for r in f["reasons"]) for name, f in flights.items()]


def render_table(report: VerificationReport) -> str:
    """A readable summary: design checks, then the paper's claims."""
    c = report.conditions
    lines = [f"design {report.design['source']} (sha256 {report.design['digest'][:12]})", ""]
    rows = [("check", "value", "result", "meaning")]
    rows += [(k.name, k.value, "pass" if k.passed else "FAIL", k.meaning) for k in report.checks]
    lines += _table(rows, (26, 40, 6, 0))
    thetas = ", ".join(f"{t:.4g}" for t in c["theta"])
    lines += ["", f"Theorem 3 at ε = {c['eps']:.4g}: ϑ1..ϑ5 = [{thetas}], ϑ = {c['theta_constant']:.4g}"]
    if c["feasible"]:
        lines += [f"  ultimate bound on ‖z‖: {c['ultimate_bound']:.4g} at this ε "
                  f"(best over ε: {c['best_ultimate_bound']:.4g}; the printed (ϑ/ϑ_min)^½ "
                  f"would claim {c['paper_bound']:.4g})"]
    else:
        lines += ["  no certificate: Theorem 3 gives no bound for these gains"]
    lines += [f"  Theorem 3's certificate assumes {THEOREM3_ASSUMES}; the loop that flies is "
              "certified below", "",
              *with_loss_line(render_sampled(report.sampled, report.limits), report.sampled),
              *(render_proof(report.sampled["proof"]) if "proof" in report.sampled else []),
              *_render_flights(report.flights)]
    lines += ["", "the paper's claims:"]
    for f in report.findings:
        lines += [f"  [{'holds' if f['holds'] else 'DOES NOT HOLD'}] {f['claim']}",
                  f"      {f['detail']}"]
    lines += [f"  numerical warning: {w}" for w in report.warnings]
    verdict = "every condition of the design holds" if report.passed else "a condition FAILS"
    return "\n".join(lines + ["", verdict])
