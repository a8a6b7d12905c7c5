"""The certificate of the loop that flies: local stability of the sampled, saturated loop
along its steady nominal flight, its margins (rate, delay, plant mass and inertia) and the
commands that flight needs against the actuator limits.

Stability is the largest Lyapunov exponent of the product of tick Jacobians along the
steady flight (QR re-orthonormalisation, window by window, until the estimate moves by less
than TOLERANCE): the flight is locally stable when it reaches a steady state and that
exponent is negative. For a constant reference (a hover) the loop is time-invariant and the
measure is orbital: the largest exponent transverse to the family of steady flights. A
window is one period of the reference when it is periodic, else WINDOW_S seconds. Margins
fly the same compiled loop (`flights`: period, observer matrices, plant ratios and every
number of the design are its inputs), each from the nominal start.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from ..analysis.discretise import DiscreteObserver, discretise
from ..analysis.trajectory import reference_trajectory
from ..design import Design
from ..layout import ESTIMATE, MEASUREMENT, PLANT
from ..simulation.scenario import initial_state
from ..simulation.verdict import divergence_bound
from ..symbolic.reference import PiecewiseTrajectory, common_period
from .flights import CORE, MEASURED, fly, parameters, prepare
from .shooting import LapMap, Orbit, lap_difference, periodic_flight

__all__ = ["SampledCertificate", "Outcome", "certify_sampled", "prepare_sampled", "nominal_outcome",
           "STABLE", "BOUNDED", "LOST", "headings",
           "reference_period", "reference_start", "autonomous", "sampled_observer", "continuous_step",
           "TOLERANCE",
           "sampled_entry", "limits_entry", "render_sampled",
           "MAX_RATE_HZ", "RATIO_SPAN", "MAX_DELAY"]

TOLERANCE = 1e-3          # 1/s: the exponent is converged when a window moves it less
MAX_RATE_HZ = 1000.0      # highest rate tried when the design's own rate is unstable
RATE_RESOLUTION_HZ = 0.1
RATIO_SPAN = 10.0         # plant mass and inertia ratios searched in [1/10, 10]
RATIO_RESOLUTION = 1.03   # ratio between the bracket's ends when the search stops
MAX_DELAY = 64            # samples
WINDOW_S = 10.0           # window of a reference that is not periodic
SETTLE_CHANGE = 0.01      # steady: RMS ‖z1‖ moves by less than 1% from one window to the next
MEASURE_WINDOWS = 40      # at most, after the steady state is reached
MIN_MEASURED = 4          # windows; converged when the last two don't move the mean by TOLERANCE
TRANSIENT_FACTOR = 100.0  # a transient beyond 100 × the steady-state bound is lost already
SEED = 12
NEUTRAL = 1e-9            # relative size below which a motion or a multiplier's distance to 1 is nil
SETTLE_MOTION_WINDOWS = 100  # at most, for a constant reference to come to rest or to an orbit
DIRECTIONS = 4            # columns of the tangent frame: the leading Lyapunov exponents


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


@dataclass
class _Flight:
    """A loop ("sampled" or "continuous") flown window by window from a start; r(t) the
    reference (p_d … p⃛_d) at an array of times."""

    loop: str
    substeps: int
    params: np.ndarray
    h: float
    r: Callable[[np.ndarray], np.ndarray]
    s: np.ndarray
    t: float
    limits: tuple[float, float, float] = (-math.inf, math.inf, math.inf)
    allowed_saturation: float = 1.0  # of the steady ticks, as `simulate`'s verdict allows
    period_ticks: int | None = None  # the reference's period in whole ticks, if it has one
    _kept: dict = field(default_factory=dict, repr=False)

    @property
    def size(self) -> int:
        return len(self.s)

    def window(self, ticks: int, kind: str = "tick",
               frame: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None,
                                                         np.ndarray | None]:
        """Fly `ticks` ticks: the outputs (3 × ticks), the frame after them and, for the
        tangent, the log stretches (k × ticks)."""
        self.s, outputs, frame, logs = fly(self.substeps, self.loop, self.s,
                                           self._references(ticks), self.params, kind, frame)
        self.t += ticks * self.h
        return outputs.T, frame, None if logs is None else logs.T

    def lap_map(self, ticks: int) -> LapMap:
        """x ↦ (state after `ticks` ticks from x, outputs, their Jacobian) at the flight's
        time, flown on copies; None when the lap is lost."""
        reference, eye = self._references(ticks), np.eye(self.size)

        def lap(x: np.ndarray):
            end, out, jacobian, _ = fly(self.substeps, self.loop, x, reference, self.params,
                                        "product", eye)
            return None if _check(out.T, self.t, math.inf) else (end, out.T, jacobian)

        return lap

    def saturated(self, out: np.ndarray) -> float:
        """The fraction of the ticks of `out` whose command [limits] clip."""
        low, high, torque = self.limits
        clipped = (out[1] < low) | (out[1] > high) | (np.abs(out[2]) > torque)
        return float(clipped.mean()) if out.shape[1] else 0.0

    def _references(self, ticks: int) -> np.ndarray:
        """The reference rows of the next `ticks` ticks; kept when the reference is periodic
        in whole ticks (`period_ticks`): the same rows come back every period."""
        key = None if not self.period_ticks else (round(self.t / self.h) % self.period_ticks, ticks)
        if key in self._kept:
            return self._kept[key]
        times = self.t + np.arange(ticks) * self.h
        rows = self.r(times) if self.loop == "sampled" else np.hstack(
            [self.r(times), self.r(times + self.h / 2), self.r(times + self.h)])
        if key is not None:
            self._kept[key] = rows
        return rows

    def motion(self) -> np.ndarray:
        """The flight's own direction: d/dtick of the state, by two ticks flown on copies."""
        r = self._references(2)
        s1 = fly(self.substeps, self.loop, self.s, r[:1], self.params)[0]
        s2 = fly(self.substeps, self.loop, s1, r[1:], self.params)[0]
        return (-3 * self.s + 4 * s1 - s2) / 2

    def neutral(self) -> np.ndarray | None:
        """An orthonormal basis (n × m) of the directions along the family of steady flights
        through the state, for a time-invariant loop, or None when there are none: the
        flight's own direction when it moves (an orbit: its phase), else, at rest, the
        one-tick Jacobian's generalised eigenspace of multiplier 1 when it holds the rotation
        about the point (a hover at rest can be turned about the point, and spun at any
        slow rate: the rotation and the spin are a Jordan pair at 1). Flown on copies."""
        r = self._references(2)
        scale = max(1.0, float(np.linalg.norm(self.s)))
        direction = self.motion()
        if np.linalg.norm(direction) > NEUTRAL * scale:
            return (direction / np.linalg.norm(direction))[:, None]
        n = self.size
        M = fly(self.substeps, self.loop, self.s, r[:1], self.params, "product", np.eye(n))[2]
        A = M - np.eye(n)
        _, values, rows = np.linalg.svd(A @ A)
        basis = rows[values < NEUTRAL * max(1.0, values[0])].T
        turn = _rotation(self.s, r[0, :2])
        if basis.shape[1] == 0 or np.linalg.norm(turn - basis @ (basis.T @ turn)) > \
                1e-6 * np.linalg.norm(turn):
            return None
        return basis


def _rotation(state: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """d/dθ of the state turned by θ about the point `centre`: positions about it, velocities
    and the estimated force as vectors, headings by 1 (core, then the delayed measurements)."""
    turn = lambda x, y: (-y, x)  # noqa: E731
    g = np.zeros_like(state)
    px, py = state[0] - centre[0], state[1] - centre[1]
    g[0:2], g[2:4], g[4] = turn(px, py), turn(*state[2:4]), 1.0
    g[6:8] = turn(state[6] - centre[0], state[7] - centre[1])
    g[8:10], g[10:12], g[12] = turn(*state[8:10]), turn(*state[10:12]), 1.0
    for k in range(CORE, len(state), len(MEASURED)):
        g[k:k + 2], g[k + 2] = turn(state[k] - centre[0], state[k + 1] - centre[1]), 1.0
    return g


STABLE, BOUNDED, UNSTABLE, LOST = "stable", "bounded", "unstable", "lost"


@dataclass(frozen=True)
class Outcome:
    """What one flight of a loop shows. kind: STABLE (a locally stable steady flight),
    BOUNDED (a flight that stays bounded and does not settle), LOST (it diverges, or
    saturates without end); UNSTABLE only from a margin search's quick test (not shown
    locally stable, not flown on to tell bounded from lost)."""

    kind: str
    reason: str
    exponents: tuple[float, ...] = ()   # leading Lyapunov exponents, 1/s (empty if lost)
    converged: bool = False
    horizon_s: float = 0.0              # of the exponent's measurement
    window_exponents: tuple[float, ...] = ()  # log|eig| / window of one window's product
    peak_thrust: float = math.nan
    peak_torque: float = math.nan
    thrust_range: tuple[float, float] = (math.nan, math.nan)
    measure: str = "lyapunov"      # "orbital": transverse to the steady orbit; "floquet": multipliers
    neutral_directions: int = 0    # orbital: directions along the family of steady flights
    steady: str = "none"           # periodic, quasi-periodic, at rest or orbit, not settled, none
    laps: int = 0                  # periodic: reference periods per period of the steady flight
    multipliers: tuple[float, ...] = ()  # floquet: the leading multipliers' moduli
    peak_z1: float = math.nan      # m, over the measured steady flight
    saturated_fraction: float = math.nan  # of the measured steady ticks

    @property
    def stable(self) -> bool:
        """Kept: every flight but a lost one (a bounded flight that does not settle too)."""
        return self.kind not in (LOST, UNSTABLE)

    @property
    def locally_stable(self) -> bool:
        return self.kind == STABLE

    @property
    def exponent(self) -> float:
        return self.exponents[0] if self.exponents else math.inf


def _boundaries(h: float, window: float, count: int) -> np.ndarray:
    """Ticks per window: whole windows of the reference, at least one tick each."""
    ends, last = [], 0
    for j in range(1, count + 1):
        last = max(last + 1, int(round(j * window / h)))
        ends.append(last)
    return np.diff([0, *ends])


def _lost(why: str) -> Outcome:
    return Outcome(LOST, f"the flight is lost: {why}")


def _check(out: np.ndarray, t: float, bound: float) -> str | None:
    if not np.all(np.isfinite(out)):
        return f"non-finite values by t = {t:.4g} s"
    if out[0].max() > bound:
        return f"‖z1‖ reaches {out[0].max():.3g} m by t = {t:.4g} s (bound {bound:.3g} m)"
    return None


def _commands(flight: _Flight, out: np.ndarray) -> dict:
    """The steady flight's commands and size (Outcome's fields) from its outputs."""
    return dict(peak_thrust=float(np.abs(out[1]).max()), peak_torque=float(np.abs(out[2]).max()),
                thrust_range=(float(out[1].min()), float(out[1].max())),
                peak_z1=float(out[0].max()), saturated_fraction=flight.saturated(out))


def _steady_problem(flight: _Flight, out: np.ndarray, bound: float) -> str | None:
    """Why the measured steady flight is lost: beyond the bound, or saturated on more of
    its ticks than `simulate`'s verdict allows."""
    problem = _check(out, flight.t, bound)
    if problem is None and flight.saturated(out) > flight.allowed_saturation:
        problem = (f"it saturates without end: {flight.saturated(out):.1%} of the steady ticks "
                   f"clipped (allowed {flight.allowed_saturation:.1%})")
    return problem


def _settle(flight: _Flight, lengths: np.ndarray, settle: tuple[int, int],
            bound: float) -> tuple[str | None, int, str | None]:
    """Fly until RMS ‖z1‖ of successive windows agree within SETTLE_CHANGE (at least
    settle[0] windows, at most settle[1]): why the flight is lost (or None), the windows
    flown, and how it still moves when it has not settled (or None). The transient is held
    to TRANSIENT_FACTOR times the steady-state bound only."""
    rms: list[float] = []
    for j in range(settle[1]):
        out = flight.window(int(lengths[j]))[0]
        problem = _check(out, flight.t, TRANSIENT_FACTOR * bound)
        if problem:
            return problem, j + 1, None
        rms.append(float(np.sqrt(np.mean(out[0] ** 2))))
        if j + 1 >= settle[0] and abs(rms[-1] - rms[-2]) <= SETTLE_CHANGE * rms[-1] + 1e-9:
            return None, j + 1, None
    return None, settle[1], (f"RMS ‖z1‖ per window still moves {rms[-2]:.4g} → {rms[-1]:.4g} m "
                             f"after {flight.t:.4g} s")


def _come_to_rest_or_orbit(flight: _Flight, ticks: int, bound: float) -> tuple[str | None,
                                                                               str | None]:
    """A time-invariant loop, settled in ‖z1‖, flown on window by window until it is at rest
    (its motion nil) or on a steady orbit (the size of its motion steady): a flight still
    creeping to rest would be taken for an orbit, its decay for the orbit's phase. Why it
    is lost (or None), and why it has not settled within SETTLE_MOTION_WINDOWS (or None)."""
    before = None
    for _ in range(SETTLE_MOTION_WINDOWS):
        motion = float(np.linalg.norm(flight.motion()))
        if motion <= NEUTRAL * max(1.0, float(np.linalg.norm(flight.s))) or \
                before is not None and abs(motion - before) <= SETTLE_CHANGE * motion:
            return None, None
        before = motion
        problem = _check(flight.window(ticks)[0], flight.t, bound)
        if problem:
            return problem, None
    return None, (f"the flight of a constant reference comes neither to rest nor to a steady "
                  f"orbit by t = {flight.t:.4g} s")


def _window_product(flight: _Flight, ticks: int, bound: float) -> tuple[str | None, np.ndarray,
                                                                         np.ndarray]:
    """The product of the tick Jacobians over one window: its eigenvalues (by modulus,
    descending) and an orthonormal basis of its leading invariant subspace (n × k)."""
    n = flight.size
    out, M, _ = flight.window(ticks, "product", np.eye(n))
    problem = _check(out, flight.t, bound)
    if problem or not np.all(np.isfinite(M)):
        return problem or "non-finite Jacobians", np.empty(0), out
    values, vectors = np.linalg.eig(M)
    order = np.argsort(-np.abs(values))
    k = min(DIRECTIONS, n)
    leading = _real_basis(values[order], vectors[:, order])[:, :k]
    basis = np.linalg.qr(leading)[0]
    frame = basis if np.linalg.matrix_rank(leading) == k else _frame(n)
    return None, values[order], frame


def _real_basis(values: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Real vectors spanning the invariant subspaces, in the order of `values`: a real
    eigenvalue's vector, a complex pair's real and imaginary parts once (the real parts of
    λ and λ̄ alone are the same vector, and would leave the frame a direction short)."""
    columns, used = [], np.zeros(len(values), dtype=bool)
    for i, value in enumerate(values):
        if used[i]:
            continue
        used[i] = True
        columns.append(vectors[:, i].real)
        if value.imag != 0:
            columns.append(vectors[:, i].imag)
            partner = np.where(~used, np.abs(values - value.conjugate()), np.inf).argmin()
            used[partner] = True
    return np.column_stack(columns)


def headings(size: int) -> list[int]:
    """The angles of a loop's state: the plant's ψ, the estimate's ψ̂ and each delayed ψ."""
    heading = MEASURED.index(PLANT.offset("psi"))
    estimate = [PLANT.size + i for i in ESTIMATE.indices([f.name for f in ESTIMATE.fields
                                                         if f.angle])]
    return [PLANT.offset("psi"), *estimate, *range(CORE + heading, size, len(MEASURED))]


def _describe(orbit: Orbit) -> str:
    """The leading multiplier, said as what it means: a flip (period doubling), a complex
    pair (an invariant circle), or a real multiplier."""
    mu = orbit.multipliers[0]
    if abs(mu.imag) > NEUTRAL:
        return f"a complex pair |μ| = {abs(mu):.4g} (arg {math.degrees(np.angle(mu)):.3g}°)"
    return f"μ = {mu.real:.4g}" + (" (a flip)" if mu.real < 0 else "")


def _orbit_outcome(flight: _Flight, orbit: Orbit, laps: int, lap_s: float, bound: float,
                   around: Orbit | None = None) -> Outcome:
    """A locally stable periodic flight of `laps` reference periods (around an unstable
    one of one lap, when given), or lost when it is beyond the bound or saturates."""
    problem = _steady_problem(flight, orbit.outputs, bound)
    if problem:
        return _lost(problem)
    period = laps * lap_s
    rates = tuple(float(v) for v in np.log(np.abs(orbit.multipliers[:DIRECTIONS])) / period)
    what = ("one reference period" if laps == 1 else f"{laps} reference periods")
    reason = (f"periodic steady flight of {what} ({period:.4g} s), found by shooting "
              f"(residual {orbit.residual:.1e}); largest Floquet multiplier |μ| = "
              f"{orbit.radius:.6g}, exponent {rates[0]:.4g} /s")
    if around is not None:
        reason += (f"; the periodic flight of one reference period is unstable "
                   f"({_describe(around)}), the flight settles on this one beside it")
    return Outcome(STABLE, reason, rates, True, period, rates, measure="floquet",
                   steady="periodic", laps=laps,
                   multipliers=tuple(float(abs(m)) for m in orbit.multipliers[:DIRECTIONS]),
                   **_commands(flight, orbit.outputs))


DEPART_SIZE = 1e-3   # relative size of the push off an unstable steady flight
DEPART_LAPS = 200    # at most, for the pushed flight to leave it


def _depart(flight: _Flight, start: np.ndarray, direction: np.ndarray, ticks: int,
            bound: float) -> str | None:
    """Push the flight off an unstable steady flight along `direction` and fly it on, lap
    by lap, until its distance from the start stops growing (it has reached what it settles
    on) or DEPART_LAPS: why it is lost on the way, or None."""
    size = DEPART_SIZE * max(1.0, float(np.linalg.norm(start)))
    flight.s = start + size * direction
    head, before = headings(flight.size), size
    for _ in range(DEPART_LAPS):
        problem = _steady_problem(flight, flight.window(ticks)[0], bound)
        if problem:
            return problem
        distance = float(np.linalg.norm(lap_difference(flight.s, start, head)))
        if distance > 10 * size and abs(distance - before) <= 0.1 * distance:
            return None
        before = distance
    return None


def _periodic(flight: _Flight, ticks: int, bound: float) -> tuple[Outcome | None, str]:
    """The periodic steady flight by shooting: of one reference period, else (it is
    unstable) the flight pushed off it and flown on, then one of two periods. The outcome
    when shooting decides it (None, and what was found, when the exponents must)."""
    lap_s, head = ticks * flight.h, headings(flight.size)
    one = periodic_flight(flight.lap_map(ticks), flight.s, head)
    if one is None:
        return None, "no periodic flight of one reference period found by shooting"
    if one.stable:
        return _orbit_outcome(flight, one, 1, lap_s, bound), ""
    problem = _depart(flight, one.state, one.leading_direction(), ticks, bound)
    unstable = f"the periodic flight of one reference period is unstable ({_describe(one)})"
    if problem:
        return _lost(f"{unstable}; pushed off it, {problem}"), ""
    two = periodic_flight(flight.lap_map(2 * ticks), flight.s, head)
    if two is not None and two.stable and np.linalg.norm(
            lap_difference(two.state, one.state, head)) > 10 * SHOOT_NEAR * max(1.0, np.linalg.norm(one.state)):
        return _orbit_outcome(flight, two, 2, lap_s, bound, around=one), ""
    return None, unstable


SHOOT_NEAR = 1e-6  # relative distance within which two periodic flights are the same


def _fly(flight: _Flight, window: float, bound: float, *, settle: tuple[int, int],
         quick: bool = False, orbital: bool = False, lap: int | None = None,
         laps: int = 1) -> Outcome:
    """Fly until steady and classify the steady flight (see `Outcome`).

    lap (ticks of a reference period that is a whole number of ticks): the periodic steady
    flight is found by shooting (`_periodic`), and its multipliers decide. Otherwise, or
    when shooting does not decide: the product of the tick Jacobians over one window (its
    leading invariant subspace is the starting frame), then the frame re-orthonormalised
    window by window until the running mean of the exponents moves by less than TOLERANCE.
    A flight whose largest exponent is not negative is pushed off along its leading
    direction and flown on: lost, or bounded. quick (margin searches) stops at the window
    product (STABLE or UNSTABLE); with a lap, at the product over `laps` laps (the period of
    the design's own steady flight).

    orbital (a time-invariant loop, `autonomous`): the steady flight belongs to a family of
    steady flights (`_Flight.neutral`), along which the exponents are zero whatever the
    stability. The frame's first columns are then that family's directions, set anew at
    each window: Gram-Schmidt keeps them first, so the other columns measure the exponents
    transverse to the family (orbital stability). There is no shortcut for quick then
    (the window product's spectral radius is a neutral multiplier's, 1)."""
    lengths = _boundaries(flight.h, window, settle[1] + MEASURE_WINDOWS + 1)
    problem, used, moving = _settle(flight, lengths, settle, bound)
    if not problem and orbital:
        problem, unsettled = _come_to_rest_or_orbit(flight, int(lengths[used]), bound)
        moving = unsettled or moving
    if problem:
        return _lost(problem)
    found = ""
    if lap and quick and not orbital:
        return Outcome(STABLE if _contracts(flight, laps * lap, bound) else UNSTABLE, "")
    if lap and not orbital:
        outcome, found = _periodic(flight, lap, bound)
        if outcome is not None:
            return outcome
    return _exponents(flight, window, bound, lengths[used:], quick=quick, orbital=orbital,
                      notes=[n for n in (found, moving and f"not settled: {moving}") if n])


def _contracts(flight: _Flight, ticks: int, bound: float) -> bool:
    """Whether one lap's product of the tick Jacobians, on copies from here, has its
    spectral radius below one (a margin search's shortcut before shooting)."""
    flown = flight.lap_map(ticks)(flight.s)
    return flown is not None and _check(flown[1], flight.t, bound) is None and \
        bool(np.all(np.isfinite(flown[2]))) and float(np.abs(np.linalg.eigvals(flown[2])).max()) < 1


def _exponents(flight: _Flight, window: float, bound: float, lengths: np.ndarray, *,
               quick: bool, orbital: bool, notes: list[str]) -> Outcome:
    """The Lyapunov exponents along the flight from here (see `_fly`) and its class."""
    h = flight.h
    problem, multipliers, frame = _window_product(flight, int(lengths[0]), bound)
    if problem:
        return _lost(problem)
    floquet = tuple(float(v) for v in np.log(np.abs(multipliers[:DIRECTIONS])) / window)
    neutral = flight.neutral() if orbital else None
    orbital = neutral is not None
    if quick and not orbital:
        return Outcome(STABLE if floquet[0] < 0 else UNSTABLE, "", floquet, True, window, floquet)
    first = neutral.shape[1] if orbital else 0
    if orbital:
        frame = np.linalg.qr(np.column_stack([neutral, frame]))[0]
    rates, outs, converged = [], [], False
    for ticks in lengths[1:1 + MEASURE_WINDOWS]:
        out, frame, logs = flight.window(int(ticks), "tangent", frame)
        problem = _check(out, flight.t, bound) or (None if np.all(np.isfinite(logs)) else
                                                   "non-finite Jacobians")
        if problem:
            return _lost(problem)
        outs.append(out)
        rates.append(logs.sum(axis=1) / (ticks * h))
        if orbital:  # the neutral directions where the flight is now, first
            now = flight.neutral()
            if now is None or now.shape[1] != first:
                return _lost("it leaves the family of steady flights")
            frame = np.linalg.qr(np.column_stack([now, frame[:, first:]]))[0]
        mean = np.mean(rates, axis=0)
        lead = lambda m: m[first:].max() if orbital else m[0]  # noqa: E731
        if len(rates) >= MIN_MEASURED and all(
                abs(lead(mean) - lead(np.mean(rates[:-back], axis=0))) < TOLERANCE
                for back in (1, 2)):
            converged = True
            break
    exponents = tuple(float(v) for v in np.sort(mean[first:])[::-1])
    out = np.hstack(outs)
    problem = _steady_problem(flight, out, bound)
    if problem:
        return _lost(problem)
    horizon = len(rates) * window
    state = (f"{'converged' if converged else 'not converged'} over {horizon:.4g} s")
    if orbital:
        reason = (f"steady flight of a constant reference, largest exponent transverse to its "
                  f"family of steady flights {exponents[0]:.4g} /s ({state}; {first} neutral "
                  f"direction{'s' if first > 1 else ''} along the family left out)")
    else:
        reason = f"steady flight, largest Lyapunov exponent {exponents[0]:.4g} /s ({state})"
    common = dict(exponents=exponents, converged=converged, horizon_s=horizon,
                  window_exponents=floquet, measure="orbital" if orbital else "lyapunov",
                  neutral_directions=first, **_commands(flight, out))
    if exponents[0] < 0:
        steady = "at rest or orbit" if orbital else "quasi-periodic" if not notes else "not settled"
        return Outcome(STABLE, "; ".join([reason, *notes]), steady=steady, **common)
    return _unsettled(flight, frame[:, first], window, bound, reason, notes, common)


def _unsettled(flight: _Flight, direction: np.ndarray, window: float, bound: float,
               reason: str, notes: list[str], common: dict) -> Outcome:
    """A flight whose largest exponent is not negative, pushed off along its leading
    direction and flown on: lost on the way, or a bounded flight that does not settle."""
    ticks = int(round(window / flight.h))
    problem = _depart(flight, flight.s.copy(), direction, ticks, bound)
    if problem:
        return _lost(f"{reason}; pushed off along its leading direction, {problem}")
    out = np.hstack([flight.window(ticks)[0] for _ in range(MIN_MEASURED)])
    common |= _commands(flight, out)
    lead = common["exponents"][0]
    kind = ("about zero: an invariant circle or torus" if abs(lead) < TOLERANCE else
            "positive: an irregular flight")
    what = (f"a bounded flight that does not settle: ‖z1‖ stays below {common['peak_z1']:.4g} m "
            f"up to t = {flight.t:.4g} s, pushed off its steady flight too; the largest "
            f"exponent along it {lead:.4g} /s ({kind}; no steady flight attracts it)")
    return Outcome(BOUNDED, "; ".join([what, reason, *notes]), steady="not settled", **common)


def _frame(n: int) -> np.ndarray:
    """A fixed, generic orthonormal frame (n × k)."""
    return np.linalg.qr(np.random.default_rng(SEED).standard_normal((n, min(DIRECTIONS, n))))[0]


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
    `simulate` flies. A hover (`autonomous`) at rest on the point is at an equilibrium
    (T = τ = 0) that the flight would never leave: it starts moving at the body's velocity
    δ, and is judged by the flights off the point, which settle on its orbit or at rest."""
    trajectory = reference_trajectory(design)
    x = initial_state(design.scenario("nominal"), trajectory.evaluate([0.0])[0, :2], 1)[0]
    if autonomous(design) and not np.any(x[PLANT.slice("v")]):
        c, s = math.cos(x[4]), math.sin(x[4])
        d = design.controller.delta
        x[2:4] += (c * d[0] - s * d[1], s * d[0] + c * d[1])
    now = x[list(MEASURED)]
    now[MEASURED.index(PLANT.offset("psi"))] = math.remainder(now[MEASURED.index(PLANT.offset("psi"))], 2 * math.pi)
    xhat = _first_estimate(now)
    return _Start(np.concatenate([x, xhat, np.tile(now, delay)]), 0.0)


def _on_reference_start(design: Design, delay: int) -> _Start:
    """The plant on the reference, the estimate exact (f̂ = f = 0), the measurement history
    filled with the first measurement: where the margin searches start, so that a change
    (rate, delay, plant) is judged by the local dynamics of the steady flight rather than
    by a large transient from `simulate`'s start. A hover starts moving at δ (as above)."""
    x = reference_start(design)
    if autonomous(design):
        c, s = math.cos(x[4]), math.sin(x[4])
        d = design.controller.delta
        x[2:4] += (c * d[0] - s * d[1], s * d[0] + c * d[1])
    heading = math.remainder(x[4], 2 * math.pi)
    xhat = np.array([x[0], x[1], x[2], x[3], 0, 0, heading, x[5], 0])
    now = np.array([x[0], x[1], heading, x[5]])
    return _Start(np.concatenate([x, xhat, np.tile(now, delay)]), 0.0)


def _first_estimate(y: np.ndarray) -> np.ndarray:
    """The estimate the generated init makes of a first measurement y (p, ψ, ω): each
    estimated field that is measured starts there, the rest (velocity, forces) at zero."""
    xhat = np.zeros(ESTIMATE.size)
    for field in ESTIMATE.fields:
        if field.measured is not None:
            xhat[ESTIMATE.slice(field.name)] = y[MEASUREMENT.slice(field.measured)]
    return xhat


def _nominal_flight(design: Design, loop: str, h: float, params: np.ndarray,
                    delay: int = 0, on_reference: bool = False) -> _Flight:
    start = (_on_reference_start if on_reference else _nominal_start)(design, delay)
    limits, period = design.limits, reference_period(design)
    return _Flight(loop, design.simulation.substeps, params, h, _reference(design), start.s,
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

    @property
    def stable(self) -> bool:
        return self.nominal.stable


class _Searches:
    """Whether the nominal flight of the design with one thing changed (rate, delay, plant
    mass or inertia) keeps what the design's own flight has, flown from the reference
    (`_on_reference_start`): local stability (`strict`: periodic flights by their
    multipliers, the others by the window product's spectral radius), or, for a design
    whose own flight is bounded without settling, that it stays bounded (not lost)."""

    def __init__(self, design: Design, window: float, bound: float, nominal: Outcome):
        self.design, self.window, self.bound = design, window, bound
        self.strict, self.laps = nominal.kind != BOUNDED, max(1, nominal.laps)

    def stable(self, *, rate_hz: float | None = None, delay: int = 0, mass: float = 1.0,
               inertia: float = 1.0) -> bool:
        rate = rate_hz or self.design.loop.rate_hz
        params = parameters(self.design, 1 / rate, sampled_observer(self.design, rate), mass,
                            inertia)
        flight = _nominal_flight(self.design, "sampled", 1 / rate, params, delay, on_reference=True)
        outcome = _fly(flight, self.window, self.bound,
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


def _nominal(design: Design, rate_hz: float, window: float, bound: float) -> Outcome:
    params = parameters(design, 1 / rate_hz, sampled_observer(design, rate_hz))
    delay = design.scenario("nominal").delay  # as `simulate` flies the nominal scenario
    return _fly(_nominal_flight(design, "sampled", 1 / rate_hz, params, delay), window, bound,
                settle=_settle_windows(design, window), orbital=_orbital(design),
                lap=_lap(design, window, 1 / rate_hz))


def _continuous(design: Design, window: float, bound: float) -> Outcome:
    step = continuous_step(design)
    return _fly(_nominal_flight(design, "continuous", step, parameters(design, step)), window,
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


def certify_sampled(design: Design) -> SampledCertificate:
    """Local stability of the loop that flies, its margins and its steady commands (the
    continuous-time loop and the four margin searches in threads beside each other)."""
    window, periodic = _window(design)
    bound = divergence_bound(design)
    rate = design.loop.rate_hz
    with ThreadPoolExecutor(THREADS) as pool:
        continuous = pool.submit(_continuous, design, window, bound)
        nominal = _nominal(design, rate, window, bound)
        searches = _Searches(design, window, bound, nominal)
        top = rate if nominal.stable else max(rate, MAX_RATE_HZ)
        min_rate = pool.submit(_min_rate, searches, nominal, top)
        margins = [pool.submit(search, *args) for search, args in (
            (searches.delay_margin, ()), (searches.ratio_margin, ("mass",)),
            (searches.ratio_margin, ("inertia",)))] if nominal.stable else []
        found = [m.result() for m in margins] or [None, None, None]
        results = continuous.result(), min_rate.result()
    delays = {s.name: s.delay for s in design.scenarios if s.delay}
    return SampledCertificate(rate, design.loop.discretisation, window, periodic, nominal,
                              results[0], results[1], top, *found, delays)


def _min_rate(searches: _Searches, nominal: Outcome, top: float) -> float | None:
    """The lowest rate kept, below the design's (or below MAX_RATE_HZ when its own rate is
    lost, if that one is kept); None when not even MAX_RATE_HZ is."""
    rate = searches.design.loop.rate_hz
    reachable = nominal.stable or (rate < MAX_RATE_HZ and searches.stable(rate_hz=MAX_RATE_HZ))
    return searches.min_rate(top) if reachable else None


def _rounded(value: float | None, digits: int = 4) -> float | None:
    return None if value is None or not math.isfinite(value) else float(f"{value:.{digits}g}")


def sampled_entry(cert: SampledCertificate) -> dict:
    """The report's `sampled` section (JSON-ready)."""
    n, c = cert.nominal, cert.continuous
    pair = lambda m: None if m is None else [_rounded(v) for v in m]  # noqa: E731
    return {
        "stable": n.stable, "kind": n.kind, "steady_flight": n.steady, "reason": n.reason,
        "rate_hz": cert.rate_hz, "measure": n.measure, "neutral_directions": n.neutral_directions,
        "period_laps": n.laps or None, "multipliers": [_rounded(v, 6) for v in n.multipliers],
        "peak_z1": _rounded(n.peak_z1), "saturated_fraction": _rounded(n.saturated_fraction),
        "discretisation": cert.discretisation,
        "exponent_per_s": _rounded(n.exponent), "exponents_per_s": [_rounded(v) for v in n.exponents],
        "converged": n.converged, "tolerance_per_s": TOLERANCE, "horizon_s": _rounded(n.horizon_s),
        "window_s": _rounded(cert.window_s), "reference_periodic": cert.periodic,
        "continuous_exponent_per_s": _rounded(c.exponent), "continuous_reason": c.reason,
        "min_rate_hz": _rounded(cert.min_rate_hz), "max_rate_tried_hz": cert.max_rate_tried_hz,
        "delay_margin_samples": cert.delay_margin_samples,
        "mass_margin": pair(cert.mass_margin), "inertia_margin": pair(cert.inertia_margin),
        "ratio_span": [1 / RATIO_SPAN, RATIO_SPAN], "max_delay_tried": MAX_DELAY,
        "scenario_delays": {name: {"samples": d, "within_margin": cert.delay_margin_samples
                                   is not None and d <= cert.delay_margin_samples}
                            for name, d in cert.scenario_delays.items()},
    }


def limits_entry(design: Design, cert: SampledCertificate) -> dict:
    """The report's `limits` section: the steady nominal flight's commands against [limits]."""
    n, lim = cert.nominal, design.limits
    thrust_margin = min(lim.thrust_max - n.thrust_range[1], n.thrust_range[0] - lim.thrust_min)
    torque_margin = lim.torque_max - n.peak_torque
    known = n.stable and math.isfinite(n.peak_thrust)
    return {
        "peak_thrust": _rounded(n.peak_thrust), "peak_torque": _rounded(n.peak_torque),
        "thrust_range": [_rounded(v) for v in n.thrust_range],
        "thrust_limits": [_limit(lim.thrust_min), _limit(lim.thrust_max)],
        "torque_limit": _limit(lim.torque_max),
        "thrust_margin": _rounded(thrust_margin) if known else None,
        "torque_margin": _rounded(torque_margin) if known else None,
        "within": bool(known and thrust_margin >= 0 and torque_margin >= 0),
    }


def _limit(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _span(margin: list[float]) -> str:
    """[low, high], an end of the search marked as a bound (≤ low, ≥ high)."""
    low, high = margin
    return (f"[{'≤ ' if low <= 1 / RATIO_SPAN else ''}{low:g}, "
            f"{'≥ ' if high >= RATIO_SPAN else ''}{high:g}]")


CLASS_TEXT = {STABLE: "locally stable", BOUNDED: "bounded, NOT settled (kept)", LOST: "LOST"}


def render_sampled(sampled: dict, limits: dict) -> list[str]:
    """The report's lines for the loop that flies."""
    s, lim = sampled, limits
    head = (f"the loop that flies ({s['rate_hz']:g} Hz, {s['discretisation']} observer, RK4 plant "
            f"with the command held, saturation), along its steady nominal flight:")
    window = (f"over whole reference periods of {s['window_s']:g} s" if s["reference_periodic"]
              else f"the reference is not periodic: over windows of {s['window_s']:g} s")
    lines = [head, f"  {CLASS_TEXT[s['kind']]}: {s['reason']}"]
    if s["exponent_per_s"] is not None:
        kind = ("leading exponents transverse to the orbit (orbital stability)"
                if s["measure"] == "orbital" else "leading exponents from the Floquet "
                f"multipliers {s['multipliers']}" if s["measure"] == "floquet"
                else "leading Lyapunov exponents")
        lines += [f"  {kind} {s['exponents_per_s']} /s ({window}); "
                  f"continuous-time loop {s['continuous_exponent_per_s']} /s"]
    rate = ("none up to " + f"{s['max_rate_tried_hz']:g} Hz" if s["min_rate_hz"] is None else
            f"{s['min_rate_hz']:g} Hz (bisection to {RATE_RESOLUTION_HZ:g} Hz, "
            f"{s['discretisation']} observer)")
    lines += [f"  lowest stable rate: {rate}"]
    if s["delay_margin_samples"] is not None:
        delays = "; ".join(f"scenario {k}: {v['samples']}, "
                           f"{'within' if v['within_margin'] else 'BEYOND'}"
                           for k, v in s["scenario_delays"].items())
        kept = "stable" if s["kind"] == STABLE else "bounded"
        lines += [f"  measurement delay margin (kept {kept}): {s['delay_margin_samples']} samples "
                  f"({s['delay_margin_samples'] / s['rate_hz'] * 1e3:.0f} ms)"
                  + (f"; {delays}" if delays else ""),
                  f"  plant/design ratios kept {kept}, controller unchanged (searched in "
                  f"[{1 / RATIO_SPAN:g}, {RATIO_SPAN:g}]): mass {_span(s['mass_margin'])}, "
                  f"inertia {_span(s['inertia_margin'])}"]
    if lim["thrust_margin"] is not None:
        lines += [f"limits: steady T in {lim['thrust_range']} N against {lim['thrust_limits']} "
                  f"(margin {lim['thrust_margin']:g} N), peak |τ| {lim['peak_torque']:g} N m "
                  f"against {lim['torque_limit']} (margin {lim['torque_margin']:g} N m): "
                  f"{'within' if lim['within'] else 'OUTSIDE'}"]
    else:
        lines += ["limits: unknown, the nominal flight is lost"]
    return lines
