"""The controller on the emulated Cortex-M4F for `make bench`: instructions per call of the
step and the reference on the paper's ellipse, six waypoints and a hover, the worst-case bound
from the disassembly against them, and the code bytes of each entry point (nm --size-sort)."""

from __future__ import annotations

import shutil
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DESIGN = ROOT / "design" / "hovercraft.toml"
Row = tuple  # (name, value, unit, target, passed, floor)
PATHS = {"ellipse": "", "six waypoints": """
[reference]
kind = "waypoints"
points = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [-0.5, 0.5]]
times = [0.0, 5.0, 11.0, 16.0, 21.0, 26.0, 32.0]
closed = true
""", "hover": '[reference]\nkind = "point"\nposition = [0.5, -0.3]\n'}
# the reference's code: the entry points branch to the static helper that holds the body
REFERENCE_FUNCTIONS = ("hovercraft_f32_reference_at", "hovercraft_f32_reference_at_time",
                       "reference_at_ticks")


def _rows(path: str, summary: dict, trace) -> list[Row]:
    worst, rows = summary["worst_case"], []
    ref, step = summary["instructions_per_reference"], summary["instructions_per_step"]
    rows.append((f"{path}: reference_at instructions (max)", ref["max"], "instr", None, None, None))
    rows.append((f"{path}: step instructions (min .. max {step['max']:.0f})", step["min"], "instr",
                 None, None, None))
    if path == "six waypoints":
        rows.append(("  waypoint reference_at max ≤ step min", ref["max"] / step["min"], "×",
                     "≤ 1", ref["max"] <= step["min"], None))
    for key, name in (("step", "hovercraft_f32_step"), ("reference", "hovercraft_f32_reference_at")):
        instructions, cycles, _ = trace.arrays(name)
        for unit, traced in (("instructions", instructions), ("cycles", cycles)):
            bound, measured = worst[f"worst_case_{unit}"][key], int(traced.max())
            rows.append((f"  worst-case {unit} of {key} (traced max {measured})", bound,
                         unit[:5] if unit == "instructions" else unit, "≥ traced",
                         bound >= measured, None))
    rows.append(("  worst-case tick at 168 MHz, share of the period",
                 worst["worst_case_period_share"], "", "≤ 1", worst["worst_case_period_share"] <= 1,
                 None))
    sizes = summary["function_bytes"]
    rows.append(("  text of hovercraft_f32_step", sizes["hovercraft_f32_step"], "bytes", None, None,
                 None))
    reference = sum(sizes.get(name, 0) for name in REFERENCE_FUNCTIONS)
    rows.append(("  text of the reference (reference_at, _at_time, _at_ticks)", reference, "bytes",
                 None, None, None))
    return rows


def target_rows() -> list[Row]:
    """One short PIL flight per path (skipped without QEMU)."""
    if shutil.which("qemu-system-arm") is None:
        return [("target: qemu-system-arm not installed (make toolchain)", 0, "", None, None, None)]
    from hovercraft_codegen.design import parse_design
    from hovercraft_codegen.pil import fly

    rows, start = [], time.perf_counter()
    base = tomllib.loads(DESIGN.read_text())
    for path, extra in PATHS.items():
        design = parse_design(base | tomllib.loads(extra), f"{path}.toml")
        result = fly(design, scenario="experiment", duration=4.0)
        rows += _rows(path, result.summary, result.trace)
    rows.append(("three PIL flights of 4 s", time.perf_counter() - start, "s", None, None, None))
    return rows
