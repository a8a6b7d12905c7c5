"""The sections of a design file: frozen dataclasses whose fields carry their rules.

Each key is a field; its metadata is a :class:`Key` (the rule, the unit and a one-line
meaning), so the loader, the reference tables and `init` read one description. A key with a
default is optional; a section that is a field of :class:`Design` with a default is optional.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from ..errors import DesignError
from .rules import (
    Rule,
    boolean,
    booleans,
    delta_pair,
    increasing,
    integer,
    names,
    number,
    one_of,
    pair,
    points,
    shown,
    text,
)

DISCRETISATIONS = ("euler", "exact")
OBJECTIVES = ("tracking", "bound", "balanced")
TUNED_GAINS = ("k1", "k2", "k3", "sigma_v", "sigma_omega", "zeta_v", "zeta_omega")
DISTURBANCES = ("none", "constant", "sinusoidal", "random")
REFERENCE_KINDS = ("ellipse", "point", "lissajous", "expression", "waypoints")
SCENARIO_NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")  # a scenario name is a folder name
MAX_WAYPOINTS = 1000  # the minimum-snap pieces are one sparse linear system


@dataclass(frozen=True)
class Key:
    """What a key of the design file is: its rule, unit and meaning."""

    rule: Rule
    meaning: str

    @property
    def unit(self) -> str:
        return self.rule.unit


def key(rule: Rule, meaning: str, default: Any = dataclasses.MISSING) -> Any:
    """A section's field for a key of the design file (optional when it has a default)."""
    return dataclasses.field(default=default, metadata={"key": Key(rule, meaning)})


def keys(section: type) -> dict[str, Key]:
    """The keys of a section class, in the order of its fields."""
    return {f.name: f.metadata["key"] for f in dataclasses.fields(section) if "key" in f.metadata}


def optional_keys(section: type) -> frozenset[str]:
    """The keys of a section that have a default."""
    return frozenset(f.name for f in dataclasses.fields(section)
                     if "key" in f.metadata and f.default is not dataclasses.MISSING)


# The ranges shared by several keys or checked outside the design file.
MASS = number(1e-3, 1e4, "kg")
INERTIA = number(1e-6, 1e4, "kg m²")
GAIN = number(1e-3, 1e4, "1/s")         # k1, k2, k3
SIGMA = number(1e-2, 1e4, "1/s")
ZETA = number(1e-4, 9.0, open_high=True)  # Theorem 2: C(ζ) is Hurwitz iff 0 < ζ < 9
RATE = number(0.1, 2000.0, "Hz")   # compare flies 2 kHz; verify's sampled-loop analysis
                                    # grows with the rate
LENGTH = number(-1e4, 1e4, "m")
ANGLE = number(-1e3, 1e3, "rad")
DURATION = number(0.0, 1e6, "s", open_low=True)  # and at least MIN_TICKS control periods
SEED = integer(0, 2**63 - 1)
PROBABILITY = number(0.0, 1.0, open_high=True)
BUDGET = integer(4, 10_000, "candidates")
KIND = one_of(*REFERENCE_KINDS)


@dataclass(frozen=True)
class Vehicle:
    mass: float = key(MASS, "mass m of the vehicle")
    inertia: float = key(INERTIA, "moment of inertia J about the vertical axis")


@dataclass(frozen=True)
class Controller:
    k1: float = key(GAIN, "backstepping gain on the position error z1")
    k2: float = key(GAIN, "backstepping gain on the velocity error z2")
    k3: float = key(GAIN, "backstepping gain on the heading error z3")
    delta: tuple[float, float] = key(delta_pair(number(-10.0, 10.0, "m/s"), 1e-3),
                                     "offset δ of the velocity error z2 (δ1 ≠ 0: the law divides by it)")


@dataclass(frozen=True)
class Observer:
    sigma_v: float = key(SIGMA, "bandwidth σ_v of the translational extended-state observer")
    sigma_omega: float = key(SIGMA, "bandwidth σ_ω of the rotational extended-state observer")
    zeta_v: float = key(ZETA, "shape ζ_v of the translational observer's gains (Theorem 2: 0 < ζ < 9)")
    zeta_omega: float = key(ZETA, "shape ζ_ω of the rotational observer's gains")


@dataclass(frozen=True)
class DisturbanceBounds:
    fv_dot: float = key(number(0.0, 1e6, "m/s³"), "bound f̄_v on |ḟ_v|, the force disturbance's rate")
    fomega_dot: float = key(number(0.0, 1e6, "rad/s³"), "bound f̄_ω on |ḟ_ω|, the torque's")


@dataclass(frozen=True)
class Loop:
    rate_hz: float = key(RATE, "rate of the sampled control loop")
    discretisation: str = key(one_of(*DISCRETISATIONS), "the observer's discretisation", "exact")
    max_coast: int = key(integer(0, 10_000, "ticks"),
                         "ticks the step coasts on its prediction before the safe command", 0)
    innovation_gate: float = key(number(0.0, 1e3, "m"),
                                 "a measurement this far from the estimate is refused (0: off)", 0.0)

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz


FORCE = number(-1e6, 1e6, "N")


@dataclass(frozen=True)
class Limits:
    thrust_min: float = key(FORCE, "lowest thrust T the actuators give", -math.inf)
    thrust_max: float = key(FORCE, "highest thrust T", math.inf)
    torque_max: float = key(number(1e-6, 1e6, "N m"), "largest |τ|, the torque's limit", math.inf)


@dataclass(frozen=True)
class EllipseReference:
    """p_d = (dx cos(rx t), dy sin(ry t)) + center."""

    kind: str = key(KIND, "the reference's kind")
    dx: float = key(LENGTH, "amplitude along x")
    dy: float = key(LENGTH, "amplitude along y")
    rx: float = key(number(-100.0, 100.0, "rad/s"), "angular rate along x")
    ry: float = key(number(-100.0, 100.0, "rad/s"), "angular rate along y")
    center: tuple[float, float] = key(pair(LENGTH), "centre of the ellipse")


@dataclass(frozen=True)
class PointReference:
    """Hover at `position`."""

    kind: str = key(KIND, "the reference's kind")
    position: tuple[float, float] = key(pair(LENGTH), "the point hovered at")


@dataclass(frozen=True)
class LissajousReference:
    """p_d = (ax sin(wx t + φx), ay sin(wy t + φy)) + center."""

    kind: str = key(KIND, "the reference's kind")
    amplitude: tuple[float, float] = key(pair(LENGTH), "amplitudes (ax, ay)")
    frequency: tuple[float, float] = key(pair(number(0.0, 100.0, "rad/s")), "frequencies (wx, wy)")
    phase: tuple[float, float] = key(pair(ANGLE), "phases (φx, φy)", (0.0, 0.0))
    center: tuple[float, float] = key(pair(LENGTH), "centre of the figure", (0.0, 0.0))


@dataclass(frozen=True)
class ExpressionReference:
    """p_d = (x(t), y(t)), each a formula in t of the expression grammar (checked when the
    trajectory is built: the design stage does not parse formulas)."""

    kind: str = key(KIND, "the reference's kind")
    x: str = key(text(), "x(t), a formula in t")
    y: str = key(text(), "y(t), a formula in t")


@dataclass(frozen=True)
class WaypointsReference:
    """Minimum-snap pieces through `points` at `times`, or at times from the distances at
    `speed`; `closed` loops back to the first point; `stop` rests at a point."""

    kind: str = key(KIND, "the reference's kind")
    points: tuple[tuple[float, float], ...] = key(points(2, MAX_WAYPOINTS, LENGTH),
                                                  "the waypoints, [x, y] each")
    times: tuple[float, ...] | None = key(increasing(number(0.0, 1e6, "s")),
                                          "time at each point (or speed)", None)
    speed: float | None = key(number(0.0, 1e3, "m/s", open_low=True),
                              "speed along the legs, giving the times (or times)", None)
    closed: bool = key(boolean(), "the path returns to its first point", False)
    stop: tuple[bool, ...] | None = key(booleans(MAX_WAYPOINTS),
                                        "one flag a point: rest there (velocity, acceleration, jerk 0)", None)


Reference = (EllipseReference | PointReference | LissajousReference | ExpressionReference
             | WaypointsReference)
REFERENCES: dict[str, type] = dict(zip(REFERENCE_KINDS, (
    EllipseReference, PointReference, LissajousReference, ExpressionReference, WaypointsReference)))


@dataclass(frozen=True)
class Simulation:
    duration: float = key(DURATION, "length of a flight (the paper's experiment: 400 s)", 400.0)
    steady_from: float = key(number(0.0, 1e6, "s"), "statistics over [steady_from, duration]", 100.0)
    substeps: int = key(integer(1, 64), "RK4 steps of the plant per control period "
                        "(the plant is unrolled: compile time grows with it)", 8)
    seed: int = key(SEED, "seed of every random draw of a flight", 0)
    max_saturated_fraction: float = key(number(0.0, 1.0), "share of the steady-state ticks a "
                                        "passing flight may saturate", 0.01)


ACCELERATION = number(-1e3, 1e3, "m/s²")
ANGULAR_ACCELERATION = number(-1e3, 1e3, "rad/s²")
SPEED = number(-1e3, 1e3, "m/s")


@dataclass(frozen=True)
class Scenario:
    """Conditions of one simulated flight (`name` is its table's, [scenario.NAME])."""

    name: str = "nominal"
    disturbance: str = key(one_of(*DISTURBANCES), "shape of the disturbances f_v, f_ω", "none")
    fv: tuple[float, float] = key(pair(ACCELERATION), "amplitude of f_v", (0.0, 0.0))
    fomega: float = key(ANGULAR_ACCELERATION, "amplitude of f_ω", 0.0)
    fv_bias: tuple[float, float] = key(pair(ACCELERATION), "constant part of f_v", (0.0, 0.0))
    fomega_bias: float = key(ANGULAR_ACCELERATION, "constant part of f_ω", 0.0)
    frequency: float = key(number(1e-6, 1e3, "rad/s"),
                           "of a sinusoidal disturbance (the highest of a random one)", 1.0)
    noise_p: float = key(number(0.0, 1e3, "m"), "standard deviation of the position's noise", 0.0)
    noise_psi: float = key(number(0.0, 10.0, "rad"), "standard deviation of the heading's noise", 0.0)
    noise_omega: float = key(number(0.0, 1e3, "rad/s"), "standard deviation of the yaw rate's noise", 0.0)
    delay: int = key(integer(0, 1000, "samples"), "whole samples of measurement delay", 0)
    p_offset: tuple[float, float] = key(pair(LENGTH), "initial position minus p_d(0)", (0.0, 0.0))
    psi0: float = key(ANGLE, "initial heading", 0.0)
    v0: tuple[float, float] = key(pair(SPEED), "initial velocity", (0.0, 0.0))
    omega0: float = key(number(-1e3, 1e3, "rad/s"), "initial yaw rate", 0.0)
    mass: float | None = key(MASS, "true plant mass (default: the vehicle's)", None)
    inertia: float | None = key(INERTIA, "true plant inertia (default: the vehicle's)", None)
    loss: float = key(PROBABILITY, "probability that a measurement is lost", 0.0)
    loss_burst: float = key(number(1.0, 1e4, "ticks"),
                            "mean length of a burst of losses (Gilbert-Elliott)", 1.0)
    outliers: float = key(PROBABILITY, "probability per tick of a position outlier", 0.0)
    outlier_m: float = key(number(0.0, 1e3, "m"), "size of an outlier (a random direction)", 0.0)
    heading_flip: float = key(PROBABILITY, "probability per tick of a marker swap, ψ + π", 0.0)
    actuator_lag: tuple[float, float] = key(pair(number(0.0, 10.0, "s")),
                                            "first-order time constants of T, τ", (0.0, 0.0))
    jitter: float = key(number(0.0, 1.0, "s"), "the sample taken δ off its tick, δ uniform in "
                        "±jitter/2 (below one period)", 0.0)

    @property
    def link_faults(self) -> bool:
        """Whether the link loses, corrupts or jitters the scenario's measurements."""
        return bool(self.loss or self.outliers or self.heading_flip or self.jitter)


NOMINAL = Scenario()


def _box(rule: Rule, default: tuple[float, float], name: str) -> Any:
    return key(pair(rule), f"searched interval [low, high] of {name}", default)


@dataclass(frozen=True)
class Tuning:
    """How `tune` searches: its budget, the winner's objective, the scenarios flown, the
    floors on the sampled loop's margins and the searched box (low, high) of each gain."""

    budget: int = key(BUDGET, "candidates tried", 500)
    objective: str = key(one_of(*OBJECTIVES), "what the winner is chosen for", "tracking")
    scenarios: tuple[str, ...] = key(names(SCENARIO_NAME, 8), "the scenarios a candidate flies",
                                     ("nominal", "experiment"))
    noise_seeds: int = key(integer(1, 16), "seeds a noisy scenario's RMSE is averaged over", 3)
    min_delay_margin: int = key(integer(0, 64, "samples"),
                                "measurement delay the loop must stand", 2)
    max_rate_fraction: float = key(number(0.0, 1.0, open_low=True),
                                   "of the design's rate: the highest lowest stable rate", 0.5)
    checks: int = key(integer(1, 1000, "candidates"), "given the sampled certificate, at most", 24)
    k1: tuple[float, float] = _box(GAIN, (0.2, 10.0), "k1")
    k2: tuple[float, float] = _box(GAIN, (0.2, 20.0), "k2")
    k3: tuple[float, float] = _box(GAIN, (0.5, 200.0), "k3")
    sigma_v: tuple[float, float] = _box(SIGMA, (5.0, 150.0), "σ_v")
    sigma_omega: tuple[float, float] = _box(SIGMA, (5.0, 150.0), "σ_ω")
    zeta_v: tuple[float, float] = _box(ZETA, (0.002, 8.5), "ζ_v (down to the paper's ζ_ω)")
    zeta_omega: tuple[float, float] = _box(ZETA, (0.002, 8.5), "ζ_ω")

    def box(self, name: str) -> tuple[float, float]:
        """The searched interval of a gain."""
        return getattr(self, name)


@dataclass(frozen=True)
class Design:
    """A validated design: the sections of the design file, frozen.

    Read one with `load_design`; `replace` gives a variant checked by the same rules.

    Parameters
    ----------
    vehicle, controller, observer, disturbance_bounds, loop : section
        The required sections ``[vehicle]`` … ``[loop]``.
    reference : Reference
        ``[reference]``, one class per kind.
    limits, simulation : section
        The optional sections, their defaults where the file has none.
    scenarios : tuple of Scenario
        ``[scenario.NAME]``, "nominal" always among them.
    tuning : Tuning
        ``[tuning]``, the defaults where the file has none.
    source : str
        Where the design was read from.
    """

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
        """The named scenario of the design file.

        Parameters
        ----------
        name : str
            The scenario's name ("nominal" always exists).

        Returns
        -------
        Scenario
            Its disturbances, noise, initial state and link.

        Raises
        ------
        DesignError
            For a name the design does not define.
        """
        for scenario in self.scenarios:
            if scenario.name == name:
                return scenario
        names = ", ".join(s.name for s in self.scenarios)
        problem = f"no such scenario in {self.source}; defined: {names}"
        raise DesignError(f"scenario = {shown(name)}: {problem}", parameter="scenario",
                          value=shown(name), problem=problem)

    @cached_property
    def digest(self) -> str:
        """SHA-256 of the validated content (not of the file's bytes or path, nor of
        [tuning], which changes how gains are searched, not what a design flies); computed
        once per design, which is frozen."""
        content = {k: v for k, v in dataclasses.asdict(self).items()
                   if k not in ("source", "tuning")}
        return hashlib.sha256(repr(sorted(content.items())).encode()).hexdigest()

    def replace(self, **sections: Any) -> Design:
        """A copy with sections replaced, validated as the loader validates a file.

        Parameters
        ----------
        **sections : section or dict
            A whole section, or ``section={key: value}`` updates of some of its keys.

        Returns
        -------
        Design
            The new design.

        Raises
        ------
        DesignError
            For an unknown section or key, or a value out of its range (naming the key).
        """
        from .loading import design_data, parse_design  # the loader builds on these classes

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


# The sections of the file: [name] -> its class ([reference] by kind: REFERENCES).
SECTIONS: dict[str, type] = {"vehicle": Vehicle, "controller": Controller, "observer": Observer,
                             "disturbance_bounds": DisturbanceBounds, "loop": Loop,
                             "limits": Limits, "reference": EllipseReference,
                             "simulation": Simulation, "tuning": Tuning, "scenario": Scenario}
OPTIONAL_SECTIONS = frozenset({"limits", "simulation", "tuning", "scenario"})
