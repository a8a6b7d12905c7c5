"""Processor in the loop: the firmware on QEMU's Cortex-M4F, the link, the image checks, the
cycle model and the command."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from hovercraft_codegen.cli import main
from hovercraft_codegen.pil import REPLAY_TOLERANCE, fly
from hovercraft_codegen.pil.cost import cycles
from hovercraft_codegen.pil.flight import _verdict
from hovercraft_codegen.pil.image import Image, is_soft_double
from hovercraft_codegen.pil.link import protocol
from hovercraft_codegen.toolchain import BuildConfig

QEMU = shutil.which("qemu-system-arm")
BUILD = BuildConfig()
ARM_CC = shutil.which(BUILD.cross_compiler)


def needs_qemu(test):
    """A flight on the emulated core: slow, and skipped (with the reason) without QEMU."""
    skip = pytest.mark.skipif(
        QEMU is None or ARM_CC is None,
        reason="qemu-system-arm or arm-none-eabi-gcc not installed (`make toolchain` installs "
               "both with apt-get): the processor-in-the-loop flight needs the emulated Cortex-M4F")
    return pytest.mark.slow(pytest.mark.toolchain(skip(test)))


def test_protocol_header_matches_the_host_frames():
    p = protocol()
    assert p["VERSION"] == 2 and p["STEP_BYTES"] == 20 and p["COMMAND_BYTES"] == 60
    assert p["OBSERVER_BYTES"] == 4 + 4 * 10  # status, then the observer struct with `missed`


@pytest.mark.parametrize("name, expected", [
    ("__aeabi_dmul", True), ("__aeabi_dadd", True), ("__aeabi_f2d", True), ("__aeabi_i2d", True),
    ("__aeabi_d2f", True), ("__muldf3", True), ("__extendsfdf2", True),
    ("__aeabi_fmul", False), ("__aeabi_idiv", False), ("sinf", False), ("memcpy", False)])
def test_soft_double_names(name, expected):
    assert is_soft_double(name) is expected


@pytest.mark.toolchain
def test_a_double_reachable_from_the_step_is_found(tmp_path):
    source = tmp_path / "leak.c"
    source.write_text(
        "float helper(float x) { return (float)((double)x * 1.000000001); }\n"
        "float hovercraft_f32_step(float x) { return helper(x) + 1.0F; }\n"
        "float hovercraft_f32_reference_at(float x) { return x * 2.0F; }\n"
        "float unrelated(float x) { return (float)((double)x / 3.0); }\n")
    elf = tmp_path / "leak.elf"
    subprocess.run([ARM_CC, "-O2", *BUILD.cortex_m4, "-fno-inline", "-nostdlib",
                    "-Wl,-e,hovercraft_f32_step", str(source), "-lgcc", "-o", str(elf)], check=True)
    image = Image(elf)
    found = image.soft_double_calls()
    assert "__aeabi_dmul" in found and "__aeabi_f2d" in found
    assert "__aeabi_ddiv" not in found  # only in `unrelated`, which nothing reaches
    assert image.soft_double_calls(("hovercraft_f32_reference_at",)) == []


def test_cycle_model_follows_the_reference_manual():
    assert cycles("vdiv.f32", "s0, s1, s2", taken=True, after_memory=False) == 14
    assert cycles("vfma.f32", "s0, s1, s2", taken=True, after_memory=False) == 3
    assert cycles("vpush", "{d8-d12}", taken=True, after_memory=False) == 11
    # a taken branch (and a pop of pc) refills the pipeline: 2 cycles more
    assert cycles("pop", "{r4, r5, pc}", taken=True, after_memory=False) == 4 + 2
    assert cycles("ldr.w", "r0, [r1]", taken=True, after_memory=False) == 2
    assert cycles("vldr", "s0, [r1]", taken=True, after_memory=True) == 1
    assert cycles("bne.n", "0x10", taken=True, after_memory=False) == 1 + 2
    assert cycles("bne.n", "0x10", taken=False, after_memory=False) == 1
    assert cycles("vmovmi.f32", "s0, s1", taken=True, after_memory=False) == 1


def test_the_replay_tolerance_is_4096_float32_ulps_of_the_limit():
    assert REPLAY_TOLERANCE == 4096 * 2.0**-23 == pytest.approx(4.883e-4, rel=1e-3)


def test_verdict_fails_beyond_the_thresholds():
    """The replay's absolute differences decide, just inside and just outside their
    tolerance; the closed loops' drift, however large, does not."""
    allowed = {"T": 1e-3, "tau": 1e-4}
    summary = {"max_replay_difference": {"T": 1.001e-3, "tau": 0.999e-4}, "replay_tolerance": allowed,
               "max_position_difference_m": 0.5, "max_command_difference": {"T": 0.3, "tau": 0.2},
               "cycles": {"period_share_max_flash_bound": 0.01}, "stack_bytes": 96,
               "stack_reserved_bytes": 8192, "target_finite": True, "host_finite": True}
    failures = _verdict(summary, ["__aeabi_dmul"])
    assert len(failures) == 2 and failures[0].startswith("T differs") and "__aeabi_dmul" in failures[1]
    summary |= {"max_replay_difference": {"T": 0.999e-3, "tau": 1.001e-4}}
    assert [f.split()[0] for f in _verdict(summary, [])] == ["tau"]
    summary |= {"max_replay_difference": {"T": 0.999e-3, "tau": 0.999e-4}}
    assert _verdict(summary, []) == []


@pytest.fixture(scope="module")
def flight(design):
    return fly(design, scenario="experiment", duration=10.0)


@needs_qemu
def test_the_target_closes_the_loop(flight):
    s = flight.summary
    assert s["verdict"] == "pass", s["failures"]
    # the closed-loop flight, then the replay of the host's measurements: every call counted
    assert s["ticks"] == 450 and s["calls"] == 900 and len(flight.step_instructions) == 900
    # float32 with newlib's libm on the target: close to the host, never bit-identical
    for name, limit in (("T", 2.0), ("tau", 0.2)):
        assert s["replay_tolerance"][name] == pytest.approx(REPLAY_TOLERANCE * limit)
        assert 0 < s["max_replay_difference"][name] < s["replay_tolerance"][name] / 4
    assert 0 < s["max_position_difference_m"] < 1e-3
    # the plant flew the target's commands: its trajectory is the target's, not the host's
    assert not np.array_equal(flight.target.state, flight.host.state)
    assert np.all(np.isfinite(flight.target.state))


@needs_qemu
def test_cost_is_counted_on_the_core(flight):
    s = flight.summary
    for key in ("instructions_per_step", "instructions_per_reference"):
        assert 50 < s[key]["min"] <= s[key]["mean"] <= s[key]["max"] < 5000
    assert s["trace_agreement_instructions"] <= 8
    c = s["cycles"]
    assert s["instructions_per_step"]["max"] <= c["cycles_per_step"]["max"] \
        <= c["cycles_per_tick_flash_bound"]["max"]
    assert 0 < c["period_share_max"] < 0.01
    assert 32 <= s["stack_bytes"] < 1024 and s["soft_double_calls"] == []
    assert s["text_bytes"] > s["controller_code_bytes"] > 2000


@needs_qemu
def test_the_coasting_path_is_counted_on_the_core(design):
    """Over the radio link the target coasts: its step's instructions on that path are
    counted apart, and fewer than with a measurement (no correction to compute)."""
    paths = fly(design, scenario="radio", duration=4.0).summary["instructions_per_step_by_path"]
    assert paths["coasting"] is not None and paths["safe"] is None
    assert 50 < paths["coasting"]["mean"] < paths["measured"]["mean"] < 5000


@needs_qemu
def test_pil_command_writes_its_outputs(tmp_path, capsys):
    out = tmp_path / "pil"
    assert main(["pil", "--duration", "2", "--out", str(out)]) == 0
    summary = json.loads((out / "pil.json").read_text())
    for key in ("instructions_per_step", "instructions_per_reference"):
        assert set(summary[key]) == {"min", "mean", "max"}
    assert set(summary["max_command_difference"]) == set(summary["max_replay_difference"]) == \
        {"T", "tau"}
    for key in ("max_position_difference_m", "stack_bytes", "text_bytes"):
        assert summary[key] > 0
    assert summary["verdict"] == "pass"
    assert (out / "pil.png").stat().st_size > 10_000
    out, err = capsys.readouterr()
    assert "instructions per `hovercraft_f32_step`" in out
    assert "warning" not in err  # the emulator's pipes closed (a ResourceWarning leaked once)


def test_pil_command_refuses_an_unknown_scenario(tmp_path, capsys):
    assert main(["pil", "--scenario", "nope", "--out", str(tmp_path)]) == 2
    assert "nope" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


@pytest.mark.toolchain
@pytest.mark.skipif(ARM_CC is None, reason="arm-none-eabi-gcc not installed (`make toolchain`)")
def test_a_missing_emulator_is_unusable_input_not_a_crash(tmp_path, capsys, monkeypatch):
    """Exit 2 with one line naming QEMU and how to install it; nothing written."""
    import hovercraft_codegen.pil.link as link

    real_which = link.shutil.which
    monkeypatch.setattr(link.shutil, "which", lambda name: None if name == link.QEMU else
                        real_which(name))
    assert main(["pil", "--duration", "1", "--out", str(tmp_path / "pil")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "qemu-system-arm not found; run `make toolchain`" in err
    assert not (tmp_path / "pil").exists()


@pytest.mark.parametrize("error, code", [
    ("the target faulted: exception 3 at pc 0x00000400", 1),  # the firmware failed: a finding
    ("mismatch", 3)])                                           # host and firmware disagree: a bug
def test_a_failing_target_is_a_verdict_and_a_link_mismatch_a_bug(tmp_path, capsys, monkeypatch,
                                                                 error, code):
    import hovercraft_codegen.pil as pil
    from hovercraft_codegen.pil.link import LinkMismatch, PilError

    def failing(*args, **kwargs):
        raise PilError(error) if code == 1 else LinkMismatch(error)

    monkeypatch.setattr(pil, "fly", failing)
    assert main(["pil", "--duration", "1", "--out", str(tmp_path / "pil")]) == code
    err = capsys.readouterr().err
    assert error in err and err.count("\n") == 1 and not (tmp_path / "pil").exists()


SIX_WAYPOINTS = """
[reference]
kind = "waypoints"
points = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [-0.5, 0.5]]
times = [0.0, 5.0, 11.0, 16.0, 21.0, 26.0, 32.0]
closed = true
"""


@needs_qemu
@pytest.mark.parametrize("path", ["ellipse", "six waypoints"])
def test_the_pil_verdict_is_the_same_for_every_seed(design, path):
    """Ten noise seeds on two paths: the two closed loops drift apart by different amounts
    (on the waypoints, by 1e-2 of the command at some seeds), the replay's verdict holds."""
    import tomllib

    from hovercraft_codegen.design import parse_design

    if path != "ellipse":
        data = tomllib.loads(Path(design.source).read_text()) | tomllib.loads(SIX_WAYPOINTS)
        design = parse_design(data, "six_waypoints.toml")
    for seed in range(1, 11):
        s = fly(design, scenario="experiment", duration=4.0, seed=seed).summary
        assert s["verdict"] == "pass", (seed, s["failures"])


HOVER = '[reference]\nkind = "point"\nposition = [0.5, -0.3]\n'


def _bound_holds(result):
    """The worst-case bound (from the disassembly) against every call the trace measured."""
    s = result.summary
    worst = s["worst_case"]
    assert "unbounded" not in worst, worst
    for key, name in (("step", "hovercraft_f32_step"), ("reference", "hovercraft_f32_reference_at")):
        instructions, cycles_ = result.trace.arrays(name)[:2]
        assert len(instructions) == s["calls"]
        assert worst["worst_case_instructions"][key] >= instructions.max()
        assert s["worst_case_cycles"][key] >= cycles_.max() >= instructions.max()
    assert 0 < worst["worst_case_period_share"] < 0.01
    assert set(worst["measured_library_calls"]) <= {"sinf", "cosf"}


@needs_qemu
def test_the_worst_case_bound_holds_on_the_ellipse(flight):
    _bound_holds(flight)
    assert flight.summary["function_bytes"]["hovercraft_f32_step"] > 1000


@needs_qemu
@pytest.mark.parametrize("path", ["six waypoints", "hover"])
def test_the_worst_case_bound_holds_on_a_waypoint_path_and_a_hover(design, path):
    import tomllib

    from hovercraft_codegen.design import parse_design

    data = tomllib.loads(Path(design.source).read_text())
    data |= tomllib.loads(SIX_WAYPOINTS if path != "hover" else HOVER)
    result = fly(parse_design(data, f"{path}.toml"), scenario="experiment", duration=4.0)
    assert result.summary["verdict"] == "pass", result.summary["failures"]
    _bound_holds(result)
    if path != "hover":  # the Horner reference costs less than the cheapest step
        assert result.reference_instructions.max() <= result.step_instructions.min()
