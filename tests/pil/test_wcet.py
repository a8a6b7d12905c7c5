"""The worst-case bound from the disassembly: a hand-written Cortex-M4F program whose longest
path is counted here from the Technical Reference Manual's timings, loops and calls."""

import shutil
import subprocess

import pytest

from hovercraft_codegen.pil.image import Image
from hovercraft_codegen.pil.wcet import Bound, Unbounded, bound_failures, function_bound
from hovercraft_codegen.toolchain import BuildConfig

BUILD = BuildConfig()
ARM_CC = shutil.which(BUILD.cross_compiler)
needs_cc = pytest.mark.skipif(ARM_CC is None, reason="arm-none-eabi-gcc not installed "
                              "(`make toolchain` installs it)")

PROGRAM = """
    .syntax unified
    .thumb
    .macro function name
    .global \\name
    .type \\name, %function
    .endm
    function two_divisions
two_divisions:          @ cmp 1, beq not taken 1, 2 x vdiv 14, bx lr 1 + refill 2
    cmp r0, #0
    beq 1f
    vdiv.f32 s0, s0, s1
    vdiv.f32 s0, s0, s1
1:  bx lr
    .size two_divisions, .-two_divisions
    function calls_it
calls_it:               @ push 1 + 1, bl 1 + 2, the callee, pop {pc} 1 + 1 + 2
    push {lr}
    bl two_divisions
    pop {pc}
    .size calls_it, .-calls_it
    function counts_down
counts_down:
1:  subs r0, r0, #1
    bne 1b
    bx lr
    .size counts_down, .-counts_down
    function calls_a_loop
calls_a_loop:
    push {lr}
    bl counts_down
    pop {pc}
    .size calls_a_loop, .-calls_a_loop
    function indirect
indirect:
    blx r1
    bx lr
    .size indirect, .-indirect
"""


@pytest.fixture(scope="module")
def image(tmp_path_factory):
    folder = tmp_path_factory.mktemp("wcet")
    (folder / "program.s").write_text(PROGRAM)
    elf = folder / "program.elf"
    subprocess.run([ARM_CC, *BUILD.cortex_m4, "-nostdlib", "-Wl,-e,calls_it", "-Wl,--no-gc-sections",
                    str(folder / "program.s"), "-o", str(elf)], check=True)
    return Image(elf)


@needs_cc
def test_the_longest_path_of_a_branch(image):
    assert function_bound(image, "two_divisions") == Bound(5, 1 + 1 + 14 + 14 + 3)


@needs_cc
def test_a_call_costs_its_callee(image):
    assert function_bound(image, "calls_it") == Bound(3 + 5, 2 + 3 + 33 + 4)


@needs_cc
def test_a_loop_has_no_bound_but_a_library_loop_is_a_measured_call(image):
    with pytest.raises(Unbounded, match="counts_down: a loop"):
        function_bound(image, "calls_a_loop")
    measured = {"counts_down": Bound(10, 20)}
    assert function_bound(image, "calls_a_loop", measured=measured) == Bound(3 + 10, 2 + 3 + 20 + 4)
    with pytest.raises(Unbounded, match="a loop"):  # the controller's own code must be loop-free
        function_bound(image, "calls_a_loop", ours={"calls_a_loop", "counts_down"}, measured=measured)


@needs_cc
def test_an_indirect_call_has_no_bound(image):
    with pytest.raises(Unbounded, match="indirect"):
        function_bound(image, "indirect")


def test_the_bound_fails_just_below_a_measured_call():
    worst = {"worst_case_instructions": {"step": 500, "reference": 300},
             "worst_case_cycles": {"step": 800, "reference": 450}, "worst_case_period_share": 0.5}
    assert bound_failures(worst, {"step": (500, 800), "reference": (300, 450)}) == []
    failures = bound_failures(worst, {"step": (501, 800), "reference": (300, 451)})
    assert len(failures) == 2 and failures[0].startswith("the worst-case bound of step (500")
    assert bound_failures(worst | {"worst_case_period_share": 1.01}, {}) == [
        "the worst-case tick does not fit the loop period"]
    assert bound_failures({"unbounded": "f: a loop at 0x10"}, {}) == [
        "no worst-case bound: f: a loop at 0x10"]
