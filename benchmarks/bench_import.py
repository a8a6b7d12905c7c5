"""What a user of the generated controller waits for before the first call into C, in a
fresh interpreter, for `make bench`; the target includes loading none of the generator's
modules (SymPy, CasADi, python-control, SciPy, matplotlib)."""

from __future__ import annotations

import subprocess
import sys
import time

Row = tuple[str, float, str, str | None, bool | None]
GENERATOR = ("sympy", "casadi", "control", "scipy", "matplotlib")
LOAD = ("import sys, hovercraft_codegen as h; h.load_generated(); "
        f"print([m for m in {GENERATOR!r} if m in sys.modules])")
REPEATS = 7


def _best(code: str) -> tuple[float, str]:
    """Best wall time of `python -c code` over REPEATS runs (after a warm-up), and its output."""
    best, out = float("inf"), ""
    for _ in range(REPEATS + 1):
        start = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                             text=True).stdout.strip()
        best = min(best, time.perf_counter() - start)
    return best, out


def import_rows() -> list[Row]:
    load_s, loaded = _best(LOAD)
    numpy_s, _ = _best("import numpy")
    return [(f"import hovercraft_codegen; load_generated() (warm cache), loads {loaded}",
             load_s, "s", "≤ 0.5 s", load_s <= 0.5 and loaded == "[]"),
            ("import numpy (the floor)", numpy_s, "s", None, None)]
