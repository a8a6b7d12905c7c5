"""Strict JSON: every non-finite number becomes null and its path is listed, numpy scalars
are plain numbers, and the text parses with a parser that refuses NaN."""

import json
import math

import numpy as np

from hovercraft_codegen.outputs import strict_json


def refuse(constant: str):
    raise ValueError(constant)


def test_non_finite_values_become_null_and_are_listed():
    data = {"a": 1.5, "b": [math.nan, 2.0], "c": {"d": math.inf, "e": np.float64(-math.inf)},
            "f": np.float32(0.25), "g": (1, -math.inf)}
    parsed = json.loads(strict_json(data), parse_constant=refuse)
    assert parsed == {"a": 1.5, "b": [None, 2.0], "c": {"d": None, "e": None}, "f": 0.25,
                      "g": [1, None], "non_finite": ["b[0]", "c.d", "c.e", "g[1]"]}


def test_finite_data_lists_nothing_and_without_a_flag_adds_no_key():
    assert json.loads(strict_json({"x": [1.0, 2]})) == {"x": [1.0, 2], "non_finite": []}
    assert json.loads(strict_json({"x": math.nan}, flag=None)) == {"x": None}
