"""Simulation, Monte Carlo and tuning timings for `make bench`: each flight in C
against the loop in Python it replaced (before) and against its floor, the C loop alone
(the `fly` calls of the same flights, timed inside them)."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DESIGN = ROOT / "design" / "hovercraft.toml"
CLI = Path(sys.executable).parent / "hovercraft-codegen"
Row = tuple  # (name, value, unit, target, passed, floor)
CANDIDATES = 100   # candidates flown together, as a chunk of `tune` does
BEFORE_CANDIDATES = 10


def _timed(function, repeats: int = 1) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


class _FlyClock:
    """A flight module whose `fly` calls are timed: the C loop alone, the floor."""

    def __init__(self, module):
        self._module, self.seconds = module, 0.0

    def fly(self, *args) -> None:
        start = time.perf_counter()
        self._module.fly(*args)
        self.seconds += time.perf_counter() - start

    def errors(self, *args) -> None:
        self._module.errors(*args)


@contextlib.contextmanager
def _clocked():
    """Every C flight inside the block records its time in the C loop on the clock."""
    from hovercraft_codegen.simulation import sim

    clocks: list[_FlyClock] = []
    load = sim.load_flight

    def timed_load(*args):
        clocks.append(_FlyClock(load(*args)))
        return clocks[-1]

    sim.load_flight = timed_load
    try:
        yield clocks
    finally:
        sim.load_flight = load


def _with_floor(flight, repeats: int) -> tuple[float, float]:
    """(best wall time of `flight`, best time of its C loop alone) over `repeats`."""
    best, floor = float("inf"), float("inf")
    for _ in range(repeats):
        with _clocked() as clocks:
            best = min(best, _timed(flight))
        floor = min(floor, sum(c.seconds for c in clocks))
    return best, floor


def flight_rows(design) -> list[Row]:
    """The 400 s flight in process, and `simulate` end to end from the command line."""
    from hovercraft_codegen.simulation.controller import controller_for, generated_for
    from hovercraft_codegen.simulation.sim import run, simulate

    ctrl = controller_for(design, generated_for(design))
    before = _timed(lambda: run(design, design.scenario("experiment"), ctrl, 400.0, 1,
                                design.simulation.seed))
    after, floor = _with_floor(lambda: simulate(design, duration=400.0, scenario="experiment"), 5)
    rows = [("400 s experiment in process: loop in Python (before)", before, "s", None, None, None),
            ("400 s experiment in process", after, "s", "≤ 0.06 s", after <= 0.06, floor),
            ("  the same, against twice its floor (the C loop)", after / floor, "×", "≤ 2×",
             after <= 2 * floor, None)]
    with tempfile.TemporaryDirectory() as out:
        command = [str(CLI), "simulate", str(DESIGN), "--duration", "400", "--scenario",
                   "experiment", "--out", out]
        subprocess.run(command, check=True, capture_output=True, cwd=ROOT)  # warm the caches
        cli = _timed(lambda: subprocess.run(command, check=True, capture_output=True, cwd=ROOT), 3)
    start = _timed(lambda: subprocess.run([sys.executable, "-c", "import numpy, matplotlib.pyplot"],
                                          check=True), 3)
    rows.append(("`hovercraft-codegen simulate` 400 s with figures, warm", cli, "s", "≤ 2 s",
                 cli <= 2, start))
    rows.append(("  floor: python with numpy and matplotlib.pyplot imported", start, "s", None,
                 None, None))
    return rows


def monte_carlo_rows(design) -> list[Row]:
    """1000 runs of 60 s of `experiment`, and their outputs."""
    from hovercraft_codegen.reports.simulation import write_outputs
    from hovercraft_codegen.simulation.controller import controller_for, generated_for
    from hovercraft_codegen.simulation.sim import run, simulate

    ctrl = controller_for(design, generated_for(design))
    before = _timed(lambda: run(design, design.scenario("experiment"), ctrl, 60.0, 1000,
                                design.simulation.seed))
    results = []
    after, floor = _with_floor(lambda: results.append(
        simulate(design, duration=60.0, scenario="experiment", runs=1000)), 2)
    result = results[-1]
    with tempfile.TemporaryDirectory() as out:
        written = _timed(lambda: write_outputs(result, design, Path(out)))
        series = {"time": result.time, **{f"err_{k}": v for k, v in result.errors.items()}}
        compressed = _timed(lambda: np.savez_compressed(Path(out) / "c.npz", **series))
    return [
        ("Monte Carlo 1000 × 60 s in process: loop in Python (before)", before, "s", None, None,
         None),
        ("Monte Carlo 1000 × 60 s in process", after, "s", "≤ 4 s", after <= 4, floor),
        ("  its outputs (np.savez, histogram, report)", written, "s", None, None, None),
        ("  the same series by np.savez_compressed (before)", compressed, "s", None, None, None),
    ]


@contextlib.contextmanager
def _one_core():
    """This process on one core only (the C loop then runs one thread)."""
    cores = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {max(cores)})
    try:
        yield
    finally:
        os.sched_setaffinity(0, cores)


def tuning_rows(design) -> list[Row]:
    """Candidate flights of 40 s per second, one core (the search: bench_tune.py)."""
    from hovercraft_codegen.emit.kernels import tuning_parameters
    from hovercraft_codegen.simulation.sim import run
    from hovercraft_codegen.simulation.tracking import error_gains
    from hovercraft_codegen.tuning.search import SIM_DURATION, CandidateBatch

    rng = np.random.default_rng(0)
    designs = [design.replace(controller={"k3": float(k3)}) for k3 in rng.uniform(0.8, 3, CANDIDATES)]
    params = np.array([tuning_parameters(d) for d in designs])
    gains = np.array([error_gains(d) for d in designs])

    def fly(n: int, in_c: bool) -> None:
        batch = CandidateBatch(design, params[:n])
        for name in ("nominal", "experiment"):
            run(design, design.scenario(name), batch, SIM_DURATION, n, 1, randomize=False,
                gains=gains[:n], loop=batch.loop if in_c else None)

    fly(2, True)  # build the tuning step's C once
    with _one_core():
        before = 2 * BEFORE_CANDIDATES / _timed(lambda: fly(BEFORE_CANDIDATES, False))
        seconds, floor = _with_floor(lambda: fly(CANDIDATES, True), 3)
    after, floor_rate = 2 * CANDIDATES / seconds, 2 * CANDIDATES / floor
    return [
        ("tuning flights of 40 s per second: CasADi map, Python loop (before)", before,
         "flights/s", None, None, None),
        ("tuning flights of 40 s per second, one core", after, "flights/s", "≥ 200/s",
         after >= 200, floor_rate),
    ]


def simulation_rows() -> list[Row]:
    from hovercraft_codegen.design import load_design
    from hovercraft_codegen.simulation.sim import simulate

    design = load_design(DESIGN)
    simulate(design, duration=5.0, scenario="experiment")  # import, load, build the C loop
    return flight_rows(design) + monte_carlo_rows(design) + tuning_rows(design)


if __name__ == "__main__":
    for name, value, unit, target, passed, _ in simulation_rows():
        verdict = "" if passed is None else ("PASS" if passed else "FAIL")
        print(f"{name:66s} {value:10.3f} {unit:10s} {target or '':10s} {verdict}")
