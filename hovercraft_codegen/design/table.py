"""The reference table of the design file's keys, read from the sections' field metadata."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .rules import spelled
from .sections import KIND, REFERENCES, SECTIONS, keys


@dataclass(frozen=True)
class KeyRow:
    """One key of the design file as the reference tables show it."""

    section: str   # "[vehicle]", "[reference] (kind = \"ellipse\")", "[scenario.NAME]"
    key: str
    unit: str
    meaning: str
    allowed: str
    default: str   # "required", or the default as the file would write it

    @property
    def label(self) -> str:
        """The key as the README's table names it: `[vehicle] mass`."""
        head, _, kind = self.section.partition(" ")
        return f"{head} {self.key}" + (f" {kind}" if kind else "")


def _rows(section: str, cls: type, skip: tuple[str, ...] = ()) -> list[KeyRow]:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    rows = []
    for name, spec in keys(cls).items():
        if name in skip:
            continue
        default = fields[name].default
        shown = ("required" if default is dataclasses.MISSING else "none" if default is None
                 else "unbounded" if default in (math.inf, -math.inf)
                 else f'"{default}"' if isinstance(default, str) else spelled(default))
        rows.append(KeyRow(section, name, spec.unit, spec.meaning, spec.rule.allowed, shown))
    return rows


def key_rows() -> list[KeyRow]:
    """Every key of the design file, section by section, [reference] by kind."""
    rows: list[KeyRow] = []
    for section, cls in SECTIONS.items():
        if section == "reference":
            rows.append(KeyRow("[reference]", "kind", "", "the reference's kind", KIND.allowed,
                               "required"))
            for kind, kind_cls in REFERENCES.items():
                rows += _rows(f'[reference] (kind = "{kind}")', kind_cls, skip=("kind",))
            continue
        rows += _rows("[scenario.NAME]" if section == "scenario" else f"[{section}]", cls)
    return rows


def ranges() -> list[tuple[str, str]]:
    """Every key of the design file with what it allows."""
    return [(row.label, row.allowed) for row in key_rows()]


def markdown_table() -> str:
    """The keys as a Markdown table: key, unit, meaning, allowed values, default."""
    lines = ["| key | unit | meaning | allowed | default |", "|---|---|---|---|---|"]
    cells = lambda *texts: "| " + " | ".join(t.replace("|", "\\|") for t in texts) + " |"
    lines += [cells(f"`{r.label}`", r.unit or "–", r.meaning, r.allowed, r.default)
              for r in key_rows()]
    return "\n".join(lines)
