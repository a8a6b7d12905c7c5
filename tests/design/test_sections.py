"""Each design key refuses what it must, from a table written by hand (not read from the
schema, so a wrong rule in `design/sections.py` fails here): negative, zero where the
quantity must be positive, NaN, ±inf, huge, and the wrong type; and accepts a value just
inside its range. The paper's design is the base, one key changed at a time."""

from __future__ import annotations

import math
import tomllib

import pytest

from hovercraft_codegen.design import DesignError, parse_design

NAN, INF = math.nan, math.inf
HUGE = 1e12
POSITIVE = [-1.0, 0.0, NAN, INF, HUGE, "1.0", True]  # a positive physical quantity
SIGNED = [NAN, INF, -INF, HUGE, -HUGE, "0.0"]  # a signed one: finite and not absurd
NON_NEGATIVE = [-1e-9, -1.0, NAN, INF, HUGE]

# (section, key): (values it must refuse, values just inside that it must accept)
TABLE = {
    ("vehicle", "mass"): (POSITIVE, [0.01, 100.0]),
    ("vehicle", "inertia"): (POSITIVE, [1e-4, 10.0]),
    ("controller", "k1"): (POSITIVE, [0.01]),
    ("controller", "k2"): (POSITIVE, [0.01]),
    ("controller", "k3"): (POSITIVE, [0.01]),
    ("controller", "delta"): ([[0.0, 0.0], [1e-5, 0.3], [NAN, 0.0], [-HUGE, 0.0], [-0.15],
                               [-0.15, 0.0, 0.0], -0.15], [[-0.01, 0.0], [0.15, -0.2]]),
    ("observer", "sigma_v"): (POSITIVE, [0.1]),
    ("observer", "sigma_omega"): (POSITIVE, [0.1]),
    # Theorem 2: C(ζ) is Hurwitz iff 0 < ζ < 9
    ("observer", "zeta_v"): ([*POSITIVE, 9.0, 9.5], [0.001, 8.99]),
    ("observer", "zeta_omega"): ([*POSITIVE, 9.0, 9.5], [0.001, 8.99]),
    ("disturbance_bounds", "fv_dot"): (NON_NEGATIVE, [0.0, 0.5]),
    ("disturbance_bounds", "fomega_dot"): (NON_NEGATIVE, [0.0, 0.5]),
    ("loop", "rate_hz"): (POSITIVE, [1.0, 1000.0]),
    ("loop", "max_coast"): ([-1, 1.5, NAN, True, "3", 10**9], [1, 100]),  # 0 with the gate off
    ("loop", "innovation_gate"): (NON_NEGATIVE, [0.0, 1.0]),
    ("limits", "thrust_min"): (SIGNED, [-1.0]),
    ("limits", "thrust_max"): (SIGNED, [1.0]),
    ("limits", "torque_max"): ([-0.5, -1e-9, *POSITIVE], [0.001, 10.0]),
    ("simulation", "duration"): (POSITIVE, [50.0]),
    ("simulation", "steady_from"): (NON_NEGATIVE, [0.0, 10.0]),
    ("simulation", "substeps"): ([0, -1, 2.5, NAN, True, 10**6], [1, 16]),
    ("simulation", "seed"): ([-1, 0.5, NAN, True, 2**64], [0, 12345]),
    ("simulation", "max_saturated_fraction"): ([-0.01, 1.01, NAN, INF], [0.0, 0.5, 1.0]),
}

SCENARIO = {  # [scenario.nominal]
    "delay": ([-1, 1.5, NAN, True, 10**9], [0, 5]),
    "noise_p": (NON_NEGATIVE, [0.0, 0.01]),
    "noise_psi": (NON_NEGATIVE, [0.0, 0.01]),
    "noise_omega": (NON_NEGATIVE, [0.0, 0.01]),
    "mass": (POSITIVE, [0.1]),
    "inertia": (POSITIVE, [0.001]),
    "loss": ([-0.1, 1.0, 1.5, NAN], [0.0, 0.5]),
    "outliers": ([-0.1, 1.0, NAN], [0.0, 0.1]),
    "heading_flip": ([-0.1, 1.0, NAN], [0.0, 0.1]),
    "loss_burst": ([0.0, 0.5, -1.0, NAN, HUGE], [1.0, 10.0]),
    "jitter": ([-0.001, NAN, INF], [0.0, 0.001]),
    "frequency": (POSITIVE, [0.5]),
}


@pytest.fixture(scope="module")
def base(design_path) -> dict:
    return tomllib.loads(design_path.read_text())


def _with(base: dict, section: str, key: str, value) -> dict:
    data = {name: dict(table) for name, table in base.items() if name != "scenario"}
    data["scenario"] = {name: dict(table) for name, table in base.get("scenario", {}).items()}
    table = data["scenario"].setdefault("nominal", {}) if section == "scenario" else data[section]
    table[key] = value
    return data


CASES = [(s, k, v, ok) for (s, k), (bad, good) in TABLE.items()
         for ok, values in ((False, bad), (True, good)) for v in values] + \
        [("scenario", k, v, ok) for k, (bad, good) in SCENARIO.items()
         for ok, values in ((False, bad), (True, good)) for v in values]


@pytest.mark.parametrize("section, key, value, allowed", CASES,
                         ids=[f"{s}.{k}={v!r}" for s, k, v, _ in CASES])
def test_each_key_refuses_what_the_table_says_and_accepts_a_value_just_inside(
        base, section, key, value, allowed):
    data = _with(base, section, key, value)
    if allowed:
        parse_design(data, "table.toml")
        return
    with pytest.raises(DesignError, match=rf"{key}"):
        parse_design(data, "table.toml")


def test_a_negative_torque_limit_is_refused_and_named(base):
    with pytest.raises(DesignError, match=r"\[limits\] torque_max = -0.5: must be"):
        parse_design(_with(base, "limits", "torque_max", -0.5), "table.toml")


def test_a_searched_box_key_names_its_gain_and_takes_a_pair():
    """`_box`, which builds [tuning]'s box keys when the section is defined: its meaning and
    default, and a rule that takes [low, high] within the gain's range."""
    import dataclasses

    from hovercraft_codegen.design.rules import number
    from hovercraft_codegen.design.sections import _box

    field = _box(number(0.001, 1e4, "1/s"), (0.2, 10.0), "k1")
    key = field.metadata["key"]
    assert field.default == (0.2, 10.0) and field.default_factory is dataclasses.MISSING
    assert key.meaning == "searched interval [low, high] of k1"
    assert key.rule.accepts([0.5, 2.0]) and not key.rule.accepts(0.5)
    assert not key.rule.accepts([0.5, 2e4])  # beyond the gain's range
