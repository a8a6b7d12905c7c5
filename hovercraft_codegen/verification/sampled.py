"""The certificate of the loop that flies: its steady nominal flight classified (`steady`:
locally stable, bounded, or lost), its margins (rate, delay, plant mass and inertia) and
the commands that flight needs against the actuator limits.

The nominal flight starts where `simulate` starts the nominal scenario; the margins fly the
same compiled loop (`analysed_loops`: period, observer matrices, plant ratios and every number of
the design are its inputs) with one thing changed, each started on the reference. A window
is one period of the reference when it is periodic, else WINDOW_S seconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache

import numpy as np

from ..analysis.discretise import DiscreteObserver, discretise
from ..analysis.trajectory import reference_trajectory
from ..design import Design
from ..layout import ESTIMATE, MEASUREMENT, PLANT
from ..simulation.scenario import initial_state
from ..simulation.verdict import divergence_bound
from ..symbolic.reference import PiecewiseTrajectory, common_period
from .analysed_loops import MEASURED, LoopName, parameters, prepare
from .steady import (
    BOUNDED,
    LOST,
    STABLE,
    TOLERANCE,
    AnalysedFlight,
    Outcome,
    classify_flight,
    headings,
)

__all__ = ["SampledCertificate", "Outcome", "certify_sampled", "prepare_sampled", "nominal_outcome",
           "nominal_flight",
           "STABLE", "BOUNDED", "LOST", "headings",
           "reference_period", "reference_start", "on_reference_start", "autonomous",
           "sampled_observer", "continuous_step",
           "TOLERANCE", "WINDOW_S", "constant_from",
           "MAX_RATE_HZ", "RATIO_SPAN", "MAX_DELAY"]

MAX_RATE_HZ = 1000.0      # highest rate tried when the design's own rate is unstable
RATE_RESOLUTION_HZ = 0.1  # the lowest stable rate's bisection stops at this bracket
RATIO_SPAN = 10.0         # plant mass and inertia ratios searched in [1/10, 10]
RATIO_RESOLUTION = 1.03   # ratio between the bracket's ends when the search stops
MAX_DELAY = 64            # samples
WINDOW_S = 10.0           # window of a reference that is not periodic


def reference_period(design: Design) -> float | None:
    """The common period of the reference, or None when it has none (or is not known)."""
    return common_period(reference_trajectory(design))


@cache
def constant_from(design: Design) -> float | None:
    """The time from which the reference is constant (a hover) to the end of the flight's
    time span: 0 for a point, the last waypoint's time for an open path that ends before
    the span does; None when it is not. From then on the closed loop is time-invariant, and
    its steady flights come in families (turned about the point, spun, shifted in time)
    along which the exponents are zero whatever the stability."""
    trajectory, duration = reference_trajectory(design), design.simulation.duration
    start = 0.0
    if isinstance(trajectory, PiecewiseTrajectory) and not trajectory.closed:
        start = float(trajectory.knots[-1])  # held at the last point from here on
    if start >= duration:
        return None
    refs = trajectory.evaluate(np.linspace(start, duration, 257)[1:])  # after the last knot
    constant = np.all(refs[:, 2:] == 0) and np.all(refs[:, :2] == refs[0, :2])
    return start if constant else None


def autonomous(design: Design) -> bool:
    """Whether the reference is constant over the whole flight's time span (a hover)."""
    return constant_from(design) == 0.0


def _orbital(design: Design) -> bool:
    """Whether the steady flight is measured orbitally: the reference ends constant."""
    return constant_from(design) is not None


@dataclass
class _Start:
    s: np.ndarray
    t: float


def _reference(design: Design) -> Callable[[np.ndarray], np.ndarray]:
    """r(t): (p_d, ṗ_d, p̈_d, p⃛_d) of the design's reference at an array of times (n × 8)."""
    trajectory = reference_trajectory(design)
    return lambda times: trajectory.evaluate(times)[:, :8]


def reference_start(design: Design) -> np.ndarray:
    """A plant state on the reference at t = 0, (p, v, ψ, ω): p = p_d, v = ṗ_d, the heading
    of the feedforward thrust T R u1 = m p̈_d and its rate (along ṗ_d, ω = 0, where p̈_d = 0).
    The nominal flight starts here, so that it settles on its steady flight by the local
    dynamics rather than through a large transient of the initial errors."""
    pd, pd1, pd2, pd3 = reference_trajectory(design).evaluate([0.0])[0, :8].reshape(4, 2)
    if np.hypot(*pd2) > 1e-9:
        psi = math.atan2(pd2[1], pd2[0])
        omega = (pd2[0] * pd3[1] - pd2[1] * pd3[0]) / (pd2 @ pd2)
    else:
        psi, omega = math.atan2(pd1[1], pd1[0]) if np.hypot(*pd1) > 0 else 0.0, 0.0
    return np.array([*pd, *pd1, psi, omega])


def _nominal_start(design: Design, delay: int) -> _Start:
    """Where `simulate` starts the nominal scenario: the plant at the scenario's initial
    state, the estimate from the first measurement (as the generated init sets it), the
    measurement history filled with it. So the certificate's nominal flight is the flight
    `simulate` flies. A hover at rest on the point is pushed off it (`_pushed`)."""
    trajectory = reference_trajectory(design)
    x = initial_state(design.scenario("nominal"), trajectory.evaluate([0.0])[0, :2], 1)[0]
    if not np.any(x[PLANT.slice("v")]):
        x = _pushed(design, x)
    now = _measured(x)
    return _Start(np.concatenate([x, _first_estimate(now), np.tile(now, delay)]), 0.0)


def on_reference_start(design: Design, delay: int = 0) -> _Start:
    """The plant on the reference, the estimate exact (f̂ = f = 0), the measurement history
    filled with the first measurement: where the margin searches start, so that a change
    (rate, delay, plant) is judged by the local dynamics of the steady flight rather than
    by a large transient from `simulate`'s start."""
    x = _pushed(design, reference_start(design))
    now = _measured(x)
    xhat = _first_estimate(now)
    xhat[ESTIMATE.slice("v_hat")] = x[PLANT.slice("v")]
    return _Start(np.concatenate([x, xhat, np.tile(now, delay)]), 0.0)


def _pushed(design: Design, x: np.ndarray) -> np.ndarray:
    """A hover (`autonomous`) at rest on the point is at an equilibrium (T = τ = 0) that the
    flight would never leave: it starts moving at the body's velocity δ instead, and is
    judged by the flights off the point, which settle on its orbit or at rest."""
    if not autonomous(design):
        return x
    c, s = math.cos(x[PLANT.offset("psi")]), math.sin(x[PLANT.offset("psi")])
    d = design.controller.delta
    x = x.copy()
    x[PLANT.slice("v")] += (c * d[0] - s * d[1], s * d[0] + c * d[1])
    return x


def _measured(x: np.ndarray) -> np.ndarray:
    """The measurement y (p, ψ in [-π, π), ω) of a plant state, as the heading sensor gives it."""
    y = x[list(MEASURED)].copy()
    heading = MEASUREMENT.offset("psi")
    y[heading] = math.remainder(y[heading], 2 * math.pi)
    return y


def _first_estimate(y: np.ndarray) -> np.ndarray:
    """The estimate the generated init makes of a first measurement y (p, ψ, ω): each
    estimated field that is measured starts there, the rest (velocity, forces) at zero."""
    xhat = np.zeros(ESTIMATE.size)
    for field in ESTIMATE.fields:
        if field.measured is not None:
            xhat[ESTIMATE.slice(field.name)] = y[MEASUREMENT.slice(field.measured)]
    return xhat


def _nominal_flight(design: Design, loop: LoopName, h: float, params: np.ndarray,
                    delay: int = 0, on_reference: bool = False) -> AnalysedFlight:
    start = (on_reference_start if on_reference else _nominal_start)(design, delay)
    limits, period = design.limits, reference_period(design)
    return AnalysedFlight(loop, design.simulation.substeps, params, h, _reference(design), start.s,
                   start.t, (limits.thrust_min, limits.thrust_max, limits.torque_max),
                   design.simulation.max_saturated_fraction,
                   _lap(design, period, h) if period else None)


@cache
def sampled_observer(design: Design, rate_hz: float) -> DiscreteObserver:
    """The design's sampled observer at another rate."""
    return discretise(design.replace(loop={"rate_hz": rate_hz}))


def continuous_step(design: Design) -> float:
    """The RK4 step of the continuous-time loop: |λ| h ≤ 1 for the fastest observer pole
    (|σ eig C| < 1.75 σ), inside RK4's stability region (2.78) and accurate for the slow
    modes that set the leading exponent; at most 20 ms."""
    fastest = 1.75 * max(design.observer.sigma_v, design.observer.sigma_omega)
    return min(0.02, 1.0 / fastest)


@dataclass(frozen=True)
class SampledCertificate:
    """The loop that flies, certified along its steady nominal flight."""

    rate_hz: float
    discretisation: str
    window_s: float
    periodic: bool
    nominal: Outcome
    continuous: Outcome
    min_rate_hz: float | None
    max_rate_tried_hz: float
    delay_margin_samples: int | None
    mass_margin: tuple[float, float] | None
    inertia_margin: tuple[float, float] | None
    scenario_delays: dict[str, int]
    loss_margin_samples: int | None = None  # measured when asked (`link.loss_margin`)

    @property
    def stable(self) -> bool:
        return self.nominal.stable


class _Searches:
    """Whether the nominal flight of the design with one thing changed (rate, delay, plant
    mass or inertia) keeps what the design's own flight has, flown from the reference
    (`on_reference_start`): local stability (`strict`: periodic flights by their
    multipliers, the others by the window product's spectral radius), or, for a design
    whose own flight is bounded without settling, that it stays bounded (not lost)."""

    def __init__(self, design: Design, window: float, bound: float, nominal: Outcome):
        self.design, self.window, self.bound = design, window, bound
        self.strict, self.laps = nominal.kind != BOUNDED, max(1, nominal.laps)

    def stable(self, *, rate_hz: float | None = None, delay: int | None = None,
               mass: float = 1.0, inertia: float = 1.0) -> bool:
        rate = rate_hz or self.design.loop.rate_hz
        delay = self.design.scenario("nominal").delay if delay is None else delay
        params = parameters(self.design, 1 / rate, sampled_observer(self.design, rate), mass,
                            inertia)
        flight = _nominal_flight(self.design, "sampled", 1 / rate, params, delay, on_reference=True)
        outcome = classify_flight(flight, self.window, self.bound,
                       settle=_settle_windows(self.design, self.window), quick=self.strict,
                       orbital=_orbital(self.design), lap=_lap(self.design, self.window, 1 / rate),
                       laps=self.laps)
        return outcome.locally_stable if self.strict else outcome.stable

    def min_rate(self, top: float) -> float:
        good, bad = top, 0.0
        while good - bad > RATE_RESOLUTION_HZ:
            middle = (good + bad) / 2
            good, bad = (middle, bad) if self.stable(rate_hz=middle) else (good, middle)
        return good

    def delay_margin(self) -> int:
        good, bad = 0, None
        while bad is None and good < MAX_DELAY:
            trial = min(max(1, 2 * good), MAX_DELAY)
            good, bad = (trial, None) if self.stable(delay=trial) else (good, trial)
        while bad is not None and bad - good > 1:
            middle = (good + bad) // 2
            good, bad = (middle, bad) if self.stable(delay=middle) else (good, middle)
        return good

    def ratio_margin(self, name: str) -> tuple[float, float]:
        ends = []
        for far in (1 / RATIO_SPAN, RATIO_SPAN):
            good, bad = 1.0, far
            if self.stable(**{name: far}):
                good = bad = far
            while max(good, bad) / min(good, bad) > RATIO_RESOLUTION:
                middle = math.sqrt(good * bad)
                good, bad = (middle, bad) if self.stable(**{name: middle}) else (good, middle)
            ends.append(good)
        return ends[0], ends[1]


def _lap(design: Design, window: float, h: float) -> int | None:
    """Ticks per reference period when the reference is periodic and its period a whole
    number of ticks of h (within 1e-9), else None."""
    ticks = window / h
    whole = abs(ticks - round(ticks)) <= 1e-9 * ticks
    return int(round(ticks)) if whole and reference_period(design) else None


def _window(design: Design) -> tuple[float, bool]:
    period = reference_period(design)
    return (period, True) if period else (WINDOW_S, False)


def _settle_windows(design: Design, window: float) -> tuple[int, int]:
    """At least 3 windows (and past the time the reference becomes constant), at most the
    simulation's steady_from (or that many windows) plus 3."""
    least = max(3, math.ceil((constant_from(design) or 0.0) / window) + 1)
    return least, max(least, math.ceil(design.simulation.steady_from / window)) + 3


def nominal_flight(design: Design, rate_hz: float | None = None) -> AnalysedFlight:
    """The nominal flight of the loop that flies (at the design's rate, or another), at its
    start: the flight `simulate` flies, with the nominal scenario's delay."""
    rate_hz = rate_hz or design.loop.rate_hz
    params = parameters(design, 1 / rate_hz, sampled_observer(design, rate_hz))
    delay = design.scenario("nominal").delay  # as `simulate` flies the nominal scenario
    return _nominal_flight(design, "sampled", 1 / rate_hz, params, delay)


def _nominal(design: Design, rate_hz: float, window: float, bound: float) -> Outcome:
    return classify_flight(nominal_flight(design, rate_hz), window, bound,
                settle=_settle_windows(design, window), orbital=_orbital(design),
                lap=_lap(design, window, 1 / rate_hz))


def _continuous(design: Design, window: float, bound: float) -> Outcome:
    step = continuous_step(design)
    return classify_flight(_nominal_flight(design, "continuous", step, parameters(design, step)), window,
                bound, settle=_settle_windows(design, window), orbital=_orbital(design))


def prepare_sampled(design: Design) -> None:
    """Start building what `certify_sampled` flies, if it is not built yet, in the background."""
    prepare(design.simulation.substeps)


def nominal_outcome(design: Design) -> Outcome:
    """The design's own steady nominal flight, classified (`certify_sampled` without the
    margins and the continuous-time loop)."""
    window, _ = _window(design)
    return _nominal(design, design.loop.rate_hz, window, divergence_bound(design))


THREADS = 2  # the compiled loops release the GIL: the searches fly side by side


def certify_sampled(design: Design, *, loss: bool = False) -> SampledCertificate:
    """Local stability of the loop that flies, its margins and its steady commands (the
    continuous-time loop and the margin searches in threads beside each other); with `loss`,
    also the loss margin of a loop that is locally stable (`link.loss_margin`)."""
    from .link import loss_margin  # link builds on this module

    window, periodic = _window(design)
    bound = divergence_bound(design)
    rate = design.loop.rate_hz
    with ThreadPoolExecutor(THREADS) as pool:
        continuous = pool.submit(_continuous, design, window, bound)
        nominal = _nominal(design, rate, window, bound)
        searches = _Searches(design, window, bound, nominal)
        top = rate if nominal.stable else max(rate, MAX_RATE_HZ)
        # the longest searches first (the mass margin, then the loss margin), so that no
        # long one is left to run alone at the end
        tasks = [(searches.ratio_margin, "mass"), (loss_margin, design) if loss else None,
                 (searches.ratio_margin, "inertia"), (searches.delay_margin,)]
        mass, losses, inertia, delay = (pool.submit(*task) if task and nominal.stable else None
                                        for task in tasks)
        min_rate = pool.submit(_min_rate, searches, nominal, top)
        found = [m.result() if m else None for m in (delay, mass, inertia)]
        results = continuous.result(), min_rate.result()
        lost = losses.result() if losses else None
    delays = {s.name: s.delay for s in design.scenarios if s.delay}
    return SampledCertificate(rate, design.loop.discretisation, window, periodic, nominal,
                              results[0], results[1], top, *found, delays, lost)


def _min_rate(searches: _Searches, nominal: Outcome, top: float) -> float | None:
    """The lowest rate kept, below the design's (or below MAX_RATE_HZ when its own rate is
    lost, if that one is kept); None when not even MAX_RATE_HZ is."""
    rate = searches.design.loop.rate_hz
    reachable = nominal.stable or (rate < MAX_RATE_HZ and searches.stable(rate_hz=MAX_RATE_HZ))
    return searches.min_rate(top) if reachable else None
