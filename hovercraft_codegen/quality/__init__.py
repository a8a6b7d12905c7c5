"""The embedded quality gate (`make check-c`): static analysis of every C file the project
emits, judged against a checked-in list of deviations (`deviations.toml`).

`python -m hovercraft_codegen.quality [GENERATED] [DESIGN] [WAYPOINTS]` exits 0 when every
finding is deviated and every deviation still needed, 1 with the new findings (file, line,
tool and rule) or the stale deviations, 2 on unusable input, 3 when a tool fails.
"""

from .findings import Deviation, Finding, Verdict, judge, load_deviations
from .gate import DEVIATIONS, Report, check

__all__ = ["Deviation", "Finding", "Verdict", "judge", "load_deviations", "DEVIATIONS", "Report",
           "check"]
