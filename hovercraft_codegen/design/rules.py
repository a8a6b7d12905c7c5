"""Validation rules: what a key of the design file allows, decided and said in words.

A :class:`Rule` is called with a value and returns None when the value is allowed, else
what is allowed ("a finite number in [0.001, 10000] kg"); messages quote the refused
value with :func:`shown`.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..errors import DesignError

SHOWN = 60  # characters of a refused value quoted in a message


@dataclass(frozen=True)
class Rule:
    """What a key allows: `accepts` decides, `allowed` says it; a number's `bounds` and
    `unit`, whether it is an `integer`, and a list's `element` rule, for tables and tests."""

    allowed: str
    accepts: Callable[[Any], bool] = field(repr=False, compare=False)
    unit: str = ""
    bounds: tuple[float, float] | None = None
    integer: bool = False
    element: Rule | None = None

    def __call__(self, value: Any) -> str | None:
        return None if self.accepts(value) else self.allowed

    @property
    def each(self) -> str:
        """What this (a number's) rule allows of one number of a list: "in [a, b] unit"."""
        return self.allowed.removeprefix("a finite number ")


def shown(value: Any) -> str:
    """A refused value as the design file spells it (true/false for booleans, else its
    repr), cut to a readable length."""
    text = spelled(value)
    return text if len(text) <= SHOWN else text[:SHOWN - 1] + "…"


def spelled(value: Any) -> str:
    """A value as the design file writes it: true/false, lists in brackets, else repr."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(map(spelled, value)) + "]"
    return repr(value)


def check_argument(name: str, value: Any, rule: Rule) -> None:
    """DesignError naming the argument `name` when `value` breaks `rule` (the command line
    puts its flag in the argument's place)."""
    problem = rule(value)
    if problem:
        raise DesignError(f"{name} = {shown(value)}: must be {problem}", parameter=name,
                          value=shown(value), allowed=problem)


def finite(value: Any) -> bool:
    """A real number (not a boolean) that is finite."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer beyond the largest double
        return False


def number(low: float, high: float, unit: str = "", *, open_low: bool = False,
           open_high: bool = False) -> Rule:
    """A finite number in an interval (closed at each end unless said otherwise)."""
    left, right = ("(" if open_low else "["), (")" if open_high else "]")
    allowed = f"a finite number in {left}{low:g}, {high:g}{right}" + (f" {unit}" if unit else "")

    def accepts(value: Any) -> bool:
        return finite(value) and (low < value if open_low else low <= value) and \
            (value < high if open_high else value <= high)

    return Rule(allowed, accepts, unit, (low, high))


def integer(low: int, high: int, unit: str = "") -> Rule:
    """A whole number in [low, high]."""
    allowed = f"a whole number in [{low}, {high}]" + (f" {unit}" if unit else "")

    def accepts(value: Any) -> bool:
        return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high

    return Rule(allowed, accepts, unit, (low, high), integer=True)


def pair(element: Rule) -> Rule:
    """A list of two numbers, each passing `element`."""

    def accepts(value: Any) -> bool:
        return isinstance(value, (list, tuple)) and len(value) == 2 and \
            all(element.accepts(v) for v in value)

    return Rule(f"a list of 2 numbers, each {element.each}", accepts, element.unit,
                element=element)


def one_of(*choices: str) -> Rule:
    """One of the strings `choices`."""
    return Rule("one of " + ", ".join(f'"{c}"' for c in choices),
                lambda value: isinstance(value, str) and value in choices)


def text() -> Rule:
    """A string with something in it."""
    return Rule("a non-empty string", lambda value: isinstance(value, str) and bool(value.strip()))


def names(pattern: re.Pattern, maximum: int) -> Rule:
    """A list of 1 to `maximum` distinct names, each matching `pattern`."""

    def accepts(value: Any) -> bool:
        return (isinstance(value, list) and 1 <= len(value) <= maximum and len(set(value)) ==
                len(value) and all(isinstance(v, str) and pattern.fullmatch(v) for v in value))

    return Rule(f"a list of 1 to {maximum} distinct names of letters, digits, _ or -", accepts)


def boolean() -> Rule:
    """true or false."""
    return Rule("true or false", lambda value: isinstance(value, bool))


def booleans(maximum: int) -> Rule:
    """A list of 1 to `maximum` flags, each true or false."""

    def accepts(value: Any) -> bool:
        return isinstance(value, list) and 1 <= len(value) <= maximum and \
            all(isinstance(v, bool) for v in value)

    return Rule(f"a list of 1 to {maximum} entries, each true or false", accepts)


def points(minimum: int, maximum: int, element: Rule) -> Rule:
    """A list of `minimum` to `maximum` [x, y] pairs, each number passing `element`."""
    one = pair(element)

    def accepts(value: Any) -> bool:
        return isinstance(value, list) and minimum <= len(value) <= maximum and \
            all(one.accepts(v) for v in value)

    return Rule(f"a list of {minimum} to {maximum} [x, y] pairs, each number {element.each}",
                accepts, element.unit)


def increasing(element: Rule) -> Rule:
    """A list of numbers passing `element`, each greater than the one before."""

    def accepts(value: Any) -> bool:
        return isinstance(value, list) and bool(value) and all(map(element.accepts, value)) \
            and all(a < b for a, b in zip(value, value[1:]))

    return Rule(f"a list of numbers {element.each}, strictly increasing", accepts, element.unit)


def delta_pair(component: Rule, clearance: float) -> Rule:
    """δ: a pair of `component`s whose first is not within `clearance` of 0 (the law
    divides by δ1)."""
    components = pair(component)

    def accepts(value: Any) -> bool:
        return components.accepts(value) and abs(value[0]) >= clearance

    return Rule(f"{components.allowed}, delta[0] not within {clearance:g} of 0", accepts,
                component.unit, element=component)
