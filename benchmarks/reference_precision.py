"""Precision of the generated float32 reference on long flights, for every example design.

For each kind (design/examples/*.toml) and each hour mark (1 h, 10 h, 24 h): the largest
position error ‖p_d(float32) - p_d(double)‖ over the ticks of one minute from that mark
and over random times in it, with the time given as (ticks, offset)
(`hovercraft_f32_reference_at_time`, what the Python binding passes) and, for comparison,
as a float t (`hovercraft_f32_reference_at`, the time rounded to float32 first). The double
reference is the trajectory evaluated in numpy (`reference_trajectory(design).evaluate`).
Exits 1 when a (ticks, offset) error reaches TARGET.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hovercraft_codegen.analysis.trajectory import reference_trajectory
from hovercraft_codegen.design import load_design
from hovercraft_codegen.runtime.wrapper import load_generated
from hovercraft_codegen.simulation.controller import generated_for

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "design" / "examples").glob("*.toml"))
MARKS = {"1 h": 3600.0, "10 h": 36000.0, "24 h": 86400.0}
TARGET = 1e-5  # m
WINDOW = 60.0  # s after each mark
RANDOM = 2000


def sample_times(design, start: float, rng: np.random.Generator) -> np.ndarray:
    rate = design.loop.rate_hz
    ticks = np.arange(round(start * rate), round((start + WINDOW) * rate) + 1) / rate
    return np.concatenate([ticks, start + rng.uniform(0.0, WINDOW, RANDOM)])


def position_error(ctrl, trajectory, times: np.ndarray) -> float:
    got = np.asarray(ctrl.reference(times).pd, float)
    return float(np.hypot(*(got - trajectory.evaluate(times)[:, :2]).T).max())


def measure(path: Path, rng: np.random.Generator) -> list[tuple[str, str, float, float]]:
    """(kind, mark, error at (ticks, offset), error at float t) per mark."""
    design = load_design(path)
    folder = generated_for(design)
    single = load_generated(folder, precision="single")
    trajectory = reference_trajectory(design)
    rows = []
    for mark, start in MARKS.items():
        times = sample_times(design, start, rng)
        rounded = times.astype(np.float32).astype(float)  # what a float t carries
        exact = position_error(single, trajectory, times)
        as_float = float(np.hypot(*(np.asarray(single.reference(rounded).pd, float)
                                    - trajectory.evaluate(times)[:, :2]).T).max())
        rows.append((design.reference.kind, mark, exact, as_float))
    return rows


def main() -> int:
    rng = np.random.default_rng(0)
    rows = [row for path in EXAMPLES for row in measure(path, rng)]
    print(f"float32 reference vs double, max ‖Δp_d‖ over {WINDOW:g} s of ticks and {RANDOM} "
          "random times after each mark (m)")
    print(f"{'kind':<12} {'mark':>5}  {'(ticks, offset)':>16}  {'float t':>10}  target {TARGET:g}")
    for kind, mark, exact, as_float in rows:
        verdict = "ok" if exact < TARGET else "MISSED"
        print(f"{kind:<12} {mark:>5}  {exact:16.2e}  {as_float:10.2e}  {verdict}")
    return 0 if all(exact < TARGET for _, _, exact, _ in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
