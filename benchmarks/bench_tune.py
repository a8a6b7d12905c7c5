"""The tuning search for `make bench`: the default `tune` end to end on the paper's design
and its winner against the targets (verify exit 0, the 400 s experiment flight passes,
RMSE ‖z1‖ ≤ 0.040 m), and the constrained multi-objective search against the earlier
hand-written one at equal budget, side by side from one run."""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DESIGN = ROOT / "design" / "hovercraft.toml"
CLI = Path(sys.executable).parent / "hovercraft-codegen"
Row = tuple  # (name, value, unit, target, passed, floor)
TARGET_RMSE = 0.040   # m, experiment over 400 s (the paper's gains: 0.0529 m)
TARGET_SECONDS = 60.0
SEED = 0


def _cli(*arguments: str) -> tuple[int, float]:
    """Exit code and wall seconds of one `hovercraft-codegen` command."""
    start = time.perf_counter()
    code = subprocess.run([str(CLI), *arguments], capture_output=True, cwd=ROOT).returncode
    return code, time.perf_counter() - start


def default_tune_rows() -> list[Row]:
    """`hovercraft-codegen tune` as a user runs it, and its winner."""
    from hovercraft_codegen.design import load_design
    from hovercraft_codegen.simulation.sim import simulate

    with tempfile.TemporaryDirectory() as out:
        tuned = Path(out) / "tuned.toml"
        code, seconds = _cli("tune", str(DESIGN), "--out", str(tuned))
        if code != 0:
            return [("`hovercraft-codegen tune` exit code", code, "", "0", False)]
        verified, _ = _cli("verify", str(tuned))
        flight = simulate(load_design(tuned), scenario="experiment").summary
    passed = flight["verdict"] == "pass"
    return [
        ("`hovercraft-codegen tune` (default budget), end to end", seconds, "s",
         f"≤ {TARGET_SECONDS:g} s", seconds <= TARGET_SECONDS),
        ("  its winner: `verify` exit code", verified, "", "0", verified == 0),
        (f"  its winner: experiment {flight['duration_s']:g} s flight verdict ({flight['verdict']})",
         float(passed), "pass", "pass", passed),
        ("  its winner: RMSE ‖z1‖, experiment (paper's gains 0.0529)", flight["rmse_z1"], "m",
         f"≤ {TARGET_RMSE:g} m", flight["rmse_z1"] <= TARGET_RMSE),
    ]


def _measured(design, strategy: str) -> dict[str, float]:
    from hovercraft_codegen.tuning.front import hypervolume, pareto_front
    from hovercraft_codegen.tuning.optimise import optimise
    from hovercraft_codegen.tuning.select import select

    start = time.perf_counter()
    result = optimise(design, seed=SEED, strategy=strategy)
    seconds = time.perf_counter() - start
    winner = select(design, result.candidates).winner
    return {"best": min(c.rmse for c in result.candidates if c.screened),
            "hypervolume": hypervolume(pareto_front(result.candidates)), "seconds": seconds,
            "winner": winner.rmse if winner is not None else float("nan")}


def comparison_rows() -> list[Row]:
    """The default sampler against the earlier search (`--strategy refine`), same budget."""
    from hovercraft_codegen.design import load_design

    design = load_design(DESIGN)
    new, old = _measured(design, "tpe"), _measured(design, "refine")
    budget = design.tuning.budget
    return [
        (f"search, {budget} candidates: TPE / refine, seconds", new["seconds"], "s", None, None,
         old["seconds"]),
        ("  best screened worst-scenario RMSE ‖z1‖ (40 s), TPE (floor: refine)", new["best"],
         "m", "≤ refine", new["best"] <= old["best"], old["best"]),
        ("  the front's hypervolume, TPE (floor: refine)", new["hypervolume"], "m dec",
         "> refine", new["hypervolume"] > old["hypervolume"], old["hypervolume"]),
        ("  the winner's RMSE ‖z1‖ (tracking), TPE (floor: refine)", new["winner"], "m", None,
         None, old["winner"]),
    ]


def tune_rows() -> list[Row]:
    return default_tune_rows() + comparison_rows()
