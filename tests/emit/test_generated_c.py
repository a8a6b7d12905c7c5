"""The checked-in generated C: strict C99 and C++ compiles, the Cortex-M4F cross compile
of the float variant, and a sanitized C harness of the API (tests/c/harness.c)."""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess

import pytest

from hovercraft_codegen.layout import VARIANTS
from hovercraft_codegen.runtime.build import BuildConfig, c_sources

BUILD = BuildConfig()
STRICT_FLAGS = BUILD.strict
ARM_CC = BUILD.cross_compiler
CORTEX_M4 = (*BUILD.flags("embedded"), "-fstack-usage")
SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g")
STACK_LIMIT = 512  # bytes per function on the Cortex-M4F: the step must fit a small task
VARIANT_IDS = [v.prefix for v in VARIANTS]


def run(command: list[str], **kwargs) -> subprocess.CompletedProcess:
    result = subprocess.run(command, capture_output=True, text=True, check=False, **kwargs)
    assert result.returncode == 0, f"{' '.join(command)}\n{result.stdout}{result.stderr}"
    return result


def compiler(name: str) -> str:
    path = shutil.which(name)
    if path is None:  # a failure: the host compilers are required (toolchain tests skip earlier)
        pytest.fail(f"{name} not found; run `make toolchain` (installs gcc-arm-none-eabi)")
    return path


@pytest.mark.parametrize("variant", VARIANTS, ids=VARIANT_IDS)
def test_strict_c99(variant, tmp_path, generated_dir):
    gcc = compiler(BUILD.compiler)
    extra = ("-Wdouble-promotion",) if variant.single else ()
    for source in c_sources(generated_dir, variant):
        run([gcc, *STRICT_FLAGS, *extra, "-c", str(source), "-o", str(tmp_path / "out.o")])


@pytest.mark.parametrize("flag", ["-ffast-math", "-ffinite-math-only"])
@pytest.mark.parametrize("variant", VARIANTS, ids=VARIANT_IDS)
def test_fast_math_stops_the_build(variant, flag, tmp_path, generated_dir):
    """The NaN guard would silently vanish under these flags: the header refuses them."""
    gcc = compiler(BUILD.compiler)
    for source in c_sources(generated_dir, variant):
        command = [gcc, *STRICT_FLAGS, flag, "-c", str(source), "-o", str(tmp_path / "out.o")]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        assert result.returncode != 0, f"{' '.join(command)} compiled"
        errors = [line for line in result.stderr.splitlines() if ": error:" in line]
        assert len(errors) == 1 and "#error" in errors[0], result.stderr
        assert f"{variant.prefix}.h needs IEEE arithmetic" in errors[0]


@pytest.mark.parametrize("variant", VARIANTS, ids=VARIANT_IDS)
def test_cplusplus(variant, tmp_path, generated_dir):
    gxx = compiler("g++")
    for source in c_sources(generated_dir, variant):
        run([gxx, "-x", "c++", "-Wall", "-Wextra", "-Werror", "-c", str(source),
             "-o", str(tmp_path / "out.o")])


def test_both_variants_link_into_one_program(tmp_path, generated_dir):
    """No symbol clashes: the double and the float controller can live in one binary."""
    main = tmp_path / "main.c"
    main.write_text('#include "hovercraft.h"\n#include "hovercraft_f32.h"\n'
                    "int main(void) {\n"
                    "    hovercraft_observer a; hovercraft_f32_observer b;\n"
                    "    hovercraft_measurement y = {{0, 0}, 0, 0};\n"
                    "    hovercraft_f32_measurement z = {{0, 0}, 0, 0};\n"
                    "    return hovercraft_init(&a, &y) | hovercraft_f32_init(&b, &z);\n}\n")
    sources = [str(s) for v in VARIANTS for s in c_sources(generated_dir, v)]
    binary = tmp_path / "both"
    run([compiler(BUILD.compiler), *STRICT_FLAGS, f"-I{generated_dir}", str(main), *sources, "-lm",
         "-o", str(binary)])
    run([str(binary)])


@pytest.fixture(scope="module")
def cortex_m4(tmp_path_factory, generated_dir):
    """The float sources compiled for a Cortex-M4F: (objects, stack usage lines)."""
    cc = compiler(ARM_CC)
    folder = tmp_path_factory.mktemp("arm")
    objects = []
    for source in c_sources(generated_dir, VARIANTS[1]):
        obj = folder / (source.stem + ".o")
        run([cc, *CORTEX_M4, "-c", str(source), "-o", str(obj)], cwd=folder)
        objects.append(obj)
    usage = [line for su in sorted(folder.glob("*.su")) for line in su.read_text().splitlines()]
    return objects, usage


@pytest.mark.toolchain
def test_cortex_m4_float_build(cortex_m4):
    objects, usage = cortex_m4
    assert all(obj.stat().st_size > 0 for obj in objects)
    functions = {}
    for line in usage:
        location, size, kind = line.split("\t")
        functions[location.rsplit(":", 1)[-1]] = int(size)
        assert kind == "static", line  # bounded, known at compile time
    api = {"init", "step", "control_law", "reference_at", "step_batch", "control_law_batch",
           "reference_batch"}
    assert {f"hovercraft_f32_{name}" for name in api} <= set(functions)  # kernels inlined
    worst = max(functions, key=functions.get)
    assert functions[worst] <= STACK_LIMIT, f"{worst}: {functions[worst]} bytes of stack"


@pytest.mark.toolchain
def test_cortex_m4_float_build_is_single_precision(cortex_m4):
    """No double-precision arithmetic (software-emulated on the FPv4-SP) slipped in."""
    objects, _ = cortex_m4
    nm = shutil.which("arm-none-eabi-nm") or pytest.fail("arm-none-eabi-nm not found")
    undefined = set()
    for obj in objects:
        undefined |= set(run([nm, "-u", str(obj)]).stdout.split()) - {"U"}
    doubles = sorted(s for s in undefined if re.match(r"__aeabi_(d|[fil]2d|d2)", s)
                     or s in {"sin", "cos", "floor", "fmin", "fmax", "sqrt", "atan2"})
    assert not doubles, doubles


def _literal(value: float) -> str:
    """A C literal of `value`: its repr, or INFINITY (math.h) for an unlimited torque."""
    return repr(value) if math.isfinite(value) else "INFINITY"


@pytest.fixture(scope="module")
def harness_binaries(tmp_path_factory, design, root, generated_dir):
    """The harness built against each variant with ASan and UBSan (compiled concurrently)."""
    gcc = compiler(BUILD.compiler)
    folder = tmp_path_factory.mktemp("harness")
    ref = design.reference
    macros = [f"-DREF_DX={ref.dx!r}", f"-DREF_DY={ref.dy!r}", f"-DREF_RX={ref.rx!r}",
              f"-DREF_RY={ref.ry!r}", f"-DREF_CX={ref.center[0]!r}",
              f"-DREF_CY=({ref.center[1]!r})", f"-DTORQUE_LIMIT={_literal(design.limits.torque_max)}"]
    harness = root / "tests" / "c" / "harness.c"
    jobs = {}
    for variant in VARIANTS:
        binary = folder / f"harness_{variant.prefix}"
        define = ["-DHARNESS_F32"] if variant.single else []
        strict = [f for f in STRICT_FLAGS if not f.startswith("-O")]
        command = [gcc, *strict, "-O1", *SANITIZE, *define, *macros, f"-I{generated_dir}",
                   str(harness), *map(str, c_sources(generated_dir, variant)), "-lm", "-pthread",
                   "-o", str(binary)]
        jobs[variant.prefix] = (binary, command, subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    binaries = {}
    for prefix, (binary, command, job) in jobs.items():
        out, err = job.communicate(timeout=300)
        assert job.returncode == 0, f"{' '.join(command)}\n{out}{err}"
        binaries[prefix] = binary
    return binaries


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS, ids=VARIANT_IDS)
def test_c_harness_under_sanitizers(harness_binaries, variant):
    env = os.environ | {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
                        "UBSAN_OPTIONS": "print_stacktrace=1"}
    result = subprocess.run([str(harness_binaries[variant.prefix]), "200000"],
                            capture_output=True, text=True, env=env, timeout=300, check=False)
    print(result.stdout)
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stderr == ""
    assert re.search(r"\d+ checks, 0 failed", result.stdout), result.stdout
