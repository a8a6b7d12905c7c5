"""The embedded quality gate: findings placed in their scope, judged against the deviations
file, the tools' output read, and the verdicts just inside and just outside."""

import shutil
import subprocess
from pathlib import Path

import pytest

from hovercraft_codegen.quality import DEVIATIONS, Deviation, Finding, judge, load_deviations
from hovercraft_codegen.quality.__main__ import main
from hovercraft_codegen.quality.findings import (
    KERNELS_BEGIN,
    KERNELS_END,
    kernel_lines,
    parse_clang_tidy,
    parse_cppcheck,
    parse_gcc,
)
from hovercraft_codegen.quality.gate import scope_of
from hovercraft_codegen.quality.sources import Unit
from hovercraft_codegen.toolchain import BuildConfig

GCC = shutil.which("gcc")
DEVIATED = Deviation("cppcheck", "misra-c2012-11.9", "kernels", "CasADi writes 0 for a null pointer")


def finding(rule="misra-c2012-11.9", scope="kernels", tool="cppcheck", line=40):
    return Finding(tool, rule, "generated/hovercraft_f32.c", line, scope, "misra violation")


def test_a_deviated_finding_holds():
    verdict = judge([finding()], [DEVIATED], ran={"cppcheck"})
    assert verdict.holds and verdict.accepted[DEVIATED] == 1 and not verdict.new


def test_a_finding_of_a_rule_not_deviated_fails_with_file_line_and_rule():
    new = finding(rule="misra-c2012-17.7")
    verdict = judge([finding(), new], [DEVIATED], ran={"cppcheck"})
    assert not verdict.holds and verdict.new == (new,)
    assert str(new).startswith("generated/hovercraft_f32.c:40: cppcheck misra-c2012-17.7 (kernels)")


def test_a_rule_deviated_in_the_kernels_is_not_deviated_in_the_generators_c():
    verdict = judge([finding(scope="generator")], [DEVIATED], ran={"cppcheck"})
    assert not verdict.holds and len(verdict.new) == 1


def test_a_deviation_that_accepts_nothing_fails_but_only_when_its_tool_ran():
    assert judge([], [DEVIATED], ran={"cppcheck"}).unused == (DEVIATED,)
    assert judge([], [DEVIATED], ran={"gcc"}).holds  # cppcheck skipped: not judged


def test_the_kernel_section_is_found_between_its_markers():
    text = "\n".join(["#include <x.h>", KERNELS_BEGIN + " ---- */", "a=1;", KERNELS_END, "int f;"])
    assert list(kernel_lines(text)) == [2, 3]
    assert list(kernel_lines("int f;\n")) == []


def test_a_finding_takes_the_scope_of_its_line(tmp_path):
    source = tmp_path / "hovercraft_f32.c"
    source.write_text("\n".join(["/* stamp */", KERNELS_BEGIN + " */", "k;", KERNELS_END, "api;"]))
    unit = Unit(source, (tmp_path,), True, True, "controller")
    firmware = Unit(tmp_path / "pil_main.c", (), False, True, "firmware")
    assert scope_of([unit], source, 3) == "kernels"
    assert scope_of([unit], source, 5) == "generator"
    assert scope_of([unit], tmp_path / "hovercraft_f32.h", 3) == "generator"
    assert scope_of([unit], tmp_path / "fmi2Functions.h", 3) is None
    assert scope_of([unit], tmp_path / "plant_kernels.h", 3) == "kernels"
    assert scope_of([unit, firmware], tmp_path / "pil_main.c", 3) == "firmware"
    assert scope_of([unit, firmware], tmp_path / "pil_target.h", 3) == "firmware"
    assert scope_of([unit, firmware], source, 5) == "generator"
    binding = Unit(tmp_path / "hovercraft_f32_python.c", (tmp_path,), True, False, "binding")
    assert scope_of([unit, binding], binding.path, 3) == "binding"
    assert scope_of([unit, binding], tmp_path / "hovercraft_f32.h", 3) == "generator"


def test_the_tools_output_is_read():
    assert parse_cppcheck("a.c:12:misra-c2012-10.4:misra violation\nnofile:0:checkersReport:x\n") == [
        ("a.c", 12, "misra-c2012-10.4", "misra violation")]
    tidy = "b.c:3:9: warning: Dereference of null pointer [clang-analyzer-core.NullDereference,cert-x]"
    assert parse_clang_tidy(tidy) == [("b.c", 3, "clang-analyzer-core.NullDereference",
                                       "Dereference of null pointer")]
    gcc = ("c.c:7:20: error: comparing floating-point with '==' or '!=' is unsafe "
           "[-Werror=float-equal]\nc.c:9:1: error: expected ';' before '}' token\n"
           'c.c:11: error: "X" redefined [-Werror]\n')
    assert parse_gcc(gcc) == [("c.c", 7, "-Wfloat-equal", "comparing floating-point with '==' or "
                               "'!=' is unsafe"), ("c.c", 9, "error", "expected ';' before '}' token"),
                              ("c.c", 11, "-Werror", '"X" redefined')]


def test_the_generators_own_c_deviates_nothing():
    """The API's C satisfies every rule: its external functions are called inside its unit
    only through static helpers, and its header defines only macros the programs use."""
    deviations = load_deviations(DEVIATIONS)
    by_scope = {scope: {d.rule for d in deviations if d.scope == scope}
                for scope in ("kernels", "generator")}
    assert by_scope["generator"] == set()
    assert "uninitvar" not in by_scope["kernels"] and "misra-c2012-15.5" not in by_scope["kernels"]
    outside = {d.rule for d in deviations if d.scope in ("fmu", "firmware")}
    assert outside == {"misra-c2012-8.2", "bugprone-easily-swappable-parameters"}
    assert all(len(d.reason.split()) >= 6 for d in deviations)


def test_the_bindings_deviate_only_what_the_c_api_forces():
    """The CPython bindings' C satisfies the rules but for the buffer protocol's void * data
    (11.5); the C APIs' configuration macros come from the build (BuildConfig.python_api),
    not from a #define cppcheck would find unused (2.5)."""
    deviations = load_deviations(DEVIATIONS)
    binding = {(d.tool, d.rule) for d in deviations if d.scope == "binding"}
    assert binding == {("cppcheck", "misra-c2012-11.5")}


@pytest.mark.parametrize("text, expected", [
    ('[[deviation]]\ntool = "cppcheck"\nrule = "x"\nscope = "kernels"\n', "keys"),
    ('[[deviation]]\ntool = "lint"\nrule = "x"\nscope = "kernels"\nreason = "a b c"\n', "unknown"),
    ('[[deviation]]\ntool = "gcc"\nrule = "x"\nscope = "kernels"\nreason = "why"\n', "reason"),
    ('[[deviation]]\ntool = "gcc"\nrule = "x"\nscope = "kernels"\nreason = "a b c"\n' * 2, "twice"),
    ("deviation = [", "cannot read")])
def test_an_unusable_deviations_file_is_refused(tmp_path, text, expected):
    path = tmp_path / "deviations.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=expected):
        load_deviations(path)


def test_bad_arguments_exit_2(tmp_path, capsys):
    assert main(["--fast"]) == 2
    assert main([str(tmp_path)]) == 2
    assert "no generated controller" in capsys.readouterr().err


def test_without_the_tools_the_check_skips_and_says_so(monkeypatch, capsys):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert main([]) == 0
    out = capsys.readouterr().out
    assert "skipped cppcheck, clang-tidy, gcc, arm-none-eabi-gcc" in out and "holds" in out


@pytest.mark.skipif(GCC is None, reason="gcc not installed")
def test_the_analysis_flags_find_a_float_equality(tmp_path):
    """The flags check-c passes to gcc (an independent check: a file written here)."""
    source = tmp_path / "equal.c"
    source.write_text("int same(float a, float b);\nint same(float a, float b) {\n"
                      "    return a == b;\n}\n")
    build = BuildConfig()
    result = subprocess.run([GCC, *build.strict, *build.analysis, "-c", str(source), "-o",
                             str(tmp_path / "equal.o")], capture_output=True, text=True)
    assert result.returncode != 0
    assert parse_gcc(result.stderr)[0][1:3] == (3, "-Wfloat-equal")


def test_the_deviations_file_is_package_data():
    assert DEVIATIONS.parent == Path(__import__("hovercraft_codegen.quality").quality.__file__).parent
