"""Design file: load a TOML design into a frozen, validated configuration.

Every check happens here, at the boundary; a bad file raises :class:`DesignError`
with one line naming the key, the value found and what is allowed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import numbers
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import DesignError

__all__ = [
    "DesignError",
    "Vehicle",
    "Controller",
    "Observer",
    "DisturbanceBounds",
    "Loop",
    "Limits",
    "Reference",
    "EllipseReference",
    "PointReference",
    "LissajousReference",
    "ExpressionReference",
    "WaypointsReference",
    "Simulation",
    "Scenario",
    "Tuning",
    "Design",
    "load_design",
    "parse_design",
    "dump_design",
    "DISCRETISATIONS",
]

DISCRETISATIONS = ("euler", "exact")
OBJECTIVES = ("tracking", "bound", "balanced")
TUNED_GAINS = ("k1", "k2", "k3", "sigma_v", "sigma_omega", "zeta_v", "zeta_omega")
DISTURBANCES = ("none", "constant", "sinusoidal", "random")
REFERENCE_KINDS = ("ellipse", "point", "lissajous", "expression", "waypoints")


@dataclass(frozen=True)
class Vehicle:
    mass: float
    inertia: float


@dataclass(frozen=True)
class Controller:
    k1: float
    k2: float
    k3: float
    delta: tuple[float, float]


@dataclass(frozen=True)
class Observer:
    sigma_v: float
    sigma_omega: float
    zeta_v: float
    zeta_omega: float


@dataclass(frozen=True)
class DisturbanceBounds:
    fv_dot: float
    fomega_dot: float


@dataclass(frozen=True)
class Loop:
    rate_hz: float
    discretisation: str = "exact"
    max_coast: int = 0             # ticks the step coasts on its prediction before the safe command
    innovation_gate: float = 0.0   # m, a measurement this far from the estimate is refused; 0: off

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class Limits:
    thrust_min: float = -math.inf
    thrust_max: float = math.inf
    torque_max: float = math.inf


@dataclass(frozen=True)
class EllipseReference:
    """p_d = (dx cos(rx t), dy sin(ry t)) + center: dx, dy amplitudes (m), rx, ry angular
    rates (rad/s)."""

    kind: str
    dx: float
    dy: float
    rx: float
    ry: float
    center: tuple[float, float]


@dataclass(frozen=True)
class PointReference:
    """Hover at `position` (m)."""

    kind: str
    position: tuple[float, float]


@dataclass(frozen=True)
class LissajousReference:
    """p_d = (ax sin(wx t + φx), ay sin(wy t + φy)) + center; amplitude (m), frequency
    (rad/s), phase (rad)."""

    kind: str
    amplitude: tuple[float, float]
    frequency: tuple[float, float]
    phase: tuple[float, float] = (0.0, 0.0)
    center: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class ExpressionReference:
    """p_d = (x(t), y(t)), each a formula in t of the expression grammar (checked when the
    trajectory is built: the design stage does not parse formulas)."""

    kind: str
    x: str
    y: str


@dataclass(frozen=True)
class WaypointsReference:
    """Minimum-snap pieces through `points` (m) at `times` (s), or at times from the
    distances at `speed` (m/s); `closed` loops back to the first point; `stop`, one flag
    per point, rests there (velocity, acceleration and jerk zero: a corner kept)."""

    kind: str
    points: tuple[tuple[float, float], ...]
    times: tuple[float, ...] | None = None
    speed: float | None = None
    closed: bool = False
    stop: tuple[bool, ...] | None = None


Reference = (EllipseReference | PointReference | LissajousReference | ExpressionReference
             | WaypointsReference)


@dataclass(frozen=True)
class Simulation:
    duration: float = 400.0   # s, the paper's experiment
    steady_from: float = 100.0  # s, statistics over [steady_from, duration]
    substeps: int = 8         # RK4 steps of the plant per control period
    seed: int = 0
    max_saturated_fraction: float = 0.01  # of the steady-state ticks, for a flight to pass


@dataclass(frozen=True)
class Scenario:
    """Conditions of one simulated flight."""

    name: str = "nominal"
    disturbance: str = "none"             # none, constant, sinusoidal, random
    fv: tuple[float, float] = (0.0, 0.0)  # m/s², amplitude of f_v
    fomega: float = 0.0                   # rad/s², amplitude of f_ω
    fv_bias: tuple[float, float] = (0.0, 0.0)  # m/s², constant part of f_v
    fomega_bias: float = 0.0              # rad/s², constant part of f_ω
    frequency: float = 1.0                # rad/s (sinusoidal; highest one for random)
    noise_p: float = 0.0                  # m, standard deviation per sample
    noise_psi: float = 0.0                # rad
    noise_omega: float = 0.0              # rad/s
    delay: int = 0                        # whole samples of measurement delay
    p_offset: tuple[float, float] = (0.0, 0.0)  # initial position minus p_d(0), m
    psi0: float = 0.0                     # initial heading, rad
    v0: tuple[float, float] = (0.0, 0.0)  # initial velocity, m/s
    omega0: float = 0.0                   # initial yaw rate, rad/s
    mass: float | None = None             # true plant mass (default: the vehicle's)
    inertia: float | None = None          # true plant inertia
    loss: float = 0.0                     # probability that a measurement is lost
    loss_burst: float = 1.0               # mean length of a burst of losses, ticks (Gilbert-Elliott)
    outliers: float = 0.0                 # probability per tick of a position outlier
    outlier_m: float = 0.0                # m, its size (a random direction)
    heading_flip: float = 0.0             # probability per tick of a marker swap, psi + pi
    actuator_lag: tuple[float, float] = (0.0, 0.0)  # s, first-order time constants of T, tau
    jitter: float = 0.0                   # s, the sample taken δ off its tick, δ uniform in ±jitter/2

    @property
    def link_faults(self) -> bool:
        """Whether the link loses, corrupts or jitters the scenario's measurements."""
        return bool(self.loss or self.outliers or self.heading_flip or self.jitter)


NOMINAL = Scenario()


@dataclass(frozen=True)
class Tuning:
    """How `tune` searches: its budget, the winner's objective, the scenarios flown, the
    floors on the sampled loop's margins and the searched box (low, high) of each gain."""

    budget: int = 500                  # candidates
    objective: str = "tracking"        # tracking, bound or balanced
    scenarios: tuple[str, ...] = ("nominal", "experiment")
    noise_seeds: int = 3               # seeds a noisy scenario's RMSE is averaged over
    min_delay_margin: int = 2          # samples of measurement delay the loop must stand
    max_rate_fraction: float = 0.5     # of the design's rate: the highest lowest stable rate
    checks: int = 24                   # candidates given the sampled certificate, at most
    k1: tuple[float, float] = (0.2, 10.0)
    k2: tuple[float, float] = (0.2, 20.0)
    k3: tuple[float, float] = (0.5, 200.0)
    sigma_v: tuple[float, float] = (5.0, 150.0)
    sigma_omega: tuple[float, float] = (5.0, 150.0)
    zeta_v: tuple[float, float] = (0.002, 8.5)  # down to the paper's ζ_ω
    zeta_omega: tuple[float, float] = (0.002, 8.5)

    def box(self, name: str) -> tuple[float, float]:
        """The searched interval of a gain."""
        return getattr(self, name)


@dataclass(frozen=True)
class Design:
    vehicle: Vehicle
    controller: Controller
    observer: Observer
    disturbance_bounds: DisturbanceBounds
    loop: Loop
    reference: Reference
    limits: Limits = Limits()
    simulation: Simulation = Simulation()
    scenarios: tuple[Scenario, ...] = (NOMINAL,)
    tuning: Tuning = Tuning()
    source: str = "<memory>"

    def scenario(self, name: str) -> Scenario:
        """The named scenario of the design file ("nominal" always exists)."""
        for scenario in self.scenarios:
            if scenario.name == name:
                return scenario
        names = ", ".join(s.name for s in self.scenarios)
        raise DesignError(f"scenario = {shown(name)}: no such scenario in {self.source}; "
                          f"defined: {names}", parameter="scenario")

    @property
    def digest(self) -> str:
        """SHA-256 of the validated content (not of the file's bytes or path, nor of
        [tuning], which changes how gains are searched, not what a design flies)."""
        content = {k: v for k, v in dataclasses.asdict(self).items()
                   if k not in ("source", "tuning")}
        return hashlib.sha256(repr(sorted(content.items())).encode()).hexdigest()

    def replace(self, **sections: Any) -> "Design":
        """A copy with whole sections, or `section={key: value}` updates, replaced, and
        validated as the loader validates a file (DesignError naming the key)."""
        changes = {}
        for name, value in sections.items():
            if name not in {f.name for f in dataclasses.fields(self)} - {"source"}:
                raise DesignError(f"no section {shown(name)} to replace", parameter=name)
            current = getattr(self, name)
            try:
                changes[name] = (dataclasses.replace(current, **value) if isinstance(value, dict)
                                 else value)
            except TypeError as error:  # a key the section does not have
                raise DesignError(f"[{name}]: {error}", parameter=name) from None
        return parse_design(design_data(dataclasses.replace(self, **changes)), self.source)


# --- validation rules -------------------------------------------------------

Check = Callable[[Any], str | None]  # returns None when fine, else what is allowed
SHOWN = 60  # characters of a refused value quoted in a message


def shown(value: Any) -> str:
    """A refused value as the design file spells it (true/false for booleans, else its
    repr), cut to a readable length."""
    text = _spelled(value)
    return text if len(text) <= SHOWN else text[:SHOWN - 1] + "…"


def _spelled(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(map(_spelled, value)) + "]"
    return repr(value)


def check_argument(name: str, value: Any, rule: Check) -> None:
    """DesignError naming the argument `name` when `value` breaks `rule` (the command line
    puts its flag in the argument's place)."""
    problem = rule(value)
    if problem:
        raise DesignError(f"{name} = {shown(value)}: must be {problem}", parameter=name)


def _name(key: str) -> str:
    """A key or section name as written, or quoted when it is not a plain name."""
    return key if re.fullmatch(r"[\w.-]{1,60}", key) else shown(key)


def _finite(value: Any) -> bool:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer beyond the largest double
        return False


def number(low: float, high: float, unit: str = "", *, open_low: bool = False,
           open_high: bool = False) -> Check:
    """A finite number in an interval (closed at each end unless said otherwise)."""
    left, right = ("(" if open_low else "["), (")" if open_high else "]")
    allowed = f"a finite number in {left}{low:g}, {high:g}{right}" + (f" {unit}" if unit else "")

    def check(value: Any) -> str | None:
        if not _finite(value):
            return allowed
        if value < low or value > high or (open_low and value == low) or (open_high and value == high):
            return allowed
        return None

    check.allowed = allowed  # type: ignore[attr-defined]
    check.bounds = (low, high)  # type: ignore[attr-defined]
    return check


def integer(low: int, high: int) -> Check:
    """A whole number in [low, high]."""
    allowed = f"a whole number in [{low}, {high}]"

    def check(value: Any) -> str | None:
        ok = isinstance(value, int) and not isinstance(value, bool) and low <= value <= high
        return None if ok else allowed

    check.integer = True  # type: ignore[attr-defined]
    check.allowed = allowed  # type: ignore[attr-defined]
    check.bounds = (low, high)  # type: ignore[attr-defined]
    return check


def _each(element: Check) -> str:
    """What `element` (a `number`) allows of one number of a list: "in [a, b] unit"."""
    return element.allowed.removeprefix("a finite number ")  # type: ignore[attr-defined]


def pair(element: Check) -> Check:
    """A list of two numbers, each passing `element`."""
    allowed = f"a list of 2 numbers, each {_each(element)}"

    def check(value: Any) -> str | None:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            return allowed
        return allowed if any(map(element, value)) else None

    check.allowed = allowed  # type: ignore[attr-defined]
    check.element = element  # type: ignore[attr-defined]
    return check


def one_of(*choices: str) -> Check:
    allowed = "one of " + ", ".join(f'"{c}"' for c in choices)

    def check(value: Any) -> str | None:
        return None if isinstance(value, str) and value in choices else allowed

    check.allowed = allowed  # type: ignore[attr-defined]
    return check


def text() -> Check:
    allowed = "a non-empty string"

    def check(value: Any) -> str | None:
        return None if isinstance(value, str) and value.strip() else allowed

    check.allowed = allowed  # type: ignore[attr-defined]
    return check


def names(pattern: re.Pattern, maximum: int) -> Check:
    """A list of 1 to `maximum` distinct names, each matching `pattern`."""
    allowed = f"a list of 1 to {maximum} distinct names of letters, digits, _ or -"

    def check(value: Any) -> str | None:
        ok = (isinstance(value, list) and 1 <= len(value) <= maximum and len(set(value)) ==
              len(value) and all(isinstance(v, str) and pattern.fullmatch(v) for v in value))
        return None if ok else allowed

    check.allowed = allowed  # type: ignore[attr-defined]
    return check


def boolean() -> Check:
    allowed = "true or false"

    def check(value: Any) -> str | None:
        return None if isinstance(value, bool) else allowed

    check.allowed = allowed  # type: ignore[attr-defined]
    return check


def booleans(maximum: int) -> Check:
    """A list of 1 to `maximum` flags, each true or false."""
    allowed = f"a list of 1 to {maximum} entries, each true or false"

    def check(value: Any) -> str | None:
        ok = isinstance(value, list) and 1 <= len(value) <= maximum and \
            all(isinstance(v, bool) for v in value)
        return None if ok else allowed

    check.allowed = allowed  # type: ignore[attr-defined]
    return check


def points(minimum: int, maximum: int, element: Check) -> Check:
    """A list of `minimum` to `maximum` [x, y] pairs, each number passing `element`."""
    allowed = f"a list of {minimum} to {maximum} [x, y] pairs, each number {_each(element)}"

    def check(value: Any) -> str | None:
        if not isinstance(value, list) or not minimum <= len(value) <= maximum:
            return allowed
        return allowed if any(pair(element)(v) for v in value) else None

    check.allowed = allowed  # type: ignore[attr-defined]
    return check


def increasing(element: Check) -> Check:
    """A list of numbers passing `element`, each greater than the one before."""
    allowed = f"a list of numbers {_each(element)}, strictly increasing"

    def check(value: Any) -> str | None:
        if not isinstance(value, list) or not value or any(map(element, value)):
            return allowed
        return None if all(a < b for a, b in zip(value, value[1:])) else allowed

    check.allowed = allowed  # type: ignore[attr-defined]
    return check


def delta_pair(component: Check, clearance: float) -> Check:
    """δ: a pair of `component`s whose first is not within `clearance` of 0 (the law
    divides by δ1)."""
    components = pair(component)
    allowed = f"{components.allowed}, delta[0] not within {clearance:g} of 0"  # type: ignore

    def check(value: Any) -> str | None:
        return allowed if components(value) or abs(value[0]) < clearance else None

    check.allowed = allowed  # type: ignore[attr-defined]
    return check

# The ranges.
MASS = number(1e-3, 1e4, "kg")
INERTIA = number(1e-6, 1e4, "kg m²")
GAIN = number(1e-3, 1e4)                # k1, k2, k3
OFFSET = number(-10.0, 10.0, "m")       # the components of δ
SIGMA = number(1e-2, 1e4, "1/s")
ZETA = number(1e-4, 9.0, open_high=True)  # Theorem 2: C(ζ) is Hurwitz iff 0 < ζ < 9
DERIVATIVE_BOUND = number(0.0, 1e6)     # bounds on |ḟ_v| (m/s³), |ḟ_ω| (rad/s³)
RATE = number(0.1, 2000.0, "Hz")   # compare flies 2 kHz; verify's sampled-loop analysis
                                    # grows with the rate (8 s at 2 kHz on 2 cores)
FORCE = number(-1e6, 1e6, "N")
TORQUE = number(1e-6, 1e6, "N m")
LENGTH = number(-1e4, 1e4, "m")
ANGULAR_RATE = number(-100.0, 100.0, "rad/s")
DURATION = number(0.0, 1e6, "s", open_low=True)  # and at least MIN_TICKS control periods
SUBSTEPS = integer(1, 64)               # the RK4 plant is unrolled: compile time grows fast
SEED = integer(0, 2**63 - 1)
ACCELERATION = number(-1e3, 1e3)        # m/s² of f_v, rad/s² of f_ω
FREQUENCY = number(1e-6, 1e3, "rad/s")
NOISE_LENGTH = number(0.0, 1e3)         # standard deviation per sample: m of p, rad/s of ω
NOISE_ANGLE = number(0.0, 10.0, "rad")
DELAY = integer(0, 1000)                # samples
PROBABILITY = number(0.0, 1.0, open_high=True)
BURST = number(1.0, 1e4, "ticks")
TIME_CONSTANT = number(0.0, 10.0, "s")
JITTER = number(0.0, 1.0, "s")         # and below one period: checked with the rate
COAST = integer(0, 10_000)              # ticks
GATE = number(0.0, 1e3, "m")
ANGLE = number(-1e3, 1e3, "rad")
SPEED = number(-1e3, 1e3)               # m/s of v0, rad/s of ω0
SCENARIO_NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")  # a scenario name is a folder name
BUDGET = integer(4, 10_000)             # candidates: about 0.03 s each on 2 cores

SCHEMA: dict[str, tuple[type, dict[str, Check], frozenset[str]]] = {
    # section: (dataclass, key -> check, optional keys)
    "vehicle": (Vehicle, {"mass": MASS, "inertia": INERTIA}, frozenset()),
    "controller": (Controller, {"k1": GAIN, "k2": GAIN, "k3": GAIN, "delta": delta_pair(OFFSET, 1e-3)},
                   frozenset()),
    "observer": (Observer, {"sigma_v": SIGMA, "sigma_omega": SIGMA, "zeta_v": ZETA,
                            "zeta_omega": ZETA}, frozenset()),
    "disturbance_bounds": (DisturbanceBounds, {"fv_dot": DERIVATIVE_BOUND,
                                               "fomega_dot": DERIVATIVE_BOUND}, frozenset()),
    "loop": (Loop, {"rate_hz": RATE, "discretisation": one_of(*DISCRETISATIONS),
                    "max_coast": COAST, "innovation_gate": GATE},
             frozenset({"discretisation", "max_coast", "innovation_gate"})),
    "limits": (Limits, {"thrust_min": FORCE, "thrust_max": FORCE, "torque_max": TORQUE},
               frozenset({"thrust_min", "thrust_max", "torque_max"})),
    "reference": (EllipseReference, {}, frozenset()),  # by kind: REFERENCE_SCHEMAS
    "simulation": (Simulation, {"duration": DURATION, "steady_from": number(0.0, 1e6, "s"),
                                "substeps": SUBSTEPS, "seed": SEED,
                                "max_saturated_fraction": number(0.0, 1.0)},
                   frozenset({"duration", "steady_from", "substeps", "seed",
                              "max_saturated_fraction"})),
    "tuning": (Tuning, {"budget": BUDGET, "objective": one_of(*OBJECTIVES),
                        "scenarios": names(SCENARIO_NAME, 8), "noise_seeds": integer(1, 16),
                        "min_delay_margin": integer(0, 64),
                        "max_rate_fraction": number(0.0, 1.0, open_low=True),
                        "checks": integer(1, 1000),
                        **{g: pair(r) for g, r in zip(TUNED_GAINS, (GAIN, GAIN, GAIN, SIGMA, SIGMA,
                                                                     ZETA, ZETA))}},
               frozenset({"budget", "objective", "scenarios", "noise_seeds", "min_delay_margin",
                          "max_rate_fraction", "checks", *TUNED_GAINS})),
}
SCENARIO_KEYS: dict[str, Check] = {
    "disturbance": one_of(*DISTURBANCES), "fv": pair(ACCELERATION), "fomega": ACCELERATION,
    "frequency": FREQUENCY, "fv_bias": pair(ACCELERATION), "fomega_bias": ACCELERATION,
    "noise_p": NOISE_LENGTH, "noise_psi": NOISE_ANGLE, "noise_omega": NOISE_LENGTH,
    "delay": DELAY, "p_offset": pair(LENGTH), "psi0": ANGLE, "v0": pair(SPEED),
    "omega0": SPEED, "mass": MASS, "inertia": INERTIA, "loss": PROBABILITY,
    "loss_burst": BURST, "outliers": PROBABILITY, "outlier_m": NOISE_LENGTH,
    "heading_flip": PROBABILITY, "actuator_lag": pair(TIME_CONSTANT), "jitter": JITTER,
}
SCHEMA["scenario"] = (Scenario, SCENARIO_KEYS, frozenset(SCENARIO_KEYS))
OPTIONAL_SECTIONS = frozenset({"limits", "simulation", "tuning", "scenario"})
MIN_TICKS = 2  # a flight of fewer control periods has no statistics
MAX_TICKS = 10**7  # control periods of one flight: 2.6 days at 45 Hz, 83 min at 2 kHz


def ticks_problem(ticks: float, rate_hz: float) -> str | None:
    """None when a flight of `ticks` control periods at `rate_hz` is MIN_TICKS to MAX_TICKS
    of them, else what it is and what is allowed."""
    if MIN_TICKS <= ticks <= MAX_TICKS:
        return None
    return (f"is {ticks:.6g} control period(s) at {rate_hz:g} Hz; must be {MIN_TICKS} to "
            f"{MAX_TICKS:.0e} ({MIN_TICKS / rate_hz:g} s to {MAX_TICKS / rate_hz:g} s)")


KIND = one_of(*REFERENCE_KINDS)
FREQUENCIES = number(0.0, 100.0, "rad/s")
TIME = number(0.0, 1e6, "s")
SPEED_ALONG = number(0.0, 1e3, "m/s", open_low=True)
MAX_WAYPOINTS = 1000  # the minimum-snap pieces are one sparse linear system
# [reference] by kind: (dataclass, key -> check, optional keys)
REFERENCE_SCHEMAS: dict[str, tuple[type, dict[str, Check], frozenset[str]]] = {
    "ellipse": (EllipseReference, {"kind": KIND, "dx": LENGTH, "dy": LENGTH, "rx": ANGULAR_RATE,
                                   "ry": ANGULAR_RATE, "center": pair(LENGTH)}, frozenset()),
    "point": (PointReference, {"kind": KIND, "position": pair(LENGTH)}, frozenset()),
    "lissajous": (LissajousReference, {"kind": KIND, "amplitude": pair(LENGTH),
                                       "frequency": pair(FREQUENCIES), "phase": pair(ANGLE),
                                       "center": pair(LENGTH)}, frozenset({"phase", "center"})),
    "expression": (ExpressionReference, {"kind": KIND, "x": text(), "y": text()}, frozenset()),
    "waypoints": (WaypointsReference, {"kind": KIND, "points": points(2, MAX_WAYPOINTS, LENGTH),
                                       "times": increasing(TIME), "speed": SPEED_ALONG,
                                       "closed": boolean(), "stop": booleans(MAX_WAYPOINTS)},
                  frozenset({"times", "speed", "closed", "stop"})),
}


def ranges() -> list[tuple[str, str]]:
    """Every key of the design file with what it allows (the README's table)."""
    rows = []
    for section, (_, checks, _) in SCHEMA.items():
        if section == "reference":
            rows.append(("[reference] kind", KIND.allowed))  # type: ignore[attr-defined]
            rows += [(f'[reference] {key} (kind = "{kind}")', check.allowed)  # type: ignore
                     for kind, (_, keys, _) in REFERENCE_SCHEMAS.items()
                     for key, check in keys.items() if key != "kind"]
            continue
        name = "scenario.NAME" if section == "scenario" else section
        rows += [(f"[{name}] {key}", check.allowed)  # type: ignore[attr-defined]
                 for key, check in checks.items()]
    return rows


def _section(where: str, name: str, table: Any, schema: str | None = None,
             extra: dict[str, Any] | None = None) -> Any:
    cls, checks, optional = REFERENCE_SCHEMAS.get(schema) or SCHEMA[schema or name]
    if not isinstance(table, dict):
        raise DesignError(f"{where}: [{name}] must be a table, found {shown(table)}")
    for key in table:
        if key not in checks:
            raise DesignError(f"{where}: unknown key [{name}] {_name(key)}; allowed: "
                              f"{', '.join(checks)}")
    values = {}
    for key, check in checks.items():
        if key not in table:
            if key in optional:
                continue
            raise DesignError(f"{where}: missing key [{name}] {key}")
        value = table[key]
        problem = check(value)
        if problem:
            raise DesignError(f"{where}: [{name}] {key} = {shown(value)}: must be {problem}")
        if isinstance(value, list):
            value = tuple(value) if value and all(isinstance(v, bool) for v in value) else \
                _floats(value)
        elif _finite(value) and not getattr(check, "integer", False):
            value = float(value)
        values[key] = value
    return cls(**values, **(extra or {}))


def _floats(value: list) -> tuple:
    """A TOML list (of numbers, or of lists of numbers) as nested tuples of floats."""
    return tuple(_floats(v) if isinstance(v, list) else v if isinstance(v, str) else float(v)
                 for v in value)


def _reference(where: str, table: Any) -> Reference:
    """[reference]: the keys of its kind; waypoints with times or speed, not both."""
    if not isinstance(table, dict):
        raise DesignError(f"{where}: [reference] must be a table, found {shown(table)}")
    if "kind" not in table:
        raise DesignError(f"{where}: missing key [reference] kind")
    kind = table["kind"]
    if KIND(kind):
        raise DesignError(f"{where}: [reference] kind = {shown(kind)}: must be {KIND(kind)}")
    _, checks, _ = REFERENCE_SCHEMAS[kind]
    for key in table:
        if key not in checks:
            raise DesignError(f"{where}: unknown key [reference] {_name(key)} for kind = \"{kind}\"; "
                              f"allowed: {', '.join(checks)}")
    reference = _section(where, "reference", table, kind)
    if isinstance(reference, WaypointsReference):
        _check_waypoints(where, reference)
    return reference


def _check_waypoints(where: str, ref: WaypointsReference) -> None:
    if ref.times is not None and ref.speed is not None:
        raise DesignError(f"{where}: [reference] kind = \"waypoints\" takes times or speed, "
                          "not both")
    if ref.times is None and ref.speed is None:
        raise DesignError(f"{where}: [reference] kind = \"waypoints\" needs times (s, at each "
                          "point) or speed (m/s along the legs)")
    legs = len(ref.points) - (0 if ref.closed else 1)
    if ref.times is not None and len(ref.times) != legs + 1:
        closing = " (closed: one more, the return to the first point)" if ref.closed else ""
        raise DesignError(f"{where}: [reference] times = {list(ref.times)!r}: must have "
                          f"{legs + 1} entries for {len(ref.points)} points{closing}")
    if ref.stop is not None and len(ref.stop) != len(ref.points):
        raise DesignError(f"{where}: [reference] stop = {shown(ref.stop)}: must "
                          f"have one entry (true or false) for each of the {len(ref.points)} points")
    ends = list(zip(ref.points, ref.points[1:] + ((ref.points[0],) if ref.closed else ())))
    if ref.speed is not None and any(a == b for a, b in ends):
        raise DesignError(f"{where}: [reference] points = {[list(p) for p in ref.points]!r}: "
                          "with speed, consecutive points must differ (a leg of zero length "
                          "has no time)")


def _check_box(where: str, tuning: Tuning) -> None:
    """Each gain's searched interval is [low, high] with low below high."""
    for name in TUNED_GAINS:
        low, high = tuning.box(name)
        if not low < high:
            raise DesignError(f"{where}: [tuning] {name} = {[low, high]!r}: must be [low, high] "
                              "with low below high")


def _scenarios(where: str, tables: Any) -> tuple[Scenario, ...]:
    if not isinstance(tables, dict) or not all(isinstance(t, dict) for t in tables.values()):
        raise DesignError(f"{where}: [scenario] must hold named tables such as [scenario.nominal]")
    for name in tables:
        if not SCENARIO_NAME.fullmatch(name):
            raise DesignError(f"{where}: scenario name {shown(name)}: must be 1 to 64 letters, "
                              "digits, _ or -")
    named = {name: _section(where, f"scenario.{name}", table, "scenario", {"name": name})
             for name, table in tables.items()}
    named.setdefault("nominal", NOMINAL)
    return tuple(named.values())


def parse_design(data: dict[str, Any], source: str = "<memory>") -> Design:
    """Validate a parsed TOML document into a :class:`Design`."""
    for name in data:
        if name not in SCHEMA:
            raise DesignError(f"{source}: unknown section [{_name(name)}]; allowed: "
                              f"{', '.join(SCHEMA)}")
    for name in SCHEMA:
        if name not in data and name not in OPTIONAL_SECTIONS:
            raise DesignError(f"{source}: missing section [{name}]")
    sections = {name: _section(source, name, table) for name, table in data.items()
                if name not in ("scenario", "reference")}
    sections["reference"] = _reference(source, data["reference"])
    if "scenario" in data:
        sections["scenarios"] = _scenarios(source, data["scenario"])
    limits = sections.get("limits", Limits())
    if limits.thrust_min >= limits.thrust_max:
        raise DesignError(f"{source}: [limits] thrust_min = {limits.thrust_min:g} must be below "
                          f"thrust_max = {limits.thrust_max:g}")
    _check_box(source, sections.get("tuning", Tuning()))
    design = Design(**sections, source=source)
    _check_link(design)
    problem = ticks_problem(design.simulation.duration * design.loop.rate_hz, design.loop.rate_hz)
    if problem:
        raise DesignError(f"{source}: [simulation] duration = {design.simulation.duration:g} s: "
                          f"{problem}")
    return design


def _check_link(design: Design) -> None:
    """A gate needs coasting (a refused measurement is a missing one, and the gate is lifted
    after max_coast of them); jitter must stay below one period."""
    loop = design.loop
    if loop.innovation_gate > 0 and loop.max_coast == 0:
        raise DesignError(f"{design.source}: [loop] innovation_gate = {loop.innovation_gate:g} "
                          "needs max_coast of at least 1 (a gated measurement is a missing one)")
    for s in design.scenarios:
        if s.loss > s.loss_burst / (1 + s.loss_burst):
            raise DesignError(f"{design.source}: [scenario.{s.name}] loss = {s.loss:g}: with "
                              f"loss_burst = {s.loss_burst:g} at most {s.loss_burst / (1 + s.loss_burst):.6g}"
                              " (gaps between bursts of at least one tick)")
        if s.jitter >= loop.period:
            raise DesignError(f"{design.source}: [scenario.{s.name}] jitter = {s.jitter:g}: must "
                              f"be below one period ({loop.period:g} s at {loop.rate_hz:g} Hz)")


def _table_data(obj: Any, skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """The keys of a section as the design file holds them (defaults left out)."""
    table = {}
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        optional = field.default is not dataclasses.MISSING
        if field.name in skip or value is None or (optional and value == field.default):
            continue
        table[field.name] = _lists(value)
    return table


def _lists(value: Any) -> Any:
    """Tuples (of tuples) as the lists of a TOML document."""
    return [_lists(v) for v in value] if isinstance(value, tuple) else value


def design_data(design: Design) -> dict[str, Any]:
    """The design as the parsed TOML document that :func:`parse_design` validates."""
    data = {name: _table_data(getattr(design, name)) for name in SCHEMA if name != "scenario"}
    data["scenario"] = {s.name: _table_data(s, skip=("name",)) for s in design.scenarios}
    return data


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


def dump_design(design: Design, comment: str = "") -> str:
    """TOML text that :func:`parse_design` reads back into an equal design."""
    lines = [f"# {line}" for line in comment.splitlines()] + ([""] if comment else [])
    data = design_data(design)
    scenarios = data.pop("scenario")
    tables = [(name, table) for name, table in data.items()]
    tables += [(f"scenario.{name}", table) for name, table in scenarios.items()]
    for header, table in tables:
        if header == "tuning" and not table:  # every default: no section
            continue
        lines += [f"[{header}]", *(f"{k} = {_toml_value(v)}" for k, v in table.items()), ""]
    return "\n".join(lines)


def load_design(path: str | Path) -> Design:
    """Read and validate a design file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DesignError(f"{path}: no such design file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise DesignError(f"{path}: cannot be read ({error})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise DesignError(f"{path}: not valid TOML ({error})") from None
    return parse_design(data, source=str(path))
