"""Certified gain tuning, the candidates and their flights (the searches: :mod:`.optimise`,
:mod:`.refine`): k1, k2, k3, σ_v, σ_ω, ζ_v, ζ_ω for gains that carry Theorem 3's
certificate (the re-derived conditions), have a stable sampled observer, and whose
closed-loop flights pass the simulation verdict (`simulation.verdict`).

Candidates are flown many at once: the CasADi step kernel with the gains as inputs, mapped
over the candidates, in the simulation loop of :mod:`sim`. Evaluation runs in chunks,
on a Dask cluster when the `distributed` extra is installed, else serially.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from functools import cache

import casadi as ca
import numpy as np
from scipy.stats import qmc

from ..analysis.conditions import certify, feasible_eps
from ..analysis.discretise import DiscreteObserver, discretise
from ..analysis.lyapunov import lambda_max_closed_form
from ..analysis.trajectory import reference_trajectory
from ..analysis.values import certificate_values
from ..design import (
    BUDGET,
    SEED,
    TUNED_GAINS,
    Design,
    DesignError,
    Scenario,
    Tuning,
    check_argument,
    shown,
)
from ..emit.casadi_output import emit_casadi
from ..emit.kernels import init_function, tuning_parameters, tuning_step
from ..layout import COMMAND, ESTIMATE, LAYOUT, OBSERVER, Variant
from ..simulation.c_loop import LoopController
from ..simulation.c_loop import template as flight_template
from ..simulation.sim import SimulationResult, run
from ..simulation.summary import FlightSummary
from ..simulation.tracking import error_gains
from .executor import Executor, Serial, chunks

__all__ = ["SEARCHED", "BOUNDS", "Candidate", "violations", "evaluate", "CandidateBatch",
           "candidate_design", "TuneResult", "check_search", "fly_candidates", "screened",
           "evaluate_all", "check_tuning", "start_search"]

SEARCHED = TUNED_GAINS
BOUNDS = {name: Tuning().box(name) for name in SEARCHED}  # the default searched box
SECTION = {"k1": "controller", "k2": "controller", "k3": "controller", "sigma_v": "observer",
           "sigma_omega": "observer", "zeta_v": "observer", "zeta_omega": "observer"}
SIM_DURATION = 40.0  # s per scenario in the loop


def candidate_design(design: Design, gains: dict[str, float]) -> Design:
    """The design with some of SEARCHED replaced."""
    sections: dict[str, dict[str, float]] = {}
    for name, value in gains.items():
        sections.setdefault(SECTION[name], {})[name] = float(value)
    return design.replace(**sections)


def current_gains(design: Design) -> dict[str, float]:
    return {n: float(getattr(getattr(design, SECTION[n]), n)) for n in SEARCHED}


@dataclass(frozen=True)
class SampledCheck:
    """The compiled-loop certificate of a candidate (`verification.sampled`) against the
    design's [tuning] floors, and its full-duration re-check (None until it is made)."""

    stable: bool                 # locally stable at the design's rate
    limits_within: bool          # the steady nominal commands within [limits]
    delay_margin: int | None     # samples
    min_rate_hz: float | None
    delay_ok: bool
    rate_ok: bool
    recheck: str | None = None   # "pass", or why the full-duration re-check fails

    @property
    def holds(self) -> bool:
        return self.stable and self.limits_within and self.delay_ok and self.rate_ok


@dataclass(frozen=True)
class CandidateFlight:
    """A candidate's flight of one tuning scenario (over several seeds: RMSEs averaged, the
    worst of the rest)."""

    rmse_z1: float             # m, steady state
    rmse_vtilde: float         # m/s
    peak_thrust: float         # N, the whole flight
    peak_torque: float         # N m
    steady_peak_thrust: float  # N, steady state
    steady_peak_torque: float  # N m
    steady_saturation: float   # of the steady-state ticks
    verdict: str               # "pass" or "fail"

    @property
    def passed(self) -> bool:
        return self.verdict == "pass"


@dataclass(frozen=True)
class Candidate:
    gains: dict[str, float]
    feasible: bool                 # some ε makes every ϑ_i > 0
    bound: float | None            # smallest certified ultimate bound on ‖z‖ over ε
    lambda_max_qv: float
    lambda_max_qw: float
    spectral_radius: float
    simulated: dict[str, CandidateFlight]  # tuning scenario -> its flight
    min_theta: float = math.nan    # the largest min ϑ_i over ε: > 0 when feasible
    sampled: SampledCheck | None = None  # for the few checked (see `tuning.select`)
    guards: dict[str, str] = field(default_factory=dict)  # other scenario -> its verdict

    @property
    def rmse(self) -> float:
        """Worst steady-state RMSE ‖z1‖ over the tuning scenarios (inf when not flown)."""
        return max((s.rmse_z1 for s in self.simulated.values()), default=math.inf)

    @property
    def peaks(self) -> tuple[float, float]:
        """Steady-state peak |T| and |τ| over the tuning scenarios (inf when not flown)."""
        if not self.simulated:
            return math.inf, math.inf
        return (max(s.steady_peak_thrust for s in self.simulated.values()),
                max(s.steady_peak_torque for s in self.simulated.values()))

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    @property
    def flies(self) -> bool:
        """Every scenario's flight passes the simulation verdict (finite, not diverged,
        steady-state saturation within [simulation] max_saturated_fraction): the tuning
        scenarios', and the design's other scenarios' (`guards`, flown once each), which
        `verify` flies too."""
        return bool(self.simulated) and all(s.passed for s in self.simulated.values()) and \
            all(v == "pass" for v in self.guards.values())

    @property
    def screened(self) -> bool:
        """The cheap constraints, known for every candidate: certified, a stable sampled
        observer, every tuning flight passes."""
        return self.feasible and self.stable and self.flies

    @property
    def eligible(self) -> bool:
        """Screened, and the sampled loop's certificate meets the floors."""
        return self.screened and self.sampled is not None and self.sampled.holds


def violations(c: Candidate) -> list[float]:
    """Theorem 3 (how far min ϑ_i is below 0, squashed to (0, 1)), the observer (spectral
    radius - 1), the flights (how many fail, the tuning scenarios' and the guards'; 0 for a
    candidate not flown, whom the first two rule out): ≤ 0 each when it holds."""
    theta = -c.min_theta / (1 + abs(c.min_theta)) if math.isfinite(c.min_theta) else 1.0
    failed = sum(not f.passed for f in c.simulated.values()) + sum(
        v != "pass" for v in c.guards.values())
    return [theta if not c.feasible else -1.0, c.spectral_radius - 1.0,
            float(failed) if failed else -1.0]


class CandidateBatch:
    """Many candidate gains flown together: `loop`, the C loop with the tuning step (the
    gains as inputs, CasADi's generated C), or `step_rows`, the same step mapped over the
    candidates in CasADi's virtual machine, for the loop in Python."""

    def __init__(self, design: Design, params: np.ndarray):
        self.period = design.loop.period
        # only the first estimate: the law's kernels (a build per design) are the tuning step's
        self._init, self._trajectory = _init(), reference_trajectory(design)
        self._design, self.params = design, np.ascontiguousarray(params, dtype=float)

    @property
    def loop(self) -> LoopController:
        return LoopController(f"tuning-{self._design.digest[:16]}",
                              lambda: tuning_sources(self._design), self.params)

    def reference(self, t):
        out = self._trajectory.evaluate(t)
        return tuple(out[:, 2 * k:2 * k + 2] for k in range(5))

    def init(self, p, psi, omega) -> np.ndarray:
        """The observer rows of the generated C: the estimates, then no missed tick."""
        y = np.column_stack([p, psi, omega])
        state = np.zeros((len(y), OBSERVER.size))
        state[:, :ESTIMATE.size] = np.array(self._init.map(len(y))(y.T)).T
        return state

    def step_rows(self, state, y, r, out, status) -> None:
        """The candidates' step on every tick's measurement (the tuning flies no link faults)."""
        step = _mapped_step(self._design, self.params.shape[0])
        u, applied, nxt = step(y.T, state[:, :ESTIMATE.size].T, r.T, ca.DM(self.params.T))
        u, applied = np.array(u).T, np.array(applied).T
        state[:, :ESTIMATE.size] = np.array(nxt).T
        out[:] = applied
        clipped = u != applied
        status[:] = sum(clipped[:, COMMAND.offset(flag.saturates)] * flag.bit
                        for flag in LAYOUT.saturation_flags)


@cache
def _init() -> ca.Function:
    return init_function()


@cache
def _tuning_step(design: Design) -> ca.Function:
    return tuning_step(design)


@cache
def _mapped_step(design: Design, n: int) -> ca.Function:
    return _tuning_step(design).map(n)


_TUNING_VARIANT = Variant("tuning", "double", "d")


def tuning_sources(design: Design) -> dict[str, str]:
    """The C of the tuning step for the flight loop: CasADi's code of `tuning_step` and
    the controller adapter that calls it."""
    source, header = emit_casadi([_tuning_step(design)], "tuning_kernels", _TUNING_VARIANT)
    saturation = [{"index": COMMAND.offset(flag.saturates), "bit": flag.bit}
                  for flag in LAYOUT.saturation_flags]
    adapter = flight_template("controller_tuning.h.jinja").render(saturation=saturation)
    return {"tuning_kernels.c": source, "tuning_kernels.h": header,
            "flight_controller.h": adapter}


def noisy(scenario: Scenario) -> bool:
    """Whether a flight of the scenario depends on its seed (measurement noise, a random
    disturbance)."""
    return scenario.disturbance == "random" or any(
        (scenario.noise_p, scenario.noise_psi, scenario.noise_omega))


def _seeds(design: Design, scenario: Scenario) -> list[int]:
    first = design.simulation.seed
    return list(range(first, first + design.tuning.noise_seeds)) if noisy(scenario) else [first]


def _flight_entry(summary: FlightSummary, command: np.ndarray, i: int,
                  steady: int) -> CandidateFlight:
    thrust, torque = COMMAND.offset("thrust"), COMMAND.offset("torque")
    return CandidateFlight(
        rmse_z1=float(summary.rmse_runs["z1"][i]), rmse_vtilde=float(summary.rmse_runs["vtilde"][i]),
        peak_thrust=float(np.abs(command[:, i, thrust]).max()),
        peak_torque=float(np.abs(command[:, i, torque]).max()),
        steady_peak_thrust=float(np.abs(command[steady:, i, thrust]).max()),
        steady_peak_torque=float(np.abs(command[steady:, i, torque]).max()),
        steady_saturation=float(summary.steady_saturated_fraction_runs[i]),
        verdict=summary.verdict_runs[i])


def _merged(entries: list[CandidateFlight]) -> CandidateFlight:
    """One scenario's flights over several seeds: RMSEs averaged, the worst of the rest."""
    worst = {f.name: max(getattr(e, f.name) for e in entries) for f in fields(CandidateFlight)
             if f.name != "verdict"}
    mean = {k: float(np.mean([getattr(e, k) for e in entries])) for k in ("rmse_z1", "rmse_vtilde")}
    return CandidateFlight(**(worst | mean), verdict="pass" if all(e.passed for e in entries)
                           else "fail")


def guard_verdicts(design: Design, rows: list[Design],
                   observers: list[DiscreteObserver]) -> list[dict[str, str]]:
    """The verdict of every candidate in each scenario of the design that is not a tuning
    scenario, flown once (the design's seed) for SIM_DURATION, all candidates in one batch:
    `verify` flies every scenario, so a winner must keep them all. A scenario whose link
    loses or corrupts measurements is left to the winner's re-check: the tuning step has no
    coasting path (the generated step's, which `verify` flies)."""
    others = [s.name for s in design.scenarios
              if s.name not in design.tuning.scenarios and not s.link_faults]
    verdicts: list[dict[str, str]] = [{} for _ in rows]
    if not others:
        return verdicts
    fly = _batch(design, rows, observers, SIM_DURATION, SIM_DURATION / 2)
    for name in others:
        res = fly(design.scenario(name), design.simulation.seed)
        for out, verdict in zip(verdicts, res.summary.verdict_runs):
            out[name] = verdict
    return verdicts


def _batch(design: Design, rows: list[Design], observers: list[DiscreteObserver],
           duration: float, steady_from: float) -> Callable[[Scenario, int], SimulationResult]:
    """(scenario, seed) ↦ the flight of every candidate in one batch of the C loop, for
    `duration`, statistics from `steady_from`."""
    params = np.array([tuning_parameters(d, o) for d, o in zip(rows, observers)])
    gains = np.array([error_gains(d) for d in rows])
    timing = design.replace(simulation={"steady_from": steady_from})

    def fly(scenario: Scenario, seed: int) -> SimulationResult:
        ctrl = CandidateBatch(design, params)
        return run(timing, scenario, ctrl, duration, len(rows), seed, randomize=False,
                   gains=gains, loop=ctrl.loop)

    return fly


def fly_candidates(design: Design, rows: list[Design], observers: list[DiscreteObserver], *,
                   duration: float = SIM_DURATION, steady_from: float | None = None,
                   seeds: list[int] | None = None) -> list[dict[str, dict[str, float]]]:
    """Fly every candidate design in each tuning scenario, all candidates in one batch of
    the C loop (a noisy scenario once per seed of `seeds`, by default [tuning] noise_seeds
    of them); statistics from steady_from (default: half the flight)."""
    steady_from = duration / 2 if steady_from is None else steady_from
    fly = _batch(design, rows, observers, duration, steady_from)
    steady = int(round(steady_from / design.loop.period))
    results: list[dict[str, CandidateFlight]] = [{} for _ in rows]
    for name in design.tuning.scenarios:
        scenario, flights = design.scenario(name), []
        for seed in seeds or _seeds(design, design.scenario(name)):
            res = fly(scenario, seed)
            command = res.command.reshape(-1, len(rows), 2)
            flights.append([_flight_entry(res.summary, command, i, steady) for i in range(len(rows))])
        for i, out in enumerate(results):
            out[name] = _merged([f[i] for f in flights])
    return results


def evaluate(design: Design, gains_list: list[dict[str, float]]) -> list[Candidate]:
    """Certificate, discrete stability and (for the certified, stable ones) simulation."""
    rows = [candidate_design(design, g) for g in gains_list]
    certs = [certify(d) for d in rows]
    observers = [discretise(d) for d in rows]
    radii = [o.spectral_radius for o in observers]
    fly = [i for i, (c, r) in enumerate(zip(certs, radii)) if c.conditions.feasible and r < 1]
    flown = dict(zip(fly, fly_candidates(design, [rows[i] for i in fly],
                                         [observers[i] for i in fly]))) if fly else {}
    guarded = dict(zip(fly, guard_verdicts(design, [rows[i] for i in fly],
                                           [observers[i] for i in fly]))) if fly else {}
    return [Candidate(gains=dict(g), feasible=c.conditions.feasible,
                      bound=c.conditions.best_ultimate_bound, lambda_max_qv=c.q_v.lambda_max,
                      lambda_max_qw=c.q_w.lambda_max, spectral_radius=r,
                      simulated=flown.get(i, {}), min_theta=c.conditions.best_min_theta,
                      guards=guarded.get(i, {}))
            for i, (g, c, r) in enumerate(zip(gains_list, certs, radii))]


# --- search ------------------------------------------------------------------

def _sample(design: Design, free: list[str], n: int, seed: int) -> list[dict[str, float]]:
    """Log-uniform Latin hypercube over the box of the free gains."""
    unit = qmc.LatinHypercube(d=len(free), seed=seed).random(n)
    low = np.log([design.tuning.box(f)[0] for f in free])
    high = np.log([design.tuning.box(f)[1] for f in free])
    return [dict(zip(free, map(float, np.exp(low + row * (high - low))))) for row in unit]


SCREEN = 20000  # points of the cheap, vectorised certificate screen


def screened(design: Design, free: list[str], n: int, seed: int) -> list[dict[str, float]]:
    """n points of a large Latin hypercube that pass the certificate screen (ϑ_i > 0 for
    some ε, vectorised over the points), topped up with unscreened points if too few pass."""
    base = current_gains(design)
    pool = [{**base, **p} for p in _sample(design, free, SCREEN, seed)]
    values = {name: np.array([p[name] for p in pool]) for name in SEARCHED}
    low, high = feasible_eps(screen_values(design, values))
    passing = [p for p, ok in zip(pool, low < high) if ok]
    rng = np.random.default_rng(seed)
    chosen = [passing[i] for i in rng.permutation(len(passing))[:n]]
    return chosen + pool[len(pool) - (n - len(chosen)):] if len(chosen) < n else chosen


def screen_values(design: Design, gains: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Theorem 3's parameters for arrays of candidate gains."""
    return certificate_values(design, lambda_max_closed_form(gains["zeta_v"]),
                              lambda_max_closed_form(gains["zeta_omega"]), **gains)


@dataclass(frozen=True)
class TuneResult:
    candidates: list[Candidate]  # in the order evaluated
    free: list[str]
    executor: str
    note: str | None = None  # why a local cluster was not used, for the user


def evaluate_all(design: Design, points: list[dict[str, float]], executor: Executor,
                 progress: Callable[[int], object]) -> list[Candidate]:
    """Every point's candidate, in order, in the executor's chunks."""
    return executor.run(evaluate, design, chunks(points), progress)


def check_search(*, budget: int, fix: tuple[str, ...], seed: int) -> None:
    """DesignError naming the first argument of `search` that is out of range."""
    unknown = [f for f in fix if f not in SEARCHED]
    if unknown:
        problem = f"not a searched gain; choose from {', '.join(SEARCHED)}"
        raise DesignError(f"fix = {shown(','.join(unknown))}: {problem}", parameter="fix",
                          value=shown(','.join(unknown)), problem=problem)
    check_argument("budget", budget, BUDGET)
    check_argument("seed", seed, SEED)


def start_search(*, budget: int, fix: tuple[str, ...], seed: int,
                 client: Executor | None) -> tuple[list[str], Executor]:
    """A search's free gains and its executor (serial by default), told the budget; the
    arguments checked first."""
    check_search(budget=budget, fix=fix, seed=seed)
    client = client or Serial()
    client.budget = budget
    return [g for g in SEARCHED if g not in fix], client


def check_tuning(design: Design) -> None:
    """DesignError (before any work) when a [tuning] scenario is not in the design file."""
    for name in design.tuning.scenarios:
        if name not in {s.name for s in design.scenarios}:
            defined = ", ".join(s.name for s in design.scenarios)
            raise DesignError(f"{design.source}: [tuning] scenarios names {shown(name)}, which "
                              f"the design file does not define (defined: {defined}); add "
                              f"[scenario.{name}] or set [tuning] scenarios")
