"""The analysers and how each is run on a translation unit.

cppcheck with its MISRA C:2012 addon, clang-tidy (bugprone-*, cert-*, clang-analyzer-*), and
gcc's analyser under the strict flags plus `BuildConfig.analysis`, on the host and (for the
float controller and the firmware) with the cross compiler under the embedded flags.
cppcheck takes a program's units in one run (its cross-unit rules see every caller), in the
one configuration the builds compile, the others each unit once. The jobs run two at a
time, the longest first; a tool that is not installed is skipped and named.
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
from .sources import Program, Unit

__all__ = ["Job", "jobs", "run_jobs", "missing_tools", "ToolFailure", "CLANG_TIDY_CHECKS"]

BUILD = BuildConfig()
CLANG_TIDY_CHECKS = "-*,bugprone-*,cert-*,clang-analyzer-*"
WORKERS = 2


class ToolFailure(RuntimeError):
    """An analyser failed without saying why in a diagnostic (exit 3)."""


@dataclass(frozen=True)
class Job:
    """One tool on one unit (cppcheck: on a program's units): its command and how its output
    is read."""

    tool: str
    units: tuple[Unit, ...]
    command: tuple[str, ...]
    parse: Callable[[str], list[tuple[str, int, str, str]]]


def _includes(*units: Unit) -> list[str]:
    folders = dict.fromkeys(folder for unit in units for folder in unit.include)
    return [f"-I{folder}" for folder in folders]


def _system_includes(unit: Unit) -> list[str]:
    """The headers not ours (Python's, numpy's) as system includes: the compilers say
    nothing about them."""
    return [f"-isystem{folder}" for folder in unit.system]


def _python_api(units: Sequence[Unit]) -> tuple[str, ...]:
    """The C APIs' configuration macros the bindings are built with (BuildConfig.python_api),
    for the units that include Python's headers."""
    return BUILD.python_api if any(unit.system for unit in units) else ()


def _libraries(units: Sequence[Unit]) -> list[str]:
    """cppcheck's description of the Python C API for a program with a binding (it does not
    read Python's headers: `missingIncludeSystem` is suppressed)."""
    return ["--library=python"] if any(unit.system for unit in units) else []


def _arm_system_includes() -> list[str]:
    """The cross compiler's own and newlib's headers, for clang-tidy on target code."""
    compiler = shutil.which(BUILD.cross_compiler)
    if compiler is None:
        return []
    own = subprocess.run([compiler, "-print-file-name=include"], capture_output=True, text=True,
                         check=False).stdout.strip()
    newlib = Path(compiler).resolve().parents[1] / "lib" / "arm-none-eabi" / "include"
    return [f"-isystem{own}", f"-isystem{newlib}"]


def _cppcheck(program: Program, build: Path) -> Job:
    """cppcheck with the MISRA addon on a program's units together; its dumps in a folder of
    their own (`build`): beside the sources, two jobs in one folder would read each other's.
    One configuration, the one the builds compile (no project define): by default cppcheck
    also checks the configurations of #ifdefs no build defines (CasADi's
    CASADI_CODEGEN_PREFIX, the FMI header's _WIN32 and _MSC_VER), each unit again."""
    build.mkdir(parents=True, exist_ok=True)
    return Job("cppcheck", program.units, (
        "cppcheck", "--addon=misra", "--enable=warning,style,performance,portability",
        f"--cppcheck-build-dir={build}", "--max-configs=1",
        "--std=c99", "--quiet", "--template={file}:{line}:{id}:{message}",
        "--suppress=missingIncludeSystem", "--suppress=*:*fmi2*", *_libraries(program.units),
        *_python_api(program.units),
        *_includes(*program.units),
        *(str(unit.path) for unit in program.units)), parse_cppcheck)


def _clang_tidy(unit: Unit, arm_includes: Sequence[str]) -> Job:
    target = ("--target=arm-none-eabi", "-mcpu=cortex-m4", "-mfloat-abi=hard",
              "-mfpu=fpv4-sp-d16", *arm_includes) if not unit.host else ()
    return Job("clang-tidy", (unit,), (
        "clang-tidy", "--quiet", f"-checks={CLANG_TIDY_CHECKS}", str(unit.path), "--",
        "-std=c99", *_python_api((unit,)), *_includes(unit), *_system_includes(unit), *target),
               parse_clang_tidy)


def _gcc(unit: Unit, cross: bool) -> Job:
    compiler, flags = ((BUILD.cross_compiler, BUILD.flags("embedded")) if cross
                       else (BUILD.compiler, BUILD.strict))
    tool = "arm-none-eabi-gcc" if cross else "gcc"
    return Job(tool, (unit,), (compiler, *flags, *BUILD.analysis, *_python_api((unit,)),
                            *_includes(unit),
                            *_system_includes(unit), "-c", str(unit.path), "-o", "/dev/null"),
               parse_gcc)


def _executable(tool: str) -> str:
    return {"gcc": BUILD.compiler, "arm-none-eabi-gcc": BUILD.cross_compiler}.get(tool, tool)


def missing_tools() -> list[str]:
    """The analysers not installed."""
    return [tool for tool in TOOLS if shutil.which(_executable(tool)) is None]


def jobs(programs: Sequence[Program], scratch: Path, skipped: Sequence[str] = ()) -> list[Job]:
    """cppcheck on every program, the other tools on every unit they apply to (a unit in two
    programs once), but for the `skipped` tools; `scratch`, a folder for the tools' files."""
    arm_includes = _arm_system_includes() if "clang-tidy" not in skipped else []
    every, seen = [], set()
    for index, program in enumerate(programs):
        every.append(_cppcheck(program, scratch / f"cppcheck-{index}"))
        for unit in (u for u in program.units if u.path not in seen):
            seen.add(unit.path)
            every.append(_clang_tidy(unit, arm_includes))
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
        units = ", ".join(str(u.path) for u in job.units)
        raise ToolFailure(f"{job.tool} failed on {units} (exit {result.returncode}) without a "
                          f"diagnostic:\n{' '.join(job.command)}\n{said.strip()[:2000]}")
    return job, rows


# seconds per byte of source, relative to gcc's analyser (measured on the controllers)
_RELATIVE_COST = {"clang-tidy": 4, "cppcheck": 2}


def _cost(job: Job) -> int:
    """A job's expected time, to start the longest first: the bytes of its units' sources,
    times its tool's relative cost."""
    return _RELATIVE_COST.get(job.tool, 1) * sum(unit.path.stat().st_size for unit in job.units)


def run_jobs(every: Sequence[Job]) -> list[tuple[Job, list[tuple[str, int, str, str]]]]:
    """Each job's diagnostics as (file, line, rule, message), two jobs at a time, the longest
    first (so that no long job starts last while the other worker idles)."""
    with ThreadPoolExecutor(max_workers=WORKERS) as pool:
        return list(pool.map(_run, sorted(every, key=_cost, reverse=True)))
