"""The rules' building blocks, each at its edges: literal cases written by hand, each value
just inside and just outside, and the words each rule says."""

from __future__ import annotations

import math
import re

import pytest

from hovercraft_codegen.design import DesignError
from hovercraft_codegen.design.rules import (
    boolean,
    booleans,
    check_argument,
    delta_pair,
    finite,
    increasing,
    integer,
    names,
    number,
    one_of,
    pair,
    points,
    shown,
    spelled,
    text,
)


@pytest.mark.parametrize("value, expected", [
    (1.5, True), (0, True), (-1e308, True), (10**400, False), (math.nan, False),
    (math.inf, False), (-math.inf, False), (True, False), ("1", False), (None, False)])
def test_finite(value, expected):
    assert finite(value) is expected


def test_a_closed_interval_takes_both_ends_and_nothing_beyond():
    rule = number(1.0, 2.0, "kg")
    assert rule.allowed == "a finite number in [1, 2] kg" and rule.bounds == (1.0, 2.0)
    assert rule.unit == "kg" and not rule.integer
    for value in (1.0, 1.5, 2.0):
        assert rule(value) is None
    for value in (math.nextafter(1.0, 0), math.nextafter(2.0, 3), math.nan, True):
        assert rule(value) == "a finite number in [1, 2] kg"


def test_an_open_end_refuses_the_end_itself():
    low, high = number(0.0, 9.0, open_low=True), number(0.0, 9.0, open_high=True)
    assert low.allowed == "a finite number in (0, 9]" and high.allowed == "a finite number in [0, 9)"
    assert low(0.0) is not None and low(1e-300) is None and low(9.0) is None
    assert high(9.0) is not None and high(math.nextafter(9.0, 0)) is None and high(0.0) is None
    assert low.each == "in (0, 9]"


def test_a_whole_number_is_an_int_in_range_not_a_bool_or_a_float():
    rule = integer(1, 64, "ticks")
    assert rule.allowed == "a whole number in [1, 64] ticks" and rule.integer and rule.unit == "ticks"
    assert rule.bounds == (1, 64)
    assert [rule(v) is None for v in (0, 1, 64, 65, 2.0, True)] == \
        [False, True, True, False, False, False]
    assert integer(0, 3).allowed == "a whole number in [0, 3]"


def test_a_pair_is_two_numbers_each_passing_its_rule():
    rule = pair(number(-1.0, 1.0, "m"))
    assert rule.allowed == "a list of 2 numbers, each in [-1, 1] m" and rule.unit == "m"
    assert rule.element == number(-1.0, 1.0, "m") and rule.bounds is None
    assert rule([0.5, -1.0]) is None and rule((1.0, 0.0)) is None
    for value in ([0.5], [0.5, 0.5, 0.5], [0.5, 1.5], "ab", 0.5):
        assert rule(value) is not None


def test_delta_keeps_its_first_component_off_zero_by_the_clearance():
    rule = delta_pair(number(-10.0, 10.0, "m/s"), 1e-3)
    assert rule([1e-3, 0.0]) is None and rule([-1e-3, 5.0]) is None
    assert rule([9.99e-4, 0.0]) is not None and rule([0.0, 1.0]) is not None
    assert rule([1.0, 11.0]) is not None
    assert rule.allowed == "a list of 2 numbers, each in [-10, 10] m/s, delta[0] not within 0.001 of 0"
    assert rule.unit == "m/s" and rule.element == number(-10.0, 10.0, "m/s")


def test_one_of_text_and_flags():
    kind = one_of("a", "b")
    assert kind.allowed == 'one of "a", "b"' and kind("a") is None and kind("c") is not None
    assert kind(["a"]) is not None
    assert text()("x") is None and text()("  ") is not None and text()(3) is not None
    assert text().allowed == "a non-empty string" and boolean().allowed == "true or false"
    assert boolean()(False) is None and boolean()(0) is not None
    flags = booleans(2)
    assert flags([True]) is None and flags([True, False]) is None
    assert flags([]) is not None and flags([True] * 3) is not None and flags([1]) is not None
    assert flags.allowed == "a list of 1 to 2 entries, each true or false"


def test_names_are_one_to_the_maximum_distinct_matching_names():
    rule = names(re.compile(r"[a-z]+"), 2)
    assert rule(["a"]) is None and rule(["a", "b"]) is None
    assert rule.allowed == "a list of 1 to 2 distinct names of letters, digits, _ or -"
    for value in ([], ["a", "a"], ["a", "b", "c"], ["A"], "a", [1]):
        assert rule(value) is not None


def test_points_and_increasing_lists():
    rule = points(2, 3, number(0.0, 1.0))
    assert rule([[0, 0], [1, 1]]) is None and rule([[0, 0]] * 3) is None
    assert rule([[0, 0]]) is not None and rule([[0, 0]] * 4) is not None
    assert rule([[0, 0], [0, 2]]) is not None
    assert rule.allowed == "a list of 2 to 3 [x, y] pairs, each number in [0, 1]"
    times = increasing(number(0.0, 10.0, "s"))
    assert times([0.0, 1.0, 2.0]) is None
    for value in ([], [1.0, 1.0], [2.0, 1.0], [0.0, 11.0], 1.0):
        assert times(value) is not None
    assert times.allowed == "a list of numbers in [0, 10] s, strictly increasing"
    assert times.unit == "s" and points(2, 3, number(0.0, 1.0, "m")).unit == "m"


def test_a_refused_value_is_shown_as_the_file_spells_it_and_cut():
    assert spelled(True) == "true" and spelled(False) == "false"
    assert spelled([1.0, [True, "a"]]) == "[1.0, [true, 'a']]" and spelled((1, 2)) == "[1, 2]"
    assert shown("x" * 58) == repr("x" * 58)  # 60 characters: whole
    long = shown("x" * 59)
    assert len(long) == 60 and long.endswith("…") and long.startswith("'xxx")


def test_check_argument_names_the_argument_the_value_and_what_is_allowed():
    check_argument("--eps", 1.0, number(0.0, 2.0))
    with pytest.raises(DesignError, match=r"^--eps = 3.0: must be a finite number in \[0, 2\]$") as info:
        check_argument("--eps", 3.0, number(0.0, 2.0))
    assert info.value.parameter == "--eps" and info.value.value == "3.0"
    assert info.value.allowed == "a finite number in [0, 2]"
