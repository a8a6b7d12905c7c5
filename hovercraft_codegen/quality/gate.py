"""The check itself: stage the units, run the analysers, place each finding in its scope and
judge the findings against the deviations file."""

from __future__ import annotations

import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from ..design import Design
from .findings import Deviation, Finding, Verdict, judge, kernel_lines
from .sources import Unit, programs
from .tools import Job, jobs, missing_tools, run_jobs

__all__ = ["DEVIATIONS", "Report", "check", "findings_of", "scope_of"]

DEVIATIONS = Path(__file__).resolve().parent / "deviations.toml"


@dataclass(frozen=True)
class Report:
    """What the check found and how long it took; `skipped`, the tools not installed."""

    verdict: Verdict
    findings: tuple[Finding, ...]
    skipped: tuple[str, ...]
    seconds: float


@cache
def _kernels(path: Path) -> range:
    return kernel_lines(path.read_text(encoding="utf-8"))


def scope_of(units: Sequence[Unit], path: Path, line: int) -> str | None:
    """Where a finding at `path`:`line` of a job on `units` lies: None in the FMI standard's
    headers (not ours); in a controller by its line; else the scope of the unit at `path`
    (a binding, `*_python.c`, by its unit; CasADi's `plant_kernels.h`, `kernels`), or for a
    header the scope of the job's first unit that is not a controller."""
    if path.name.startswith("fmi2"):
        return None
    if path.name.startswith("plant_kernels"):
        return "kernels"  # CasADi's plant kernels, whose header the plant binding includes
    if path.name.startswith("hovercraft") and not path.name.endswith("_python.c"):
        return "kernels" if path.suffix == ".c" and line in _kernels(path) else "generator"
    own = [u for u in units if u.path == path] or [u for u in units if u.scope != "controller"]
    return own[0].scope if own else "generator"


def _shown(path: Path, staging: Path) -> str:
    """A path as the report names it: relative to the working folder, or to the staging one."""
    for root, prefix in ((staging, "<staged>/"), (Path.cwd(), "")):
        try:
            return prefix + str(path.relative_to(root))
        except ValueError:
            continue
    return str(path)


def findings_of(job: Job, rows: Sequence[tuple[str, int, str, str]], staging: Path) -> list[Finding]:
    """The diagnostics of one job as findings, each in its scope."""
    found = []
    for file, line, rule, message in rows:
        path = Path(file) if Path(file).is_absolute() else (Path.cwd() / file)
        path = path.resolve()
        scope = scope_of(job.units, path, line)
        if scope is not None:
            found.append(Finding(job.tool, rule, _shown(path, staging.resolve()), line, scope,
                                 message))
    return found


def check(generated: Path, design: Design, waypoints: Design,
          deviations: Sequence[Deviation]) -> Report:
    """Every analyser that is installed on every unit, judged against `deviations`."""
    start, skipped = time.monotonic(), tuple(missing_tools())
    with tempfile.TemporaryDirectory(prefix="check-c-") as folder:
        staging = Path(folder)
        every = jobs(programs(generated.resolve(), design, waypoints, staging), staging / "tools",
                     skipped)
        found = [f for job, rows in run_jobs(every) for f in findings_of(job, rows, staging)]
    ran = {job.tool for job in every}
    verdict = judge(found, deviations, ran)
    return Report(verdict, tuple(found), skipped, time.monotonic() - start)
