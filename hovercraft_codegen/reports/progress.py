"""Progress of a long command: a tqdm bar on a terminal; elsewhere (a log, CI, a pipe)
nothing, unless asked (`plain`): then a plain line on stderr at every tenth of the work."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """`with Progress("tune", 200, "candidates") as p: ... p.update(n, note)`; off a
    terminal it prints only with `plain` (the user asked for progress)."""

    def __init__(self, label: str, total: int, unit: str, *, stream: TextIO | None = None,
                 terminal: bool | None = None, steps: int = 10, plain: bool = False):
        self.label, self.total, self.unit = label, max(total, 1), unit
        self.stream = stream if stream is not None else sys.stderr
        self.terminal = self.stream.isatty() if terminal is None else terminal
        self.steps, self.done, self._next_line = steps, 0, 1
        self.plain = plain and not self.terminal
        self._start = time.perf_counter()
        self._bar = None
        if self.terminal:
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit=unit, desc=label, file=self.stream, leave=False)
        elif self.plain:
            print(f"{label}: 0/{total} {unit}", file=self.stream, flush=True)

    def update(self, n: int = 1, note: str = "") -> None:
        """`n` more units done; `note` says what was just finished."""
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
            return
        if not self.plain:
            return
        reached = self.done * self.steps // self.total
        if reached >= self._next_line:
            self._next_line = reached + 1
            elapsed = time.perf_counter() - self._start
            detail = f" ({note})" if note else ""
            print(f"{self.label}: {self.done}/{self.total} {self.unit}, {elapsed:.0f} s{detail}",
                  file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
