"""The loader's checks across keys, each just inside and just outside (literal limits: one
period of jitter, the loss a burst length allows, thrust_min below thrust_max, a gate
that needs coasting, 2 to 10⁷ control periods of flight)."""

from __future__ import annotations

import tomllib

import pytest

from hovercraft_codegen.design import DesignError, dump_design, parse_design, ticks_problem


@pytest.fixture(scope="module")
def base(design_path) -> dict:
    return tomllib.loads(design_path.read_text())


def _parse(base: dict, **changes: dict):
    data = {name: dict(table) for name, table in base.items()}
    data["scenario"] = {name: dict(table) for name, table in base["scenario"].items()}
    for section, table in changes.items():
        target = data["scenario"]["nominal"] if section == "nominal" else data[section]
        target.update(table)
    return parse_design(data, "cross.toml")


def test_thrust_min_must_be_strictly_below_thrust_max(base):
    _parse(base, limits={"thrust_min": 0.999, "thrust_max": 1.0})
    with pytest.raises(DesignError, match=r"\[limits\] thrust_min = 1 must be below thrust_max = 1"):
        _parse(base, limits={"thrust_min": 1.0, "thrust_max": 1.0})


def test_a_gate_needs_one_tick_of_coasting(base):
    _parse(base, loop={"innovation_gate": 0.0, "max_coast": 0})
    _parse(base, loop={"innovation_gate": 0.01, "max_coast": 1})
    with pytest.raises(DesignError, match=r"innovation_gate = 0.01 needs max_coast of at least 1"):
        _parse(base, loop={"innovation_gate": 0.01, "max_coast": 0})


@pytest.mark.parametrize("burst, most", [(1.0, 0.5), (3.0, 0.75), (9.0, 0.9)])
def test_losses_leave_a_tick_between_bursts(base, burst, most):
    """Gilbert-Elliott with mean burst b: the loss is at most b / (1 + b)."""
    _parse(base, nominal={"loss_burst": burst, "loss": most})
    with pytest.raises(DesignError, match=rf"\[scenario.nominal\] loss = {most + 1e-4:g}: with "
                                          rf"loss_burst = {burst:g} at most {most:g} "):
        _parse(base, nominal={"loss_burst": burst, "loss": most + 1e-4})


def test_jitter_stays_below_one_period(base):
    """45 Hz: one period is 1/45 s."""
    _parse(base, nominal={"jitter": 1 / 45 - 1e-9})
    with pytest.raises(DesignError, match=r"jitter = 0.0222222: must be below one period "
                                          r"\(0.0222222 s at 45 Hz\)"):
        _parse(base, nominal={"jitter": 1 / 45})


@pytest.mark.parametrize("ticks, allowed", [(2, True), (1.999, False), (1e7, True),
                                            (1e7 + 1, False), (0, False)])
def test_a_flight_is_2_to_ten_million_control_periods(ticks, allowed):
    problem = ticks_problem(ticks, 45.0)
    assert (problem is None) is allowed
    if not allowed:
        assert problem == (f"is {ticks:.6g} control period(s) at 45 Hz; must be 2 to 1e+07 "
                           f"({2 / 45:g} s to {1e7 / 45:g} s)")


def test_the_duration_is_checked_in_control_periods(base):
    _parse(base, simulation={"duration": 2 / 45 + 1e-9, "steady_from": 0.0})
    with pytest.raises(DesignError, match=r"\[simulation\] duration = 0.0444 s: is 1.998 control"):
        _parse(base, simulation={"duration": 0.0444, "steady_from": 0.0})


def test_a_string_with_quotes_and_backslashes_is_dumped_as_toml_reads_it_back(base):
    """A formula is any non-empty string at this stage: `dump_design` escapes \\ and "."""
    formula = 'cos(t) + 0*"q" \\ 1'
    data = {name: dict(table) for name, table in base.items()}
    data["reference"] = {"kind": "expression", "x": formula, "y": "sin(t)"}
    text = dump_design(parse_design(data, "quoted.toml"))
    assert 'x = "cos(t) + 0*\\"q\\" \\\\ 1"' in text.splitlines()
    assert tomllib.loads(text)["reference"]["x"] == formula


def test_a_dump_starts_with_its_comment_and_leaves_out_an_all_default_tuning(base):
    design = _parse(base)
    assert dump_design(design, "made by\na test").startswith("# made by\n# a test\n\n[vehicle]\n")
    assert dump_design(design).startswith("[vehicle]\n")
    assert "[tuning]" not in dump_design(design).splitlines()
    tuned = _parse(base, tuning={"budget": 40}) if "tuning" in base else parse_design(
        {**base, "tuning": {"budget": 40}}, "tuned.toml")
    lines = dump_design(tuned).splitlines()
    assert lines[lines.index("[tuning]") + 1] == "budget = 40"
