"""`python -m hovercraft_codegen.quality`: the check, its findings and its verdict."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from ..design import load_design
from ..errors import HovercraftError
from .findings import Verdict, load_deviations
from .gate import DEVIATIONS, Report, check
from .tools import ToolFailure

USAGE = "usage: python -m hovercraft_codegen.quality [GENERATED] [DESIGN] [WAYPOINTS]"
DEFAULTS = ("generated", "design/hovercraft.toml", "design/examples/waypoints.toml")


def _summary(report: Report) -> list[str]:
    lines = [f"check-c: {len(report.findings)} findings in {report.seconds:.1f} s"]
    for deviation, count in report.verdict.accepted.items():
        if count:
            lines.append(f"  deviated: {deviation.tool} {deviation.rule} ({deviation.scope}) x{count}")
    if report.skipped:
        lines.append(f"check-c: skipped {', '.join(report.skipped)}: not installed "
                     "(`make toolchain` installs them)")
    return lines


def _failures(verdict: Verdict) -> list[str]:
    lines = [f"new finding: {finding}" for finding in verdict.new]
    lines += [f"stale deviation: {d.tool} {d.rule} ({d.scope}) accepts no finding; remove it "
              f"from {DEVIATIONS.name}" for d in verdict.unused]
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """Run the check on the arguments (or the defaults); the exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) > len(DEFAULTS) or any(a.startswith("-") for a in args):
        print(USAGE, file=sys.stderr)
        return 2
    generated, design, waypoints = map(Path, [*args, *DEFAULTS[len(args):]])
    try:
        if not (generated / "hovercraft.c").is_file():
            raise FileNotFoundError(f"{generated}: no generated controller; run `make generate`")
        report = check(generated, load_design(design), load_design(waypoints),
                       load_deviations(DEVIATIONS))
    except (HovercraftError, FileNotFoundError) as error:
        print(f"check-c: {error}", file=sys.stderr)
        return 2
    except ToolFailure as error:
        print(f"check-c: {error}", file=sys.stderr)
        return 3
    print("\n".join(_summary(report)))
    failures = _failures(report.verdict)
    print("\n".join(failures), file=sys.stderr) if failures else print("check-c: holds")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
