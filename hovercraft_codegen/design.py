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

__all__ = [
    "DesignError",
    "Vehicle",
    "Controller",
    "Observer",
    "DisturbanceBounds",
    "Loop",
    "Limits",
    "Reference",
    "Design",
    "load_design",
    "parse_design",
    "DISCRETISATIONS",
]

DISCRETISATIONS = ("euler", "exact")
REFERENCE_KINDS = ("ellipse",)


class DesignError(ValueError):
    """A design file that cannot be used; the message is one line for the user."""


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
class Reference:
    kind: str
    dx: float
    dy: float
    rx: float
    ry: float
    center: tuple[float, float]


@dataclass(frozen=True)
class Design:
    vehicle: Vehicle
    controller: Controller
    observer: Observer
    disturbance_bounds: DisturbanceBounds
    loop: Loop
    reference: Reference
    limits: Limits = Limits()
    source: str = "<memory>"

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
    "reference": (Reference, {"kind": one_of(*REFERENCE_KINDS), "dx": ANY, "dy": ANY,
                              "rx": ANY, "ry": ANY, "center": pair(ANY)}, frozenset()),
}
OPTIONAL_SECTIONS = frozenset({"limits"})


def _check_delta(value: Any) -> str | None:
    problem = pair(ANY)(value)
    if problem:
        return problem
    return "a list of 2 finite numbers with delta[0] != 0" if value[0] == 0 else None


def _section(where: str, name: str, table: Any) -> Any:
    cls, checks, optional = SCHEMA[name]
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
        values[key] = tuple(float(v) for v in value) if isinstance(value, list) else (
            float(value) if _finite(value) else value)
    return cls(**values)


def parse_design(data: dict[str, Any], source: str = "<memory>") -> Design:
    """Validate a parsed TOML document into a :class:`Design`."""
    for name in data:
        if name not in SCHEMA:
            raise DesignError(f"{source}: unknown section [{name}]; allowed: {', '.join(SCHEMA)}")
    for name in SCHEMA:
        if name not in data and name not in OPTIONAL_SECTIONS:
            raise DesignError(f"{source}: missing section [{name}]")
    sections = {name: _section(source, name, table) for name, table in data.items()}
    limits = sections.get("limits", Limits())
    if limits.thrust_min >= limits.thrust_max:
        raise DesignError(f"{source}: [limits] thrust_min = {limits.thrust_min:g} must be below "
                          f"thrust_max = {limits.thrust_max:g}")
    return Design(**sections, source=source)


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
