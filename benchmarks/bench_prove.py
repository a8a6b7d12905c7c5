"""`verify --prove`'s cost: each proof in a fresh process on one core (imports, the tick's
compilation to balls and the flight included), with the prover's progress on stderr; the
targets are the hover ≤ 5 s and the paper's ellipse ≤ 10 min, each proved."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = (  # (name, design, target s or None)
    ("hover (design/examples/point.toml)", ROOT / "design" / "examples" / "point.toml", 5.0),
    ("periodic lap (design/examples/waypoints.toml)", ROOT / "design" / "examples" / "waypoints.toml", None),
    ("paper's ellipse (design/hovercraft.toml)", ROOT / "design" / "hovercraft.toml", 600.0),
)
Row = tuple  # (name, value, unit, target, passed[, floor in the same unit])

CHILD = """
import json, os, sys, time
os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
start = time.perf_counter()
from hovercraft_codegen.design import load_design
from hovercraft_codegen.reports.progress import Progress
from hovercraft_codegen.verification.proof import prove
bar = None
def progress(done, total, note):
    global bar
    bar = bar or Progress("prove", total, "cells")
    bar.update(done, note)
result = prove(load_design(sys.argv[1]), progress=progress)
for step in result.steps:
    print(f"  {step.name}: {step.statement}", file=sys.stderr)
print(json.dumps({"seconds": time.perf_counter() - start, "verdict": result.verdict,
                  "proved": result.proved, "cells": result.cells}))
"""


def _prove(design: Path) -> dict:
    """The child's figures; its stderr (the progress) passes through."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", CHILD, str(design)], cwd=ROOT, check=True,
                          stdout=subprocess.PIPE, text=True)
    return json.loads(done.stdout.splitlines()[-1]) | {"wall": time.perf_counter() - start}


def prove_rows() -> list[Row]:
    """Per case: the whole process's wall time against its target, the ratio, the verdict."""
    rows: list[Row] = []
    for name, design, target in CASES:
        found = _prove(design)
        print(f"prove {name}: {found['verdict']} ({found['cells']} cells)", file=sys.stderr)
        within = target is None or found["wall"] <= target
        rows.append((f"prove {name}", found["wall"], "s", f"≤ {target:g} s" if target else None,
                     within and found["proved"] if target else found["proved"]))
        if target:
            rows.append((f"  ÷ target, {'proved' if found['proved'] else 'NOT PROVED'}",
                         found["wall"] / target, "×", "≤ 1, proved", within and found["proved"]))
    return rows
