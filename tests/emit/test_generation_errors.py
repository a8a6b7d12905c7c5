"""A design that cannot be generated says what to change."""

from __future__ import annotations

from hovercraft_codegen.design import dump_design
from tests.running import one_line, run


def test_an_exact_observer_lost_to_rounding_is_not_told_to_raise_the_rate(design, tmp_path, capsys):
    """At 1 MHz main advised "raise the rate"; inside the ranges, the exact observer's slow
    poles can still round to the unit circle, and the advice is the opposite."""
    slow = design.replace(observer={"sigma_v": 0.01, "zeta_v": 1e-4}, loop={"rate_hz": 2000.0})
    path = tmp_path / "slow.toml"
    path.write_text(dump_design(slow))
    code, _, err = run(capsys, "generate", path, "--out", tmp_path / "gen")
    line = one_line(err)
    assert code == 2 and "exact observer is unstable" in line and "lower the rate" in line
    assert "raise the rate" not in line and not (tmp_path / "gen").exists()


def test_an_exact_observer_near_the_end_of_theorem_2_is_told_to_move_zeta(design, tmp_path,
                                                                        capsys):
    """Found by the fuzz test: ζ_v just below 9 puts a pole on the imaginary axis."""
    marginal = design.replace(observer={"zeta_v": 8.999999999999998})
    path = tmp_path / "marginal.toml"
    path.write_text(dump_design(marginal))
    code, _, err = run(capsys, "generate", path, "--out", tmp_path / "gen")
    line = one_line(err)
    assert code == 2 and "move ζ away from 0 and 9" in line and "raise ζ" not in line
