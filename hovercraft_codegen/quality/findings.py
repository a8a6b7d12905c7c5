"""Findings of the C analysers, where they fall, and the deviations that accept them.

A finding is one diagnostic: the tool, its rule, the file and line, and the scope the line
lies in. A controller source has two scopes: `kernels`, the section CasADi's code generator
wrote (between the markers below), and `generator`, the project's own C around it; the FMU's
wrapper is `fmu`, the PIL firmware `firmware`, the CPython bindings `binding`. The deviations
file accepts a rule in a scope, with a reason; a finding no deviation accepts fails the check,
and so does a deviation that accepts nothing (the source it excused has been fixed: the entry
goes).
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import DesignError

__all__ = ["Finding", "Deviation", "Verdict", "load_deviations", "judge", "parse_cppcheck",
           "parse_clang_tidy", "parse_gcc", "kernel_lines", "SCOPES", "TOOLS",
           "KERNELS_BEGIN", "KERNELS_END"]

TOOLS = ("cppcheck", "clang-tidy", "gcc", "arm-none-eabi-gcc")
SCOPES = ("kernels", "generator", "fmu", "firmware", "binding")
KERNELS_BEGIN = "/* ---- kernels: CasADi's code generator"
KERNELS_END = "/* ---- API ---- */"


@dataclass(frozen=True)
class Finding:
    """One diagnostic of one tool."""

    tool: str
    rule: str
    file: str
    line: int
    scope: str
    message: str = ""

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.tool} {self.rule} ({self.scope}): {self.message}"


@dataclass(frozen=True)
class Deviation:
    """A rule of one tool accepted in one scope, and why."""

    tool: str
    rule: str
    scope: str
    reason: str

    def accepts(self, finding: Finding) -> bool:
        return (self.tool, self.rule, self.scope) == (finding.tool, finding.rule, finding.scope)


@dataclass(frozen=True)
class Verdict:
    """The findings no deviation accepts, the accepted ones by deviation, and the deviations
    that accepted nothing (only judged for tools that ran)."""

    new: tuple[Finding, ...]
    accepted: dict[Deviation, int]
    unused: tuple[Deviation, ...]

    @property
    def holds(self) -> bool:
        return not self.new and not self.unused


def _deviation(entry: object, where: str) -> Deviation:
    if not isinstance(entry, dict) or set(entry) != {"tool", "rule", "scope", "reason"}:
        raise DesignError(f"{where}: expected the keys tool, rule, scope and reason")
    if entry["tool"] not in TOOLS or entry["scope"] not in SCOPES:
        raise DesignError(f"{where}: tool {entry['tool']!r} or scope {entry['scope']!r} unknown "
                          f"(tools: {', '.join(TOOLS)}; scopes: {', '.join(SCOPES)})")
    if not isinstance(entry["reason"], str) or len(entry["reason"].split()) < 3:
        raise DesignError(f"{where}: a deviation needs its reason (a sentence)")
    return Deviation(**entry)


def load_deviations(path: Path) -> tuple[Deviation, ...]:
    """The deviations file's entries ([[deviation]] tables); DesignError when unusable."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise DesignError(f"{path}: cannot read the deviations: {error}") from None
    entries = data.get("deviation", [])
    if set(data) - {"deviation"} or not isinstance(entries, list):
        raise DesignError(f"{path}: expected only [[deviation]] tables")
    found = tuple(_deviation(e, f"{path}: deviation {i + 1}") for i, e in enumerate(entries))
    if len({(d.tool, d.rule, d.scope) for d in found}) != len(found):
        raise DesignError(f"{path}: a rule is deviated twice in the same scope")
    return found


def judge(findings: Iterable[Finding], deviations: Sequence[Deviation],
          ran: Iterable[str]) -> Verdict:
    """Compare `findings` with `deviations`; `ran`, the tools whose findings are complete."""
    accepted = dict.fromkeys(deviations, 0)
    new = []
    for finding in sorted(set(findings), key=lambda f: (f.file, f.line, f.tool, f.rule)):
        deviation = next((d for d in deviations if d.accepts(finding)), None)
        if deviation is None:
            new.append(finding)
        else:
            accepted[deviation] += 1
    ran = set(ran)
    unused = tuple(d for d, n in accepted.items() if n == 0 and d.tool in ran)
    return Verdict(tuple(new), accepted, unused)


def kernel_lines(text: str) -> range:
    """The lines (1-based) of the section CasADi wrote, empty when the markers are missing."""
    lines = text.splitlines()
    begin = next((i for i, line in enumerate(lines) if line.startswith(KERNELS_BEGIN)), None)
    end = next((i for i, line in enumerate(lines) if line.startswith(KERNELS_END)), None)
    return range(0) if begin is None or end is None else range(begin + 1, end + 1)


# {file}:{line}:{id}:{message}, as `tools.cppcheck` asks for it
_CPPCHECK = re.compile(r"^(?P<file>[^:\n]+):(?P<line>\d+):(?P<rule>[\w.-]+):(?P<message>.*)$")
# path:line:column: warning|error: message [check,...] (clang-tidy) or [-Wflag] (gcc)
# the preprocessor's diagnostics have no column ("f.c:7: error: \"X\" redefined [-Werror]")
_DIAGNOSTIC = re.compile(r"^(?P<file>[^:\n]+):(?P<line>\d+):(?:\d+:)? (?:warning|error): "
                         r"(?P<message>.*?)(?: \[(?P<rule>[^\]\s]+)\])?$")
# cppcheck's reports about itself, not about the code
_CPPCHECK_INFORMATION = {"missingIncludeSystem", "checkersReport", "toomanyconfigs",
                         "normalCheckLevelMaxBranches", "unmatchedSuppression"}


def parse_cppcheck(output: str) -> list[tuple[str, int, str, str]]:
    """(file, line, rule, message) of cppcheck's findings."""
    rows = (_CPPCHECK.match(line) for line in output.splitlines())
    return [(m["file"], int(m["line"]), m["rule"], m["message"].strip()) for m in rows
            if m and m["rule"] not in _CPPCHECK_INFORMATION]


def parse_clang_tidy(output: str) -> list[tuple[str, int, str, str]]:
    """(file, line, first check named, message) of clang-tidy's warnings."""
    rows = (_DIAGNOSTIC.match(line) for line in output.splitlines())
    return [(m["file"], int(m["line"]), (m["rule"] or "clang-diagnostic").split(",")[0],
             m["message"]) for m in rows if m]


def parse_gcc(output: str) -> list[tuple[str, int, str, str]]:
    """(file, line, -Wflag, message) of gcc's warnings and errors; -Werror=flag is -Wflag,
    an error without a flag is `error`."""
    found = []
    for m in filter(None, (_DIAGNOSTIC.match(line) for line in output.splitlines())):
        rule = m["rule"] or "error"
        found.append((m["file"], int(m["line"]), rule.replace("-Werror=", "-W"), m["message"]))
    return found
