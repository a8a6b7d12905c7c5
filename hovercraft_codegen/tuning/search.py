"""Certified gain tuning: search k1, k2, k3, σ_v, σ_ω, ζ_v, ζ_ω for gains that carry
Theorem 3's certificate (the re-derived conditions), have a stable sampled observer, and
whose closed-loop flights pass the simulation verdict (`simulation.verdict`).

Candidates are flown many at once: the CasADi step kernel with the gains as inputs, mapped
over the candidates, in the simulation loop of :mod:`sim`. Evaluation runs in chunks,
on a Dask cluster when the `distributed` extra is installed, else serially.
"""

from __future__ import annotations

import math
import os
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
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
    integer,
    shown,
)
from ..emit.casadi_output import emit_casadi
from ..emit.kernels import init_function, tuning_parameters, tuning_step
from ..layout import COMMAND, ESTIMATE, LAYOUT, OBSERVER, Variant
from ..simulation.flight import LoopController
from ..simulation.flight import template as flight_template
from ..simulation.sim import SimulationResult, run
from ..simulation.tracking import error_gains

__all__ = ["LocalStart", "SEARCHED", "BOUNDS", "Candidate", "evaluate", "search", "CandidateBatch",
           "candidate_design", "TuneResult", "cluster", "check_search", "fly_candidates",
           "screened", "executed", "evaluate_all", "check_tuning"]

SEARCHED = TUNED_GAINS
BOUNDS = {name: Tuning().box(name) for name in SEARCHED}  # the default searched box
SECTION = {"k1": "controller", "k2": "controller", "k3": "controller", "sigma_v": "observer",
           "sigma_omega": "observer", "zeta_v": "observer", "zeta_omega": "observer"}
SIM_DURATION = 40.0  # s per scenario in the loop
WORKERS = integer(0, 256)  # local Dask worker processes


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
class Candidate:
    gains: dict[str, float]
    feasible: bool                 # some ε makes every ϑ_i > 0
    bound: float | None            # smallest certified ultimate bound on ‖z‖ over ε
    lambda_max_qv: float
    lambda_max_qw: float
    spectral_radius: float
    simulated: dict[str, dict[str, float]]  # scenario -> rmse_z1, rmse_vtilde, peaks, ...
    min_theta: float = math.nan    # the largest min ϑ_i over ε: > 0 when feasible
    sampled: SampledCheck | None = None  # for the few checked (see `tuning.select`)
    guards: dict[str, str] = field(default_factory=dict)  # other scenario -> its verdict

    @property
    def rmse(self) -> float:
        """Worst steady-state RMSE ‖z1‖ over the tuning scenarios (inf when not flown)."""
        return max((s["rmse_z1"] for s in self.simulated.values()), default=math.inf)

    @property
    def peaks(self) -> tuple[float, float]:
        """Steady-state peak |T| and |τ| over the tuning scenarios (inf when not flown)."""
        if not self.simulated:
            return math.inf, math.inf
        return (max(s["steady_peak_thrust"] for s in self.simulated.values()),
                max(s["steady_peak_torque"] for s in self.simulated.values()))

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    @property
    def flies(self) -> bool:
        """Every scenario's flight passes the simulation verdict (finite, not diverged,
        steady-state saturation within [simulation] max_saturated_fraction): the tuning
        scenarios', and the design's other scenarios' (`guards`, flown once each), which
        `verify` flies too."""
        return bool(self.simulated) and all(s["verdict"] == "pass"
                                            for s in self.simulated.values()) and \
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


class CandidateBatch:
    """Many candidate gains flown together: `loop`, the C loop with the tuning step (the
    gains as inputs, CasADi's generated C), or `step_rows`, the same step mapped over the
    candidates in CasADi's virtual machine, for the loop in Python."""

    def __init__(self, design: Design, params: np.ndarray):
        self.period = design.loop.period
        # only the first estimate: the law's kernels (0.6 s per design) are the tuning step's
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


def _flight_entry(summary: dict, command: np.ndarray, i: int, steady: int) -> dict:
    return {"rmse_z1": float(summary["rmse_z1_runs"][i]),
            "rmse_vtilde": float(summary["rmse_vtilde_runs"][i]),
            "peak_thrust": float(np.abs(command[:, i, 0]).max()),
            "peak_torque": float(np.abs(command[:, i, 1]).max()),
            "steady_peak_thrust": float(np.abs(command[steady:, i, 0]).max()),
            "steady_peak_torque": float(np.abs(command[steady:, i, 1]).max()),
            "steady_saturation": float(summary["steady_saturated_fraction_runs"][i]),
            "verdict": summary["verdict_runs"][i]}


def _merged(entries: list[dict]) -> dict:
    """One scenario's flights over several seeds: RMSEs averaged, the worst of the rest."""
    merged = {k: max(e[k] for e in entries) for k in entries[0] if k != "verdict"}
    merged |= {k: float(np.mean([e[k] for e in entries])) for k in ("rmse_z1", "rmse_vtilde")}
    merged["verdict"] = "pass" if all(e["verdict"] == "pass" for e in entries) else "fail"
    return merged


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
        for out, verdict in zip(verdicts, res.summary["verdict_runs"]):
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
    results: list[dict] = [{} for _ in rows]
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


@dataclass(frozen=True)
class TuneResult:
    candidates: list[Candidate]  # in the order evaluated
    free: list[str]
    executor: str
    note: str | None = None  # why a local cluster was not used, for the user


CHUNK = 25  # candidates per task, whatever evaluates them: ~0.5 s of certificates and
# flights, ≫ a task's overhead. Fixed, so that every executor flies the same batches: a
# flight's last bits depend on the batch it is flown in, and the sampler sees them.


def _chunks(items: list, size: int | None = None) -> list[list]:
    size = size or CHUNK
    return [items[i:i + size] for i in range(0, len(items), size)]


def evaluate_all(design: Design, points: list[dict[str, float]], client,
                  progress) -> list[Candidate]:
    if isinstance(client, LocalStart):
        return client.share(design, _chunks(points), progress)
    chunks = _chunks(points)
    if client is None:
        out = []
        for chunk in chunks:
            out += evaluate(design, chunk)
            progress(len(chunk))
        return out
    from distributed import as_completed

    futures = {client.submit(evaluate, design, chunk, pure=False): i
               for i, chunk in enumerate(chunks)}
    results: dict[int, list[Candidate]] = {}
    for future in as_completed(futures):
        results[futures[future]] = future.result()
        progress(len(results[futures[future]]))
    return [c for i in sorted(results) for c in results[i]]


class LocalStart:
    """A local Dask cluster that starts in a background thread while the search goes on in
    this process (the certificate screen, the first chunks): this process is one more
    worker, the cluster takes chunks only once it is up, and the chunks it still holds at
    the end are also evaluated here, whichever finishes first counts (evaluate is
    deterministic, so the result is the serial one). The cluster can then only add
    throughput; what it took is counted and reported."""

    STARTUP_CPU = 3.0  # s of CPU per worker: a process, its imports, the tuning step's build
    # (measured on the 2-core VM); it competes with this process for the cores

    def __init__(self, workers: int, Client, LocalCluster):
        self.workers, self.on_cluster, self.in_process = workers, 0, 0
        self._client = self._cluster = self.error = self._thread = None
        self._classes, self.budget, self.decision = (Client, LocalCluster), None, None
        self._seconds = self._cpu = 0.0
        self._candidates = 0

    def _start(self) -> None:
        Client, LocalCluster = self._classes

        def start() -> None:
            try:
                self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                             processes=True, dashboard_address=None)
                self._client = Client(self._cluster)
            except Exception as error:  # noqa: BLE001 - the search goes on in process
                self.error = error

        self._thread = threading.Thread(target=start, name="dask-local-start", daemon=True)
        self._thread.start()

    def _decide(self) -> None:
        """Start the cluster only if the work measured here so far says it pays: the spare
        cores (neither this process's threads, measured as CPU per wall second, nor the
        machine's other load) times the remaining work against the workers' start-up."""
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
        per_candidate = self._seconds / max(1, self._candidates)
        remaining = per_candidate * max(0, (self.budget or 0) - self._candidates)
        used = self._cpu / max(self._seconds, 1e-9)
        others = max(0.0, os.getloadavg()[0] - used) if hasattr(os, "getloadavg") else 0.0
        spare = max(0.0, min(cores, self.workers + used) - used - others)
        gain = remaining * spare / (used + spare)
        cost = self.STARTUP_CPU * self.workers / cores
        self.decision = (f"measured {per_candidate * 1e3:.1f} ms per candidate using "
                         f"{used:.2f} cores of {cores} (other load {others:.2f}): the cluster "
                         f"would save ~{gain:.1f} s of the ~{remaining:.1f} s left against "
                         f"~{cost:.1f} s to start its workers")
        if gain > cost:
            self._start()

    def _here(self, design: Design, chunk: list) -> list[Candidate]:
        wall, cpu = time.perf_counter(), time.process_time()
        out = evaluate(design, chunk)
        self._seconds += time.perf_counter() - wall
        self._cpu += time.process_time() - cpu
        self._candidates += len(chunk)
        if self.decision is None:
            self._decide()
        return out

    def ready(self):
        return None if self._thread is None or self._thread.is_alive() else self._client

    def share(self, design: Design, chunks: list[list], progress) -> list[Candidate]:
        results: dict[int, list[Candidate]] = {}
        queue, pending = list(range(len(chunks))), {}

        def done(i: int, candidates: list[Candidate], here: bool) -> None:
            if i not in results:
                results[i] = candidates
                progress(len(candidates))
                if here:
                    self.in_process += 1
                else:
                    self.on_cluster += 1

        while len(results) < len(chunks):
            client = self.ready()
            if client is not None:
                for future in [f for f in pending if f.done()]:
                    i = pending.pop(future)
                    if future.status == "finished":
                        done(i, future.result(), here=False)
                    elif i not in results:  # failed or lost there: done here
                        queue.insert(0, i)
                while len(pending) < self.workers and len(queue) > 1:  # the next stays here
                    i = queue.pop()
                    pending[client.submit(evaluate, design, chunks[i], pure=False)] = i
            if queue:
                i = queue.pop(0)
            else:  # only the cluster's chunks are left: the oldest, here as well
                i = min((i for i in pending.values() if i not in results), default=None)
                if i is None:
                    continue
            done(i, self._here(design, chunks[i]), here=True)
        for future in pending:
            future.cancel()
        return [c for i in sorted(results) for c in results[i]]

    @property
    def executor(self) -> str:
        chunks = self.on_cluster + self.in_process
        if self._thread is None:
            return "serial: the local cluster was not started, see above"
        return (f"dask local cluster ({self.workers} workers) beside this process: "
                f"{self.on_cluster} of {chunks} chunks on the cluster")

    def close(self) -> None:
        if self._thread is not None:
            self._thread.join()
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def check_search(*, budget: int, fix: tuple[str, ...], seed: int) -> None:
    """DesignError naming the first argument of `search` that is out of range."""
    unknown = [f for f in fix if f not in SEARCHED]
    if unknown:
        raise DesignError(f"fix = {shown(','.join(unknown))}: not a searched gain; "
                          f"choose from {', '.join(SEARCHED)}", parameter="fix")
    check_argument("budget", budget, BUDGET)
    check_argument("seed", seed, SEED)


def check_tuning(design: Design) -> None:
    """DesignError (before any work) when a [tuning] scenario is not in the design file."""
    for name in design.tuning.scenarios:
        if name not in {s.name for s in design.scenarios}:
            defined = ", ".join(s.name for s in design.scenarios)
            raise DesignError(f"{design.source}: [tuning] scenarios names {shown(name)}, which "
                              f"the design file does not define (defined: {defined}); add "
                              f"[scenario.{name}] or set [tuning] scenarios")


def search(design: Design, *, budget: int = 200, fix: tuple[str, ...] = (), seed: int = 0,
           client=None, progress=lambda n: None) -> TuneResult:
    """The hand-written search (`tune --strategy refine`), deterministic for a seed: a
    screened Latin hypercube, then two rounds of log-normal refinement around the eligible
    candidates of smallest certified bound."""
    check_search(budget=budget, fix=fix, seed=seed)
    free = [g for g in SEARCHED if g not in fix]
    if isinstance(client, LocalStart):
        client.budget = budget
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
    return TuneResult(candidates, free, *executed(client))


def executed(client) -> tuple[str, str | None]:
    """Where the candidates were evaluated, and why a local cluster was not used."""
    executor = ("serial" if client is None else client.executor
                if isinstance(client, LocalStart) else f"dask {client.scheduler.address}")
    note = None
    if isinstance(client, LocalStart) and client.on_cluster == 0:
        why = (f"not started: {client.decision}" if client.ready() is None and not client.error
               else f"it failed: {client.error}" if client.error else
               "it was not up before the work was done here")
        note = (f"the local cluster was not used ({why}); the candidates were evaluated "
                "serially in this process")
    return executor, note


@contextmanager
def cluster(scheduler: str | None = None, workers: int = 2) -> Iterator:
    """A Dask client to `scheduler` if given, else a local cluster of `workers` processes
    starting beside the search (`LocalStart`); None (serial) for workers = 0 or without the
    `distributed` extra."""
    check_argument("workers", workers, WORKERS)
    if scheduler is None and workers == 0:  # serial: distributed is not even imported
        yield None
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        warnings.warn("the optional 'distributed' extra is not installed (pip install "
                      "'hovercraft_codegen[distributed]'); evaluating serially", stacklevel=3)
        yield None
        return
    if scheduler is not None:
        with Client(scheduler, timeout="10s") as client:
            yield client
        return
    starting = LocalStart(workers, Client, LocalCluster)
    try:
        yield starting
    finally:
        starting.close()
