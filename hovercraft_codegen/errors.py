"""The errors of the library, and its warnings gathered as findings.

Each message is one line for the user, naming the value and what is allowed. A message
names the library's own parameter (`eps`, `budget`); the command line adds its flag.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["HovercraftError", "DesignError", "GenerationError", "BuildError", "OutputError",
           "VerdictError", "gathered_warnings"]


class HovercraftError(Exception):
    """Base of every error the library raises on purpose.

    parameter: the argument of the library function the message is about, if any; for a
    message of the form "parameter = value: problem", value (as the message quotes it),
    problem ("must be …") and allowed (what the rule allows, when a rule refused it).
    """

    def __init__(self, message: str, *, parameter: str | None = None, value: str | None = None,
                 allowed: str | None = None, problem: str | None = None):
        super().__init__(message)
        self.parameter = parameter
        self.value = value
        self.allowed = allowed
        self.problem = problem or (f"must be {allowed}" if allowed else None)


class DesignError(HovercraftError, ValueError):
    """A design file or argument that cannot be used (the command line exits 2)."""


class GenerationError(HovercraftError):
    """The design is valid but code cannot be generated for it (exit 2)."""


class BuildError(HovercraftError, RuntimeError):
    """A compiler invocation failed; the message carries its diagnostics."""


class OutputError(HovercraftError, OSError):
    """An output that cannot be written or may not be replaced (exit 2).

    forcible: replacing it anyway (force=True) would succeed, deleting files of others.
    """

    def __init__(self, message: str, *, path: Path, forcible: bool = False):
        super().__init__(message, parameter="out")
        self.path = path
        self.forcible = forcible


class VerdictError(HovercraftError):
    """The input was usable and the work done, but its result fails its own check: no
    tuned candidate is eligible, or the winner fails re-verification (exit 1)."""


@contextmanager
def gathered_warnings() -> Iterator[list[str]]:
    """Collect the warnings raised inside the block (numpy's RuntimeWarnings among them)
    instead of printing them: yields a list that holds, after the block, one line per
    distinct warning, with its count."""
    found: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield found
    counts: dict[str, int] = {}
    for w in caught:
        line = f"{w.category.__name__}: {str(w.message).splitlines()[0] if str(w.message) else ''}"
        counts[line] = counts.get(line, 0) + 1
    found += [line if n == 1 else f"{line} ({n} times)" for line, n in counts.items()]
