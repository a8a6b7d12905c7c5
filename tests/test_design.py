"""Design files: loading, validation, and the CLI's exit code 2 for bad input."""

import pytest

from hovercraft_codegen.cli import main
from hovercraft_codegen.design import DesignError, load_design


def write(tmp_path, text):
    path = tmp_path / "d.toml"
    path.write_text(text)
    return path


def test_loads_the_paper_design(design):
    assert design.vehicle.mass == 0.5 and design.vehicle.inertia == 0.008
    assert design.controller.delta == (-0.15, 0.0)
    assert design.observer.zeta_omega == 0.002
    assert design.loop.rate_hz == 45.0 and design.reference.center == (0.0, -0.2)


def test_design_is_frozen(design):
    with pytest.raises(AttributeError):
        design.vehicle.mass = 1.0


def test_digest_depends_on_content_only(design, design_text, tmp_path):
    same = load_design(write(tmp_path, design_text + "\n# a comment\n"))
    assert same.digest == design.digest
    other = load_design(write(tmp_path, design_text.replace("k3 = 1.0", "k3 = 1.5")))
    assert other.digest != design.digest


BAD = [
    ("k1 = 2.0", "k1 = -2.0", r"\[controller\] k1 = -2.0: must be a finite number in \[0.001, 10000\]"),
    ("k1 = 2.0", "k1 = nan", r"\[controller\] k1 = nan"),
    ("k1 = 2.0", "k1 = inf", r"\[controller\] k1 = inf"),
    ("k1 = 2.0", 'k1 = "two"', r"\[controller\] k1 = 'two'"),
    ("k1 = 2.0", "k1 = true", r"\[controller\] k1 = true: must be"),
    ("k1 = 2.0\n", "", r"missing key \[controller\] k1"),
    ("k1 = 2.0", "k1 = 2.0\nk4 = 1.0", r"unknown key \[controller\] k4"),
    ("mass = 0.5", "mass = 0.0", r"\[vehicle\] mass = 0.0"),
    ("inertia = 0.008", "inertia = -1", r"\[vehicle\] inertia = -1"),
    ("sigma_v = 30.0", "sigma_v = 0", r"\[observer\] sigma_v = 0"),
    ("zeta_v = 0.01", "zeta_v = 9.0", r"\[observer\] zeta_v = 9.0: must be a finite number in \[0.0001, 9\)"),
    ("zeta_omega = 0.002", "zeta_omega = 0", r"\[observer\] zeta_omega = 0"),
    ("delta = [-0.15, 0.0]", "delta = [0.0, 0.1]", r"delta\[0\] not within 0.001 of 0"),
    ("delta = [-0.15, 0.0]", "delta = [1.0]", r"delta = \[1.0\]: must be a list of 2"),
    ("rate_hz = 45.0", "rate_hz = 0.0", r"\[loop\] rate_hz = 0.0"),
    ('discretisation = "exact"', 'discretisation = "rk4"', r'one of "euler", "exact"'),
    ("fv_dot = 0.0", "fv_dot = -1.0", r"\[disturbance_bounds\] fv_dot = -1.0"),
    ('kind = "ellipse"', 'kind = "spiral"', r"\[reference\] kind = 'spiral'"),
    ("[loop]", "[loops]", r"unknown section \[loops\]"),
    ("thrust_max = 2.0", "thrust_max = -3.0", r"thrust_min = -2 must be below thrust_max = -3"),
]


@pytest.mark.parametrize("old, new, message", BAD)
def test_bad_values_are_refused_with_one_line(design_text, tmp_path, old, new, message):
    assert old in design_text
    path = write(tmp_path, design_text.replace(old, new, 1))
    with pytest.raises(DesignError, match=message) as info:
        load_design(path)
    assert "\n" not in str(info.value)


def test_missing_section(design_text, tmp_path):
    text = design_text.split("[reference]")[0]
    with pytest.raises(DesignError, match=r"missing section \[reference\]"):
        load_design(write(tmp_path, text))


def test_not_toml_and_missing_file(tmp_path):
    with pytest.raises(DesignError, match="not valid TOML"):
        load_design(write(tmp_path, "[vehicle\nmass = "))
    with pytest.raises(DesignError, match="no such design file"):
        load_design(tmp_path / "absent.toml")


@pytest.mark.parametrize("args", [["verify", "absent.toml"], ["verify", "--eps", "-1"],
                                  ["verify", "--eps", "nan"]])
def test_cli_exit_2_without_traceback(args, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_cli_usage_error_exits_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["verify", "--eps", "x"])
    assert info.value.code == 2


@pytest.mark.parametrize("command", ["verify", "generate", "simulate", "tune", "compare"])
def test_every_command_refuses_a_bad_design_with_exit_2(command, design_text, tmp_path, capsys):
    path = write(tmp_path, design_text.replace("k2 = 1.0", "k2 = -1.0"))
    out = tmp_path / "out"
    extra = ["--out", str(out)] if command in ("generate", "simulate", "tune") else []
    assert main([command, str(path), *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "[controller] k2 = -1.0" in err and "Traceback" not in err
    assert not out.exists()


def test_refused_booleans_are_spelled_as_the_file_spells_them():
    """TOML's true and false, never Python's True and False."""
    from hovercraft_codegen.design import shown

    assert shown(True) == "true" and shown([True, False]) == "[true, false]"
    assert shown([1.5, "a"]) == "[1.5, 'a']"


def test_keys_carry_the_papers_units_and_a_meaning():
    """Units read from the paper's equations (z2 = Rᵀv̂ − Rᵀṗ_d + k1 Rᵀz1 − δ: k1 in 1/s and
    δ a velocity), and a meaning for every key, the gains included."""
    from hovercraft_codegen.design import key_rows

    rows = {row.label: row for row in key_rows()}
    expected = {"[controller] k1": "1/s", "[controller] delta": "m/s", "[vehicle] mass": "kg",
                "[vehicle] inertia": "kg m²", "[observer] sigma_v": "1/s", "[observer] zeta_v": "",
                "[disturbance_bounds] fv_dot": "m/s³", "[loop] rate_hz": "Hz",
                "[limits] torque_max": "N m", "[scenario.NAME] fv": "m/s²",
                "[scenario.NAME] delay": "samples"}
    assert {label: rows[label].unit for label in expected} == expected
    assert all(len(row.meaning) > 8 for row in rows.values())
    assert rows["[loop] discretisation"].default == '"exact"'
    assert rows["[vehicle] mass"].default == "required"
    assert rows["[limits] thrust_max"].default == "unbounded"
