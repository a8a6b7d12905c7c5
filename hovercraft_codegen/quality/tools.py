"""The analysers and how each is run on a translation unit.

cppcheck with its MISRA C:2012 addon, clang-tidy (bugprone-*, cert-*, clang-analyzer-*), and
gcc's analyser under the strict flags plus `BuildConfig.analysis`, on the host and (for the
float controller and the firmware) with the cross compiler under the embedded flags. The
jobs run two at a time; a tool that is not installed is skipped and named.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from ..toolchain import BuildConfig
from .findings import TOOLS, parse_clang_tidy, parse_cppcheck, parse_gcc
from .sources import Unit

__all__ = ["Job", "jobs", "run_jobs", "missing_tools", "ToolFailure", "CLANG_TIDY_CHECKS"]

BUILD = BuildConfig()
CLANG_TIDY_CHECKS = "-*,bugprone-*,cert-*,clang-analyzer-*"
WORKERS = 2


class ToolFailure(RuntimeError):
    """An analyser failed without saying why in a diagnostic (exit 3)."""


@dataclass(frozen=True)
class Job:
    """One tool on one unit: its command and how its output is read."""

    tool: str
    unit: Unit
    command: tuple[str, ...]
    parse: Callable[[str], list[tuple[str, int, str, str]]]


def _includes(unit: Unit) -> list[str]:
    return [f"-I{folder}" for folder in unit.include]


def _arm_system_includes() -> list[str]:
    """The cross compiler's own and newlib's headers, for clang-tidy on target code."""
    compiler = shutil.which(BUILD.cross_compiler)
    if compiler is None:
        return []
    own = subprocess.run([compiler, "-print-file-name=include"], capture_output=True, text=True,
                         check=False).stdout.strip()
    newlib = Path(compiler).resolve().parents[1] / "lib" / "arm-none-eabi" / "include"
    return [f"-isystem{own}", f"-isystem{newlib}"]


def _cppcheck(unit: Unit, build: Path) -> Job:
    """cppcheck with the MISRA addon; its dump in a folder of its own (`build`): beside the
    source, two jobs in one folder would read each other's dumps."""
    build.mkdir(parents=True, exist_ok=True)
    return Job("cppcheck", unit, (
        "cppcheck", "--addon=misra", "--enable=warning,style,performance,portability",
        f"--cppcheck-build-dir={build}",
        "--std=c99", "--quiet", "--template={file}:{line}:{id}:{message}",
        "--suppress=missingIncludeSystem", "--suppress=*:*fmi2*", *_includes(unit),
        str(unit.path)), parse_cppcheck)


def _clang_tidy(unit: Unit, arm_includes: Sequence[str]) -> Job:
    target = ("--target=arm-none-eabi", "-mcpu=cortex-m4", "-mfloat-abi=hard",
              "-mfpu=fpv4-sp-d16", *arm_includes) if not unit.host else ()
    return Job("clang-tidy", unit, (
        "clang-tidy", "--quiet", f"-checks={CLANG_TIDY_CHECKS}", str(unit.path), "--",
        "-std=c99", *_includes(unit), *target), parse_clang_tidy)


def _gcc(unit: Unit, cross: bool) -> Job:
    compiler, flags = ((BUILD.cross_compiler, BUILD.flags("embedded")) if cross
                       else (BUILD.compiler, BUILD.strict))
    tool = "arm-none-eabi-gcc" if cross else "gcc"
    return Job(tool, unit, (compiler, *flags, *BUILD.analysis, *_includes(unit), "-c",
                            str(unit.path), "-o", "/dev/null"), parse_gcc)


def _executable(tool: str) -> str:
    return {"gcc": BUILD.compiler, "arm-none-eabi-gcc": BUILD.cross_compiler}.get(tool, tool)


def missing_tools() -> list[str]:
    """The analysers not installed."""
    return [tool for tool in TOOLS if shutil.which(_executable(tool)) is None]


def jobs(units: Sequence[Unit], scratch: Path, skipped: Sequence[str] = ()) -> list[Job]:
    """Every tool on every unit it applies to, but for the `skipped` tools; `scratch`, a
    folder for the tools' own files."""
    arm_includes = _arm_system_includes() if "clang-tidy" not in skipped else []
    every = []
    for index, unit in enumerate(units):
        every += [_cppcheck(unit, scratch / f"cppcheck-{index}"), _clang_tidy(unit, arm_includes)]
        every += [_gcc(unit, cross=False)] if unit.host else []
        every += [_gcc(unit, cross=True)] if unit.arm else []
    return [job for job in every if job.tool not in skipped]


def _run(job: Job) -> tuple[Job, list[tuple[str, int, str, str]]]:
    try:
        result = subprocess.run(job.command, capture_output=True, text=True, check=False)
    except OSError as error:
        raise ToolFailure(f"cannot run {job.command[0]}: {error.strerror or error}") from None
    said = result.stdout + result.stderr
    rows = job.parse(said)
    if result.returncode != 0 and not rows:
        raise ToolFailure(f"{job.tool} failed on {job.unit.path} (exit {result.returncode}) "
                          f"without a diagnostic:\n{' '.join(job.command)}\n{said.strip()[:2000]}")
    return job, rows


def run_jobs(every: Sequence[Job]) -> list[tuple[Job, list[tuple[str, int, str, str]]]]:
    """Each job's diagnostics as (file, line, rule, message), two jobs at a time."""
    with ThreadPoolExecutor(max_workers=WORKERS) as pool:
        return list(pool.map(_run, every))
