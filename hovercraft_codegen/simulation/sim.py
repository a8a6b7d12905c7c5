"""Closed-loop simulation: the true plant integrated between ticks (RK4, command held),
the generated controller called through the Python wrapper at the design's rate.

`runs > 1` is a Monte Carlo over random initial conditions, disturbance phases and
amplitudes and noise, all vehicles advanced together through the batch calls.
"""

from __future__ import annotations

import dataclasses
import os
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Protocol

import numpy as np

from ..design import (
    DURATION,
    SEED,
    Design,
    DesignError,
    Scenario,
    check_argument,
    integer,
    load_design,
    ticks_problem,
)
from ..errors import gathered_warnings
from ..layout import (
    COMMAND,
    MEASUREMENT,
    OBSERVER,
    PLANT,
    REFERENCE,
)
from .c_loop import LoopController, disturbance_arguments, generated_loop, load_flight
from .controller import controller_for, generated_for
from .faults import RATES, LinkFaults, lag_factors, lagged
from .scenario import DisturbanceDraw, disturbance, draw_disturbance, initial_state
from .summary import FlightSummary, summarise
from .tracking import ERRORS, error_gains, error_norms

__all__ = ["SimulationResult", "simulate", "run", "BatchController", "Cost", "estimate", "MAX_RUNS"]

MEASURED = PLANT.indices(MEASUREMENT.names)  # where p, ψ, ω sit in the plant state
ROW_BUDGET = 4_000_000  # values of disturbance held in memory at once
MAX_RUNS = 100_000
RUNS = integer(1, MAX_RUNS)


def _memory_limit() -> int:
    """Bytes a simulation may hold: 8 GiB, or half the machine's memory if that is less."""
    try:
        physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        physical = 16 * 2**30
    return min(8 * 2**30, physical // 2)


MEMORY_LIMIT = _memory_limit()
# Memory of a flight, measured with tracemalloc (peak, 45 Hz, experiment scenario) and
# rounded up: the disturbance chunks (ROW_BUDGET values and their temporaries), per tick
# the reference and the recorded series of one run, per vehicle and tick the state 6,
# estimate 10, command 2, status 1, the four error norms and their temporaries (and for a
# single run the measurement 4, in the per-tick bytes).
FIXED_BYTES, BYTES_PER_TICK, BYTES_PER_VEHICLE_TICK = 128 * 2**20, 544, 328
# The estimate's rough model of a flight's time: the loop's overhead per tick, and per vehicle
# and RK4 substep.
SECONDS_PER_TICK, SECONDS_PER_SUBSTEP = 20e-6, 0.5e-6


@dataclass(frozen=True)
class SimulationResult:
    """Time series (single run) or error norms per run (Monte Carlo) and a summary."""

    time: np.ndarray                 # (K+1,)
    errors: dict[str, np.ndarray]    # name -> (K+1,) or (K+1, N)
    summary: FlightSummary
    state: np.ndarray | None = None       # (K+1, 6) true plant
    estimate: np.ndarray | None = None    # (K+1, 9) observer
    command: np.ndarray | None = None     # (K, 2) applied, (K, N, 2) for N runs
    status: np.ndarray | None = None      # (K,) or (K, N)
    reference: np.ndarray | None = None   # (K+1, 10)
    disturbance: np.ndarray | None = None  # (K+1, 3) at the ticks
    measurement: np.ndarray | None = None  # (K, 4) the controller's input (NaN: lost)


# --- the loop ----------------------------------------------------------------

def _progress(total: int, progress):
    """A tqdm bar of the ticks (progress True), none (False), or the caller's own object with
    update(n) (left open)."""
    if progress is False or progress is None:
        return None
    if progress is not True:
        return progress
    from tqdm import tqdm

    return tqdm(total=total, unit="tick", unit_scale=True, leave=False)


class BatchController(Protocol):
    """What the loop needs of a controller (the generated one, or many candidates)."""

    period: float

    def reference(self, t) -> tuple: ...
    def init(self, p, psi, omega) -> np.ndarray: ...
    def step_rows(self, state, y, r, out, status) -> None: ...


@dataclass
class _Flight:
    """The recorded time series of N vehicles, filled tick by tick."""

    states: np.ndarray     # (K+1, N, 6)
    estimates: np.ndarray  # (K+1, N, 9)
    commands: np.ndarray   # (K, N, 2)
    statuses: np.ndarray   # (K, N)
    actuators: np.ndarray  # (N, 2) what the lagging actuators give, carried from tick to tick
    measured: np.ndarray   # (K, 1, 4) the controller's input of a single run, or empty

    @classmethod
    def empty(cls, ticks: int, runs: int) -> "_Flight":
        return cls(np.empty((ticks + 1, runs, PLANT.size)), np.empty((ticks + 1, runs, OBSERVER.size)),
                   np.empty((ticks, runs, COMMAND.size)), np.empty((ticks, runs)),
                   np.zeros((runs, COMMAND.size)),
                   np.empty((ticks if runs == 1 else 0, runs, MEASUREMENT.size)))


def _measure(state: np.ndarray, noise: np.ndarray, y: np.ndarray, wrap_heading: bool,
             late: np.ndarray | None = None) -> None:
    """y ← (p, ψ, ω) of the state (sampled `late` s late, to first order) plus noise; ψ
    reported in [-π, π) like a heading sensor."""
    np.take(state, MEASURED, axis=1, out=y)
    if late is not None:
        for i, rate in RATES:
            y[:, i] += state[:, rate] * late
    y += noise
    if wrap_heading:
        heading = y[:, MEASUREMENT.offset("psi")]
        heading += np.pi
        with np.errstate(invalid="ignore"):  # a lost flight's ±∞ stays NaN: its verdict says so
            np.remainder(heading, 2 * np.pi, out=heading)
        heading -= np.pi


def _fly(ctrl: BatchController, plant, flight: _Flight, ticks: range, r: np.ndarray,
         theta: np.ndarray, d: np.ndarray, noise: tuple[np.ndarray, np.ndarray | None],
         delay: int, wrap_heading: bool, lag: np.ndarray | None) -> None:
    """Advance every vehicle over `ticks`: measure, one controller tick, the plant held
    (with the actuators' lag, if any)."""
    runs = flight.states.shape[1]
    y, r_rows = np.empty((runs, MEASUREMENT.size)), np.empty((runs, REFERENCE.size))
    values, late = noise
    for j, k in enumerate(ticks):
        _measure(flight.states[max(k - delay, 0)], values[j], y, wrap_heading,
                 None if late is None else late[j])
        if flight.measured.size:
            flight.measured[k] = y
        if runs == 1:
            r_rows = r[k:k + 1]
        else:
            r_rows[:] = r[k]
        flight.estimates[k + 1] = flight.estimates[k]
        ctrl.step_rows(flight.estimates[k + 1], y, r_rows, flight.commands[k], flight.statuses[k])
        flight.states[k + 1] = flight.states[k]
        applied = flight.commands[k] if lag is None else lagged(flight.actuators, flight.commands[k], lag)
        plant.step(flight.states[k + 1], applied, theta, np.ascontiguousarray(d[:, j]))


@dataclass(frozen=True)
class _Setup:
    """What both loops share: the tick times, the reference, the plant's parameters, the
    disturbance's draw, the noise's scale and the random generator (drawn in this order)."""

    design: Design
    scenario: Scenario
    time: np.ndarray        # (K+1,)
    reference: np.ndarray   # (K+1, 10)
    r: np.ndarray           # (K+1, 8) the step's reference rows
    theta: np.ndarray       # (N, 2)
    draw: DisturbanceDraw
    sigma: np.ndarray       # (4,)
    noise_runs: int         # 1 (every run alike) or N
    rng: np.random.Generator
    faults: LinkFaults | None = None  # the link's, drawn into the noise
    lag: np.ndarray | None = None     # the actuators' (lag_factors)

    def noise(self, ticks: int) -> tuple[np.ndarray, np.ndarray | None]:
        """The next `ticks` ticks' measurement noise (ticks, runs, 4), the link's faults
        written in, and the sample-time offsets (ticks, runs) or None."""
        noise = self.rng.standard_normal((ticks, self.noise_runs, MEASUREMENT.size)) * self.sigma
        return noise, (None if self.faults is None else self.faults.apply(noise))


def _fly_python(ctrl: BatchController, setup: _Setup, flight: _Flight, wrap_heading: bool,
                bar) -> None:
    """The loop in Python, the controller called through `step_rows` each tick."""
    from .plant import load_plant, stage_fractions

    scenario, sim = setup.scenario, setup.design.simulation
    runs, ticks, h = flight.states.shape[1], flight.commands.shape[0], ctrl.period
    plant = load_plant(sim.substeps, h)
    frac = stage_fractions(sim.substeps) * h
    chunk = max(1, ROW_BUDGET // (runs * frac.size * 3))
    for start in range(0, ticks, chunk):
        stop = min(ticks, start + chunk)
        times = np.broadcast_to(setup.time[start:stop, None] + frac,
                                (runs, stop - start, frac.size))
        draw = setup.draw
        d = np.broadcast_to(disturbance(scenario, times[: draw.scale.shape[0]], draw),
                            (runs, stop - start, frac.size, 3)).reshape(runs, stop - start, -1)
        _fly(ctrl, plant, flight, range(start, stop), setup.r, setup.theta, d,
             setup.noise(stop - start), scenario.delay, wrap_heading, setup.lag)
        if bar is not None:
            bar.update(stop - start)


def _fly_c(loop: LoopController, setup: _Setup, flight: _Flight, wrap_heading: bool,
           bar) -> ModuleType:
    """The loop in C, one call per chunk of ticks (the noise drawn for it beforehand)."""
    module = load_flight(loop, setup.design.simulation.substeps, float(setup.time[1]))
    runs, ticks = flight.states.shape[1], flight.commands.shape[0]
    params = np.ascontiguousarray(np.broadcast_to(loop.params, (runs, loop.params.shape[1])))
    bias, amplitude, scale, phase, freq, kind, components = disturbance_arguments(
        setup.scenario, setup.draw)
    chunk = max(1, ROW_BUDGET // (runs * MEASUREMENT.size))
    threads = _threads(runs)
    lag = np.empty(0) if setup.lag is None else setup.lag
    for start in range(0, ticks, chunk):
        stop = min(ticks, start + chunk)
        noise, late = setup.noise(stop - start)
        module.fly(flight.states, flight.estimates, flight.commands, flight.statuses, setup.r,
                   setup.theta, params, noise, bias, amplitude, scale,
                   phase, freq, np.empty(0) if late is None else late, lag, flight.actuators,
                   flight.measured, kind, components, float(setup.time[1]), setup.scenario.delay,
                   wrap_heading, start, stop, threads)
        if bar is not None:
            bar.update(stop - start)
    return module


def _threads(runs: int) -> int:
    """Threads of the C loop: one per core this process may use, at most one per run."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    return max(1, min(runs, cores))


def _errors_c(module: ModuleType, gains: np.ndarray, flight: _Flight,
              r: np.ndarray) -> dict[str, np.ndarray]:
    """`tracking.error_norms` of the recorded flight, computed by the flight's C module."""
    out = np.empty((len(ERRORS), *flight.states.shape[:2]))
    module.errors(flight.states, flight.estimates, r, np.ascontiguousarray(gains, float), out,
                  _threads(flight.states.shape[1]))
    return dict(zip(ERRORS, out))


def run(design: Design, scenario: Scenario, ctrl: BatchController, duration: float,
        runs: int, seed: int, *, progress: bool = False, wrap_heading: bool = True,
        randomize: bool | None = None, gains: np.ndarray | None = None,
        loop: LoopController | None = None) -> SimulationResult:
    """The simulation loop for `runs` vehicles. randomize (default: runs > 1) draws initial
    conditions, disturbance phases and amplitudes per run; otherwise every run starts alike
    and sees the same disturbance and noise. gains: (runs, 4) ERROR_GAINS per run.
    progress: True for a bar of the ticks, or an object whose update(n) is told of them.
    loop: fly in C with this controller (the same flight as `ctrl.step_rows` would give);
    without it, the loop runs in Python and calls `ctrl.step_rows` every tick."""
    h = ctrl.period
    ticks = int(round(duration / h))
    time = np.arange(ticks + 1) * h
    rng = np.random.default_rng(seed)
    reference = np.concatenate(ctrl.reference(time), axis=1).astype(float)  # (K+1, 10)
    theta = np.tile([scenario.mass or design.vehicle.mass,
                     scenario.inertia or design.vehicle.inertia], (runs, 1))
    randomize = runs > 1 if randomize is None else randomize
    draw = draw_disturbance(scenario, runs if randomize else 1, rng)
    sigma = np.array([scenario.noise_p, scenario.noise_p, scenario.noise_psi, scenario.noise_omega])
    noise_runs = runs if randomize else 1
    setup = _Setup(design, scenario, time, reference, np.ascontiguousarray(reference[:, :REFERENCE.size]),
                   theta, draw, sigma, noise_runs, rng,
                   LinkFaults(scenario, noise_runs, seed) if scenario.link_faults else None,
                   lag_factors(scenario, h))
    flight = _Flight.empty(ticks, runs)
    flight.states[0] = x = initial_state(scenario, reference[0, :2], runs, rng if randomize else None)
    flight.estimates[0] = ctrl.init(*(x[:, PLANT.slice(f.name)] if f.width > 1 else
                                      x[:, PLANT.offset(f.name)] for f in MEASUREMENT.fields))
    bar = _progress(ticks, progress)
    gains = error_gains(design) if gains is None else gains
    if loop is None:
        _fly_python(ctrl, setup, flight, wrap_heading, bar)
        errors = error_norms(gains, flight.states, flight.estimates, reference[:, None, :])
    else:
        module = _fly_c(loop, setup, flight, wrap_heading, bar)
        errors = _errors_c(module, gains, flight, setup.r)
    if progress is True:
        bar.close()
    summary = summarise(design, scenario, time, errors, flight.commands, flight.statuses,
                        flight.states, runs, seed)
    if runs > 1:
        return SimulationResult(time, errors, summary, command=flight.commands,
                                status=flight.statuses)
    one = lambda a: a[:, 0]  # noqa: E731
    return SimulationResult(time, {k: one(v) for k, v in errors.items()}, summary,
                            one(flight.states), one(flight.estimates), one(flight.commands),
                            one(flight.statuses), reference,
                            disturbance(scenario, time[None, :], draw)[0], one(flight.measured))


def simulate(design: Design | str | Path, *, duration: float | None = None,
             scenario: str = "nominal", runs: int = 1, seed: int | None = None,
             generated: Path | None = None, progress: bool = False,
             discretisation: str | None = None, wrap_heading: bool = True,
             gather: bool = True) -> SimulationResult:
    """Fly the design's generated controller against the true plant.

    Parameters
    ----------
    design : Design, str or Path
        A loaded design or its file.
    duration : float, optional
        Seconds flown; by default ``[simulation] duration``.
    scenario : str
        The design's scenario flown.
    runs : int
        Monte Carlo runs (1: one flight).
    seed : int, optional
        Seed of the noise and draws; by default ``[simulation] seed``.
    generated : Path, optional
        The design's generated folder; by default it is generated and built once.
    progress : bool or object
        True: a bar of the ticks; an object with ``update(n)``: the caller's own.
    discretisation : {"exact", "euler"}, optional
        Overrides the design's observer scheme (generating that variant).
    wrap_heading : bool
        Report the measured ψ in [-π, π), as a real heading sensor does.
    gather : bool
        List numerical warnings in ``summary.warnings``; False leaves them to the
        caller's own gathering (a flight in a thread: the warnings filters are the process's).

    Returns
    -------
    SimulationResult
        The time series (or the runs' error norms) and the flight's summary and verdict.

    Raises
    ------
    DesignError
        For an unknown scenario or a duration, run count or seed out of range.
    """
    if not isinstance(design, Design):
        design = load_design(design)
    if discretisation is not None:
        design = design.replace(loop={"discretisation": discretisation})
    estimate(design, duration=duration, runs=runs, seed=seed)
    duration = design.simulation.duration if duration is None else float(duration)
    chosen = design.scenario(scenario)
    seed = design.simulation.seed if seed is None else seed
    folder = generated_for(design, generated)
    with gathered_warnings() if gather else nullcontext([]) as found:
        result = run(design, chosen, controller_for(design, folder), duration, runs, seed,
                     progress=progress, wrap_heading=wrap_heading, loop=generated_loop(folder))
    return dataclasses.replace(result, summary=dataclasses.replace(result.summary, warnings=found))


@dataclass(frozen=True)
class Cost:
    """What a simulation will take, estimated before anything is allocated."""

    ticks: int
    bytes: int
    seconds: float


def estimate(design: Design, *, duration: float | None = None, runs: int = 1,
             seed: int | None = None) -> Cost:
    """The ticks, memory and time of `runs` flights of `duration` s (default: the design's);
    DesignError when an argument (the seed too) is out of range or the memory exceeds
    MEMORY_LIMIT."""
    duration = design.simulation.duration if duration is None else duration
    if seed is not None:
        check_argument("seed", seed, SEED)
    check_argument("duration", duration, DURATION)
    check_argument("runs", runs, RUNS)
    ticks = int(round(duration * design.loop.rate_hz))
    problem = ticks_problem(ticks, design.loop.rate_hz)
    if problem:
        raise DesignError(f"duration = {duration:g}: {problem}", parameter="duration",
                          value=f"{duration:g}", problem=problem)
    needed = FIXED_BYTES + (ticks + 1) * (BYTES_PER_TICK + runs * BYTES_PER_VEHICLE_TICK)
    if needed > MEMORY_LIMIT:
        raise DesignError(f"{runs} run(s) of {duration:g} s at {design.loop.rate_hz:g} Hz would "
                          f"hold {needed / 2**30:.1f} GiB of time series (limit "
                          f"{MEMORY_LIMIT / 2**30:.1f} GiB); shorten the flight or use fewer runs",
                          parameter="duration")
    seconds = ticks * (SECONDS_PER_TICK + runs * design.simulation.substeps * SECONDS_PER_SUBSTEP)
    return Cost(ticks, needed, seconds)
