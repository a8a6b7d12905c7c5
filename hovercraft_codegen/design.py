"""Design file: load a TOML design into a frozen, validated configuration.

Every check happens here, at the boundary; a bad file raises :class:`DesignError`
with one line naming the key, the value found and what is allowed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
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
    "Design",
    "load_design",
    "parse_design",
    "dump_design",
    "DISCRETISATIONS",
]

DISCRETISATIONS = ("euler", "exact")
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
    distances at `speed` (m/s); `closed` loops back to the first point."""

    kind: str
    points: tuple[tuple[float, float], ...]
    times: tuple[float, ...] | None = None
    speed: float | None = None
    closed: bool = False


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


NOMINAL = Scenario()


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
    source: str = "<memory>"

    def scenario(self, name: str) -> Scenario:
        """The named scenario of the design file ("nominal" always exists)."""
        for scenario in self.scenarios:
            if scenario.name == name:
                return scenario
        names = ", ".join(s.name for s in self.scenarios)
        raise DesignError(f"{self.source}: no scenario {name!r}; defined: {names}")

    @property
    def digest(self) -> str:
        """SHA-256 of the validated content (not of the file's bytes or path)."""
        content = {k: v for k, v in dataclasses.asdict(self).items() if k != "source"}
        return hashlib.sha256(repr(sorted(content.items())).encode()).hexdigest()

    def replace(self, **sections: Any) -> "Design":
        """A copy with whole sections, or `section={key: value}` updates, replaced."""
        changes = {}
        for name, value in sections.items():
            current = getattr(self, name)
            changes[name] = dataclasses.replace(current, **value) if isinstance(value, dict) else value
        return dataclasses.replace(self, **changes)


# --- validation rules -------------------------------------------------------

Check = Callable[[Any], str | None]  # returns None when fine, else what is allowed


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def number(low: float = -math.inf, high: float = math.inf, *, open_low: bool = True,
           open_high: bool = True, nonzero: bool = False) -> Check:
    """A finite number in an interval (open or closed at each end)."""
    left, right = ("(" if open_low else "["), (")" if open_high else "]")
    allowed = f"a finite number in {left}{low:g}, {high:g}{right}" + (", not 0" if nonzero else "")

    def check(value: Any) -> str | None:
        if not _finite(value):
            return allowed
        if value < low or value > high or (open_low and value == low) or (open_high and value == high):
            return allowed
        if nonzero and value == 0:
            return allowed
        return None

    return check


def integer(low: int) -> Check:
    """A whole number ≥ low."""

    def check(value: Any) -> str | None:
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= low
        return None if ok else f"a whole number ≥ {low}"

    check.integer = True  # type: ignore[attr-defined]
    return check


def pair(element: Check) -> Check:
    """A list of two numbers, each passing `element`."""

    def check(value: Any) -> str | None:
        if not isinstance(value, list) or len(value) != 2:
            return "a list of 2 numbers"
        return next((f"a list of 2 numbers, each {e}" for e in map(element, value) if e), None)

    return check


def one_of(*choices: str) -> Check:
    def check(value: Any) -> str | None:
        return None if value in choices else "one of " + ", ".join(f'"{c}"' for c in choices)

    return check


def text() -> Check:
    def check(value: Any) -> str | None:
        return None if isinstance(value, str) and value.strip() else "a non-empty string"

    return check


def boolean() -> Check:
    def check(value: Any) -> str | None:
        return None if isinstance(value, bool) else "true or false"

    return check


def points(minimum: int) -> Check:
    """A list of at least `minimum` [x, y] pairs of finite numbers."""
    allowed = f"a list of at least {minimum} [x, y] pairs of finite numbers"

    def check(value: Any) -> str | None:
        if not isinstance(value, list) or len(value) < minimum:
            return allowed
        return allowed if any(pair(ANY)(v) for v in value) else None

    return check


def increasing() -> Check:
    """A list of finite numbers, each greater than the one before."""
    allowed = "a list of finite numbers, strictly increasing"

    def check(value: Any) -> str | None:
        if not isinstance(value, list) or not value or not all(map(_finite, value)):
            return allowed
        return None if all(a < b for a, b in zip(value, value[1:])) else allowed

    return check


POSITIVE = number(0.0)
ANY = number()
NONNEGATIVE = number(0.0, open_low=False)

SCHEMA: dict[str, tuple[type, dict[str, Check], frozenset[str]]] = {
    # section: (dataclass, key -> check, optional keys)
    "vehicle": (Vehicle, {"mass": POSITIVE, "inertia": POSITIVE}, frozenset()),
    "controller": (Controller, {"k1": POSITIVE, "k2": POSITIVE, "k3": POSITIVE, "delta": None},
                   frozenset()),
    "observer": (Observer, {"sigma_v": POSITIVE, "sigma_omega": POSITIVE,
                            "zeta_v": number(0.0, 9.0), "zeta_omega": number(0.0, 9.0)}, frozenset()),
    "disturbance_bounds": (DisturbanceBounds, {"fv_dot": NONNEGATIVE, "fomega_dot": NONNEGATIVE},
                           frozenset()),
    "loop": (Loop, {"rate_hz": POSITIVE, "discretisation": one_of(*DISCRETISATIONS)},
             frozenset({"discretisation"})),
    "limits": (Limits, {"thrust_min": ANY, "thrust_max": ANY, "torque_max": POSITIVE},
               frozenset({"thrust_min", "thrust_max", "torque_max"})),
    "reference": (EllipseReference, {}, frozenset()),  # by kind: REFERENCE_SCHEMAS
    "simulation": (Simulation, {"duration": POSITIVE, "steady_from": NONNEGATIVE,
                                "substeps": integer(1), "seed": integer(0),
                                "max_saturated_fraction": number(0.0, 1.0, open_low=False,
                                                                 open_high=False)},
                   frozenset({"duration", "steady_from", "substeps", "seed",
                              "max_saturated_fraction"})),
}
SCENARIO_KEYS: dict[str, Check] = {
    "disturbance": one_of(*DISTURBANCES), "fv": pair(ANY), "fomega": ANY, "frequency": POSITIVE,
    "fv_bias": pair(ANY), "fomega_bias": ANY,
    "noise_p": NONNEGATIVE, "noise_psi": NONNEGATIVE, "noise_omega": NONNEGATIVE,
    "delay": integer(0), "p_offset": pair(ANY), "psi0": ANY, "v0": pair(ANY), "omega0": ANY,
    "mass": POSITIVE, "inertia": POSITIVE,
}
SCHEMA["scenario"] = (Scenario, SCENARIO_KEYS, frozenset(SCENARIO_KEYS))
OPTIONAL_SECTIONS = frozenset({"limits", "simulation", "scenario"})
KIND = one_of(*REFERENCE_KINDS)
# [reference] by kind: (dataclass, key -> check, optional keys)
REFERENCE_SCHEMAS: dict[str, tuple[type, dict[str, Check], frozenset[str]]] = {
    "ellipse": (EllipseReference, {"kind": KIND, "dx": ANY, "dy": ANY, "rx": ANY, "ry": ANY,
                                   "center": pair(ANY)}, frozenset()),
    "point": (PointReference, {"kind": KIND, "position": pair(ANY)}, frozenset()),
    "lissajous": (LissajousReference, {"kind": KIND, "amplitude": pair(ANY),
                                       "frequency": pair(NONNEGATIVE), "phase": pair(ANY),
                                       "center": pair(ANY)}, frozenset({"phase", "center"})),
    "expression": (ExpressionReference, {"kind": KIND, "x": text(), "y": text()}, frozenset()),
    "waypoints": (WaypointsReference, {"kind": KIND, "points": points(2), "times": increasing(),
                                       "speed": POSITIVE, "closed": boolean()},
                  frozenset({"times", "speed", "closed"})),
}


def _check_delta(value: Any) -> str | None:
    problem = pair(ANY)(value)
    if problem:
        return problem
    return "a list of 2 finite numbers with delta[0] != 0" if value[0] == 0 else None


def _section(where: str, name: str, table: Any, schema: str | None = None,
             extra: dict[str, Any] | None = None) -> Any:
    cls, checks, optional = REFERENCE_SCHEMAS.get(schema) or SCHEMA[schema or name]
    if not isinstance(table, dict):
        raise DesignError(f"{where}: [{name}] must be a table, found {table!r}")
    for key in table:
        if key not in checks:
            raise DesignError(f"{where}: unknown key [{name}] {key}; allowed: {', '.join(checks)}")
    values = {}
    for key, check in checks.items():
        if key not in table:
            if key in optional:
                continue
            raise DesignError(f"{where}: missing key [{name}] {key}")
        value = table[key]
        problem = (check or _check_delta)(value)
        if problem:
            raise DesignError(f"{where}: [{name}] {key} = {value!r}: must be {problem}")
        if isinstance(value, list):
            value = _floats(value)
        elif _finite(value) and not getattr(check, "integer", False):
            value = float(value)
        values[key] = value
    return cls(**values, **(extra or {}))


def _floats(value: list) -> tuple:
    """A TOML list (of numbers, or of lists of numbers) as nested tuples of floats."""
    return tuple(_floats(v) if isinstance(v, list) else float(v) for v in value)


def _reference(where: str, table: Any) -> Reference:
    """[reference]: the keys of its kind; waypoints with times or speed, not both."""
    if not isinstance(table, dict):
        raise DesignError(f"{where}: [reference] must be a table, found {table!r}")
    if "kind" not in table:
        raise DesignError(f"{where}: missing key [reference] kind")
    kind = table["kind"]
    if KIND(kind):
        raise DesignError(f"{where}: [reference] kind = {kind!r}: must be {KIND(kind)}")
    _, checks, _ = REFERENCE_SCHEMAS[kind]
    for key in table:
        if key not in checks:
            raise DesignError(f"{where}: unknown key [reference] {key} for kind = \"{kind}\"; "
                              f"allowed: {', '.join(checks)}")
    reference = _section(where, "reference", table, kind)
    if isinstance(reference, WaypointsReference):
        _check_waypoints(where, reference)
    return reference


def _check_waypoints(where: str, ref: WaypointsReference) -> None:
    if (ref.times is None) == (ref.speed is None):
        raise DesignError(f"{where}: [reference] kind = \"waypoints\" needs either times or "
                          "speed (not both)")
    legs = len(ref.points) - (0 if ref.closed else 1)
    if ref.times is not None and len(ref.times) != legs + 1:
        closing = " (closed: one more, the return to the first point)" if ref.closed else ""
        raise DesignError(f"{where}: [reference] times = {list(ref.times)!r}: must have "
                          f"{legs + 1} entries for {len(ref.points)} points{closing}")
    ends = list(zip(ref.points, ref.points[1:] + ((ref.points[0],) if ref.closed else ())))
    if ref.speed is not None and any(a == b for a, b in ends):
        raise DesignError(f"{where}: [reference] points = {[list(p) for p in ref.points]!r}: "
                          "with speed, consecutive points must differ (a leg of zero length "
                          "has no time)")


def _scenarios(where: str, tables: Any) -> tuple[Scenario, ...]:
    if not isinstance(tables, dict) or not all(isinstance(t, dict) for t in tables.values()):
        raise DesignError(f"{where}: [scenario] must hold named tables such as [scenario.nominal]")
    named = {name: _section(where, f"scenario.{name}", table, "scenario", {"name": name})
             for name, table in tables.items()}
    named.setdefault("nominal", NOMINAL)
    return tuple(named.values())


def parse_design(data: dict[str, Any], source: str = "<memory>") -> Design:
    """Validate a parsed TOML document into a :class:`Design`."""
    for name in data:
        if name not in SCHEMA:
            raise DesignError(f"{source}: unknown section [{name}]; allowed: {', '.join(SCHEMA)}")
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
    return Design(**sections, source=source)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return "inf" if value == math.inf else "-inf" if value == -math.inf else repr(value)
    return repr(value)


def _toml_table(header: str, obj: Any, skip: tuple[str, ...] = ()) -> list[str]:
    lines = [f"[{header}]"]
    defaults = {f.name: f.default for f in dataclasses.fields(obj)}
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        optional = field.default is not dataclasses.MISSING
        if field.name in skip or value is None or (optional and value == defaults[field.name]):
            continue
        lines.append(f"{field.name} = {_toml_value(value)}")
    return lines + [""]


def dump_design(design: Design, comment: str = "") -> str:
    """TOML text that :func:`parse_design` reads back into an equal design."""
    lines = [f"# {line}" for line in comment.splitlines()] + ([""] if comment else [])
    for name in SCHEMA:
        if name != "scenario" and hasattr(design, name):
            lines += _toml_table(name, getattr(design, name))
    for scenario in design.scenarios:
        lines += _toml_table(f"scenario.{scenario.name}", scenario, skip=("name",))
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
