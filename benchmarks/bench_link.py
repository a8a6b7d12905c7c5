"""The radio link for `make bench`: the generated step with coasting and the gate against
the step before them (built from git), and the tracking error of the paper's design over a
lossy link and through outliers, beside the step's earlier safe-on-loss behaviour and the
flight without the gate."""

from __future__ import annotations

import dataclasses
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DESIGN = ROOT / "design" / "hovercraft.toml"
Row = tuple  # (name, value, unit, target, passed, floor)
SPEED_TARGET, LOSS_TARGET, OUTLIER_TARGET = 1.2, 1.5, 1.2


def _before_coasting(folder: Path) -> Path:
    """generated/ as it was before the step coasted: the parent of the commit that brought
    HOVERCRAFT_COASTING into the header, written into `folder`."""
    git = ["git", "-C", str(ROOT)]
    commit = subprocess.run([*git, "log", "--format=%H", "--reverse", "-S", "HOVERCRAFT_COASTING",
                             "--", "generated/hovercraft.h"], check=True, capture_output=True,
                            text=True).stdout.split()[0]
    for name in ("hovercraft.c", "hovercraft.h"):
        text = subprocess.run([*git, "show", f"{commit}^:generated/{name}"], check=True,
                              capture_output=True, text=True).stdout
        (folder / name).write_text(text)
    return folder


def speed_rows(c_timings) -> list[Row]:
    with tempfile.TemporaryDirectory() as scratch:
        before = c_timings(_before_coasting(Path(scratch)))["step"][0]
    now = c_timings()
    ratio = now["step"][0] / before
    return [("C step before coasting (git)", before, "ns", None, None, None),
            ("C step with coasting and gate", now["step"][0], "ns", None, None, None),
            ("  ratio to the step before coasting", ratio, "×", f"≤ {SPEED_TARGET}×",
             ratio <= SPEED_TARGET, None),
            ("C step, 3 ticks in 8 coasting", now["step_lossy"][0], "ns", None, None, None)]


def _flight(design, scenario) -> dict:
    from hovercraft_codegen.simulation.sim import simulate

    design = dataclasses.replace(design, scenarios=(*design.scenarios, scenario))
    return simulate(design, scenario=scenario.name).summary


def flight_rows() -> list[Row]:
    """RMSE ‖z1‖ over the steady state of the 400 s experiment, each flight against the
    clean one: lossy (loss 0.1, bursts of 3) and with outliers (0.01 of 0.5 m)."""
    from hovercraft_codegen.design import load_design

    design = load_design(DESIGN)
    experiment = design.scenario("experiment")
    lossy = dataclasses.replace(experiment, name="lossy", loss=0.1, loss_burst=3.0)
    spiky = dataclasses.replace(experiment, name="spiky", outliers=0.01, outlier_m=0.5)
    clean = _flight(design, dataclasses.replace(experiment, name="clean"))["rmse_z1"]
    rows: list[Row] = [("RMSE z1, experiment", clean * 1e3, "mm", None, None, None)]
    for label, flight, target in (
            ("loss 0.1 in bursts of 3, coasting", _flight(design, lossy), LOSS_TARGET),
            ("  the same, safe command on loss (max_coast 0)",
             _flight(design.replace(loop={"max_coast": 0, "innovation_gate": 0.0}), lossy), None),
            ("outliers 0.01 of 0.5 m, gate", _flight(design, spiky), OUTLIER_TARGET),
            ("  the same without the gate",
             _flight(design.replace(loop={"innovation_gate": 0.0}), spiky), None)):
        ratio = flight["rmse_z1"] / clean
        verdict = flight["verdict"]
        passed = None if target is None else (ratio <= target and verdict == "pass")
        rows.append((f"RMSE z1, {label} ({verdict})", flight["rmse_z1"] * 1e3, "mm",
                     None if target is None else f"≤ {target}× & pass", passed, clean * 1e3))
    return rows


def link_rows(c_timings) -> list[Row]:
    return speed_rows(c_timings) + flight_rows()
