"""Simulation, Monte Carlo and tuning timings for `make bench`."""

from __future__ import annotations

import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
Row = tuple[str, float, str, str, bool]


def _timed(function, repeats: int = 1) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def simulation_rows() -> list[Row]:
    from hovercraft_codegen.design import load_design
    from hovercraft_codegen.simulation.sim import simulate
    from hovercraft_codegen.tuning.search import cluster, search

    design = load_design(ROOT / "design" / "hovercraft.toml")
    simulate(design, duration=5.0, scenario="experiment")  # import, load, compile the plant
    flight = _timed(lambda: simulate(design, duration=400.0, scenario="experiment"), repeats=3)
    monte_carlo = _timed(lambda: simulate(design, duration=60.0, scenario="experiment", runs=1000))
    serial = _timed(lambda: search(design, budget=200, seed=0))
    with cluster(workers=2) as client:
        dask = _timed(lambda: search(design, budget=200, seed=0, client=client))
    return [
        ("400 s experiment at 45 Hz, after import (best of 3)", flight, "s", "≤ 0.5 s", flight <= 0.5),
        ("Monte Carlo, 1000 runs of 60 s", monte_carlo, "s", "≤ 30 s", monte_carlo <= 30),
        ("tune, 200 candidates with simulation, serial", serial, "s", "≤ 60 s", serial <= 60),
        ("tune, 200 candidates, local Dask cluster (2 workers, cold)", dask, "s", "≤ 60 s",
         dask <= 60),
    ]


if __name__ == "__main__":
    for name, value, unit, target, passed in simulation_rows():
        print(f"{name:60s} {value:10.3f} {unit:3s} {target:10s} {'PASS' if passed else 'FAIL'}")
