"""`hovercraft-codegen verify` end to end (the design's scenarios flown too), with an empty derivation cache (cold) and with
the cache written by that run (warm), beside the imports it cannot avoid; and what a fresh
Dask worker of `tune` spends obtaining the derivations, with the cache and without."""

from __future__ import annotations

import logging
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DESIGN = ROOT / "design" / "hovercraft.toml"
CLI = Path(sys.executable).with_name("hovercraft-codegen")
COLD_REPEATS = 3
WARM_REPEATS = 7
COLD_TARGET, WARM_RATIO, WORKER_TARGET = 6.0, 2.0, 1.0
Row = tuple  # (name, value, unit, target, passed[, floor in the same unit])

# what `tune` derives on each worker: the certificate, the sampled observer, the law
DERIVATIONS = """
import time
from hovercraft_codegen.analysis.conditions import theta_coefficient_expressions
from hovercraft_codegen.symbolic.backstepping import control_law
from hovercraft_codegen.symbolic.observer import error_dynamics, lyapunov_closed_form, scalar_matrix
from hovercraft_codegen.symbolic.observer_form import observer_form
start = time.perf_counter()
theta_coefficient_expressions(); control_law(); observer_form(); lyapunov_closed_form()
for name in ("v", "omega"):
    error_dynamics(name, 2); scalar_matrix(name, 2)
print(time.perf_counter() - start)
"""


def _run(command: list[str], cache: Path) -> tuple[float, float]:
    """(wall s, CPU s of the child) of one run with HOVERCRAFT_CODEGEN_CACHE=cache."""
    env = os.environ | {"HOVERCRAFT_CODEGEN_CACHE": str(cache)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, cwd=ROOT, env=env, capture_output=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def verify_times() -> dict[str, tuple[float, float]]:
    """Best (wall, CPU) of cold runs, each on an empty cache, and of warm runs."""
    verify = [str(CLI), "verify", str(DESIGN)]
    cold, warm = [], []
    with tempfile.TemporaryDirectory() as scratch:
        for k in range(COLD_REPEATS):
            cache = Path(scratch) / f"cache{k}"
            cold.append(_run(verify, cache))
        warm = [_run(verify, cache) for _ in range(WARM_REPEATS)]
        floor = [_run([sys.executable, "-c", "import sympy, numpy"], cache)
                 for _ in range(WARM_REPEATS)]
    return {"cold": min(cold), "warm": min(warm), "floor": min(floor)}


def worker_times(workers: int = 2) -> list[float]:
    """Seconds each fresh worker of a local Dask cluster spends on DERIVATIONS (warm cache)."""
    from distributed import Client, LocalCluster

    def on_worker() -> float:
        namespace: dict = {}
        exec(compile(DERIVATIONS.replace("print(", "result = ("), "<derivations>", "exec"),
             namespace)
        return namespace["result"]

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.CRITICAL) as local, \
            Client(local) as client:
        return list(client.run(on_worker).values())


def _fresh_derivations(cache: Path) -> float:
    env = os.environ | {"HOVERCRAFT_CODEGEN_CACHE": str(cache)}
    out = subprocess.run([sys.executable, "-c", DERIVATIONS], cwd=ROOT, env=env, check=True,
                         capture_output=True, text=True).stdout
    return float(out.split()[-1])


def verify_rows() -> list[Row]:
    times = verify_times()
    (cold, cold_cpu), (warm, warm_cpu), (floor, _) = times["cold"], times["warm"], times["floor"]
    with tempfile.TemporaryDirectory() as scratch:
        uncached = _fresh_derivations(Path(scratch))  # also fills the cache the workers read
        os.environ["HOVERCRAFT_CODEGEN_CACHE"] = scratch
        try:
            on_workers = worker_times()
        finally:
            os.environ.pop("HOVERCRAFT_CODEGEN_CACHE")
    worst = max(on_workers)
    return [
        (f"cold `verify`, empty cache (best of {COLD_REPEATS}; CPU {cold_cpu:.2f} s)", cold, "s",
         f"≤ {COLD_TARGET:g} s", cold <= COLD_TARGET),
        (f"warm `verify`, every scenario flown (best of {WARM_REPEATS}; CPU {warm_cpu:.2f} s)",
         warm, "s", f"≤ {WARM_RATIO:g} × floor", warm <= WARM_RATIO * floor, floor),
        ("  floor: python -c 'import sympy, numpy'", floor, "s", None, None),
        ("  ratio cold / warm", cold / warm, "×", None, None),
        (f"Dask worker: tune's derivations, cached (worst of {len(on_workers)})", worst, "s",
         f"≤ {WORKER_TARGET:g} s", worst <= WORKER_TARGET),
        ("  the same in a process with an empty cache", uncached, "s", None, None),
    ]


if __name__ == "__main__":
    for name, value, unit, target, passed, *_ in verify_rows():
        verdict = "" if passed is None else ("PASS" if passed else "FAIL")
        print(f"{name:62s} {value:8.3f} {unit:2s} {target or '':8s} {verdict}")
