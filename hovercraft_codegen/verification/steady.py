"""The steady flight of an analysed loop, found and classified: a loop flown window by window
(`AnalysedFlight`) until it settles, then its periodic steady flight by shooting where the
reference's period is a whole number of ticks (`shooting`), else its Lyapunov exponents
along the flight (QR re-orthonormalisation, window by window, until the estimate moves by
less than TOLERANCE); a flight that is not locally stable is pushed off along its leading
direction and flown on. Every flight is then STABLE, BOUNDED or LOST (`Outcome`).

For a constant reference (a hover) the loop is time-invariant and the measure is orbital:
the exponents transverse to the family of steady flights.
"""

from __future__ import annotations

import math
import typing
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .analysed_flight import NEUTRAL, AnalysedFlight, check_outputs, headings
from .shooting import Orbit, lap_difference, periodic_flight

__all__ = ["AnalysedFlight", "Outcome", "classify_flight", "headings", "STABLE", "BOUNDED",
           "UNSTABLE", "LOST", "TOLERANCE", "NEUTRAL", "DIRECTIONS", "CLASS_TEXT"]

TOLERANCE = 1e-3          # 1/s: the exponent is converged when a window moves it less
SETTLE_CHANGE = 0.01      # steady: RMS ‖z1‖ moves by less than 1% from one window to the next
MEASURE_WINDOWS = 40      # at most, after the steady state is reached
MIN_MEASURED = 4          # windows; converged when the last two don't move the mean by TOLERANCE
TRANSIENT_FACTOR = 100.0  # a transient beyond 100 × the steady-state bound is lost already
SEED = 12
SETTLE_MOTION_WINDOWS = 100  # at most, for a constant reference to come to rest or to an orbit
DIRECTIONS = 4            # columns of the tangent frame: the leading Lyapunov exponents


Kind = Literal["stable", "bounded", "unstable", "lost"]
STABLE, BOUNDED, UNSTABLE, LOST = typing.get_args(Kind)
Measure = Literal["lyapunov", "orbital", "floquet"]  # exponents along, transverse, multipliers


@dataclass(frozen=True)
class Outcome:
    """What one flight of a loop shows. kind: STABLE (a locally stable steady flight),
    BOUNDED (a flight that stays bounded and does not settle), LOST (it diverges, or
    saturates without end); UNSTABLE only from a margin search's quick test (not shown
    locally stable, not flown on to tell bounded from lost)."""

    kind: Kind
    reason: str
    exponents: tuple[float, ...] = ()   # leading Lyapunov exponents, 1/s (empty if lost)
    converged: bool = False
    horizon_s: float = 0.0              # of the exponent's measurement
    window_exponents: tuple[float, ...] = ()  # log|eig| / window of one window's product
    peak_thrust: float = math.nan
    peak_torque: float = math.nan
    thrust_range: tuple[float, float] = (math.nan, math.nan)
    measure: Measure = "lyapunov"  # "orbital": transverse to the steady orbit; "floquet": multipliers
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


def _commands(flight: AnalysedFlight, out: np.ndarray) -> dict:
    """The steady flight's commands and size (Outcome's fields) from its outputs."""
    return dict(peak_thrust=float(np.abs(out[1]).max()), peak_torque=float(np.abs(out[2]).max()),
                thrust_range=(float(out[1].min()), float(out[1].max())),
                peak_z1=float(out[0].max()), saturated_fraction=flight.saturated(out))


def _steady_problem(flight: AnalysedFlight, out: np.ndarray, bound: float) -> str | None:
    """Why the measured steady flight is lost: beyond the bound, or saturated on more of
    its ticks than `simulate`'s verdict allows."""
    problem = check_outputs(out, flight.t, bound)
    if problem is None and flight.saturated(out) > flight.allowed_saturation:
        problem = (f"it saturates without end: {flight.saturated(out):.1%} of the steady ticks "
                   f"clipped (allowed {flight.allowed_saturation:.1%})")
    return problem


def _settle(flight: AnalysedFlight, lengths: np.ndarray, settle: tuple[int, int],
            bound: float) -> tuple[str | None, int, str | None]:
    """Fly until RMS ‖z1‖ of successive windows agree within SETTLE_CHANGE (at least
    settle[0] windows, at most settle[1]): why the flight is lost (or None), the windows
    flown, and how it still moves when it has not settled (or None). The transient is held
    to TRANSIENT_FACTOR times the steady-state bound only."""
    rms: list[float] = []
    for j in range(settle[1]):
        out = flight.window(int(lengths[j]))[0]
        problem = check_outputs(out, flight.t, TRANSIENT_FACTOR * bound)
        if problem:
            return problem, j + 1, None
        rms.append(float(np.sqrt(np.mean(out[0] ** 2))))
        if j + 1 >= settle[0] and abs(rms[-1] - rms[-2]) <= SETTLE_CHANGE * rms[-1] + 1e-9:
            return None, j + 1, None
    return None, settle[1], (f"RMS ‖z1‖ per window still moves {rms[-2]:.4g} → {rms[-1]:.4g} m "
                             f"after {flight.t:.4g} s")


def _come_to_rest_or_orbit(flight: AnalysedFlight, ticks: int, bound: float) -> tuple[str | None,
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
        problem = check_outputs(flight.window(ticks)[0], flight.t, bound)
        if problem:
            return problem, None
    return None, (f"the flight of a constant reference comes neither to rest nor to a steady "
                  f"orbit by t = {flight.t:.4g} s")


def _window_product(flight: AnalysedFlight, ticks: int, bound: float) -> tuple[str | None, np.ndarray,
                                                                         np.ndarray]:
    """The product of the tick Jacobians over one window: its eigenvalues (by modulus,
    descending) and an orthonormal basis of its leading invariant subspace (n × k)."""
    n = flight.size
    out, M, _ = flight.window(ticks, "product", np.eye(n))
    problem = check_outputs(out, flight.t, bound)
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


def _describe(orbit: Orbit) -> str:
    """The leading multiplier, said as what it means: a flip (period doubling), a complex
    pair (an invariant circle), or a real multiplier."""
    mu = orbit.multipliers[0]
    if abs(mu.imag) > NEUTRAL:
        return f"a complex pair |μ| = {abs(mu):.4g} (arg {math.degrees(np.angle(mu)):.3g}°)"
    return f"μ = {mu.real:.4g}" + (" (a flip)" if mu.real < 0 else "")


def _orbit_outcome(flight: AnalysedFlight, orbit: Orbit, laps: int, lap_s: float, bound: float,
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
    return Outcome(STABLE, reason, exponents=rates, converged=True, horizon_s=period,
                   window_exponents=rates, measure="floquet", steady="periodic", laps=laps,
                   multipliers=tuple(float(abs(m)) for m in orbit.multipliers[:DIRECTIONS]),
                   **_commands(flight, orbit.outputs))


DEPART_SIZE = 1e-3   # relative size of the push off an unstable steady flight
DEPART_LAPS = 200    # at most, for the pushed flight to leave it


def _depart(flight: AnalysedFlight, start: np.ndarray, direction: np.ndarray, ticks: int,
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


def _periodic(flight: AnalysedFlight, ticks: int, bound: float) -> tuple[Outcome | None, str]:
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
    apart = two is not None and np.linalg.norm(lap_difference(two.state, one.state, head)) > \
        10 * SHOOT_NEAR * max(1.0, np.linalg.norm(one.state))
    if two is not None and two.stable and apart:
        return _orbit_outcome(flight, two, 2, lap_s, bound, around=one), ""
    return None, unstable


SHOOT_NEAR = 1e-6  # relative distance within which two periodic flights are the same


def classify_flight(flight: AnalysedFlight, window: float, bound: float, *, settle: tuple[int, int],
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
    steady flights (`AnalysedFlight.neutral`), along which the exponents are zero whatever the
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


def _contracts(flight: AnalysedFlight, ticks: int, bound: float) -> bool:
    """Whether one lap's product of the tick Jacobians, on copies from here, has its
    spectral radius below one (a margin search's shortcut before shooting)."""
    flown = flight.lap_map(ticks)(flight.s)
    return flown is not None and check_outputs(flown[1], flight.t, bound) is None and \
        bool(np.all(np.isfinite(flown[2]))) and float(np.abs(np.linalg.eigvals(flown[2])).max()) < 1


def _exponents(flight: AnalysedFlight, window: float, bound: float, lengths: np.ndarray, *,
               quick: bool, orbital: bool, notes: list[str]) -> Outcome:
    """The Lyapunov exponents along the flight from here (see `classify_flight`) and its class."""
    problem, multipliers, frame = _window_product(flight, int(lengths[0]), bound)
    if problem:
        return _lost(problem)
    floquet = tuple(float(v) for v in np.log(np.abs(multipliers[:DIRECTIONS])) / window)
    neutral = flight.neutral() if orbital else None
    orbital = neutral is not None
    if quick and not orbital:
        return Outcome(STABLE if floquet[0] < 0 else UNSTABLE, "", exponents=floquet,
                       converged=True, horizon_s=window, window_exponents=floquet)
    first = neutral.shape[1] if orbital else 0
    if orbital:
        frame = np.linalg.qr(np.column_stack([neutral, frame]))[0]
    problem, rates, outs, frame, converged = _tangent_rates(
        flight, frame, lengths[1:1 + MEASURE_WINDOWS], bound, first)
    if problem:
        return _lost(problem)
    mean = np.mean(rates, axis=0)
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


def _tangent_rates(flight: AnalysedFlight, frame: np.ndarray, lengths: np.ndarray, bound: float,
                   first: int) -> tuple[str | None, list, list, np.ndarray, bool]:
    """The tangent frame flown window by window until the leading exponent converges (`first`
    neutral directions, set anew each window, left out): why the flight is lost (or None),
    each window's log stretch rates, its outputs, the frame, and whether it converged."""
    rates: list[np.ndarray] = []
    outs: list[np.ndarray] = []
    lead = lambda m: m[first:].max() if first else m[0]  # noqa: E731
    for ticks in lengths:
        out, frame, logs = flight.window(int(ticks), "tangent", frame)
        problem = check_outputs(out, flight.t, bound) or (None if np.all(np.isfinite(logs)) else
                                                          "non-finite Jacobians")
        if problem:
            return problem, rates, outs, frame, False
        outs.append(out)
        rates.append(logs.sum(axis=1) / (ticks * flight.h))
        if first:  # the neutral directions where the flight is now, first
            now = flight.neutral()
            if now is None or now.shape[1] != first:
                return "it leaves the family of steady flights", rates, outs, frame, False
            frame = np.linalg.qr(np.column_stack([now, frame[:, first:]]))[0]
        mean = np.mean(rates, axis=0)
        if len(rates) >= MIN_MEASURED and all(
                abs(lead(mean) - lead(np.mean(rates[:-back], axis=0))) < TOLERANCE
                for back in (1, 2)):
            return None, rates, outs, frame, True
    return None, rates, outs, frame, False


def _unsettled(flight: AnalysedFlight, direction: np.ndarray, window: float, bound: float,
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
    return Outcome(BOUNDED, "; ".join([what, *notes]), steady="not settled", **common)


def _frame(n: int) -> np.ndarray:
    """A fixed, generic orthonormal frame (n × k)."""
    return np.linalg.qr(np.random.default_rng(SEED).standard_normal((n, min(DIRECTIONS, n))))[0]


CLASS_TEXT = {STABLE: "locally stable", BOUNDED: "NOT locally stable, bounded (kept)", LOST: "LOST"}
