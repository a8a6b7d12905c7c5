"""Benchmarks of the generated controller, measured side by side in one run (`make bench`).

Every timing is the best of several repeats (the minimum is the least disturbed by other
load on the machine; the median is printed beside where it is cheap to get). Sections are
functions returning rows (name, value, unit, target, passed); `main()` prints them as one
table, so another section (e.g. simulation) is one more entry in SECTIONS.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
import timeit
from collections.abc import Callable
from pathlib import Path

import numpy as np
from bench_import import import_rows
from bench_link import link_rows
from bench_prove import prove_rows
from bench_sim import simulation_rows
from bench_target import target_rows
from bench_tune import tune_rows
from bench_verify import verify_rows
from bench_wrapper import wrapper_rows

from hovercraft_codegen.layout import ESTIMATE, LAW_INPUTS, MEASUREMENT, OBSERVER, REFERENCE
from hovercraft_codegen.runtime.build import BuildConfig

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ROOT / "generated"
DESIGN = ROOT / "design" / "hovercraft.toml"
BENCH_C = Path(__file__).resolve().parent / "c" / "bench_step.c"
BUILD = BuildConfig()

C_STEPS = 1_000_000   # per timing, in C
C_REPEATS = 21
C_RUNS = 5            # runs of the C binary, pinned to one core
REPEATS = 7           # Python timings
BATCH = 100_000

Row = tuple  # (name, value, unit, target, passed[, floor in the same unit])


def best_of(statement: Callable[[], object], number: int, repeats: int = REPEATS) -> float:
    """Seconds per call: the best of `repeats` timings of `number` calls (after a warm-up)."""
    statement()
    return min(timeit.repeat(statement, number=number, repeat=repeats)) / number


def row(name: str, value: float, unit: str, target: str | None = None,
        passed: bool | None = None, floor: float | None = None) -> Row:
    return (name, value, unit, target, passed, floor)


# --- the C timings ----------------------------------------------------------------------

@functools.cache
def c_timings(generated: Path = GENERATED, steps: int = C_STEPS, repeats: int = C_REPEATS,
              runs: int = C_RUNS) -> dict[str, tuple[float, float]]:
    """{function: (best, median) ns per call} from benchmarks/c/bench_step.c at -O2, over
    `runs` runs of the binary pinned to one core (best of all, median of the medians)."""
    with tempfile.TemporaryDirectory() as scratch:
        binary = Path(scratch) / "bench_step"
        subprocess.run([BUILD.compiler, *BUILD.benchmark, f"-I{generated}", str(BENCH_C),
                        str(generated / "hovercraft.c"), "-lm", "-o", str(binary)], check=True)
        core = max(os.sched_getaffinity(0))
        samples: dict[str, list[tuple[float, float]]] = {}
        for _ in range(runs):
            out = subprocess.run([str(binary), str(steps), str(repeats)], check=True,
                                 capture_output=True, text=True,
                                 preexec_fn=lambda: os.sched_setaffinity(0, {core})).stdout
            for line in out.splitlines():
                _, name, best, median, *_ = line.split()
                samples.setdefault(name, []).append((float(best), float(median)))
    return {name: (min(b for b, _ in pairs), float(np.median([m for _, m in pairs])))
            for name, pairs in samples.items()}


# --- inputs -----------------------------------------------------------------------------

def sample_inputs(n: int, seed: int = 1) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return dict(p=rng.uniform(-3, 3, (n, 2)), psi=rng.uniform(-4, 4, n),
                omega=rng.uniform(-3, 3, n), v_hat=rng.uniform(-2, 2, (n, 2)),
                fv_hat=rng.uniform(-1, 1, (n, 2)), fomega_hat=rng.uniform(-1, 1, n),
                **{k: rng.uniform(-2, 2, (n, 2)) for k in REFERENCE.names})


FIELDS = tuple(f.name for _, f in LAW_INPUTS)  # the wrapper's control_law arguments


def packed_rows(inputs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inputs as rows of the measurement, observer and reference structs, field by field
    of the layout (the estimates the law does not read stay 0)."""
    n = len(inputs["psi"])
    rows = {s.name: np.zeros((n, s.size)) for s in (MEASUREMENT, OBSERVER, REFERENCE)}
    for struct, field in LAW_INPUTS:
        rows[struct.name][:, struct.slice(field.name)] = inputs[field.name].reshape(n, -1)
    return rows["measurement"], rows["observer"], rows["reference"]


def scalar_arguments(inputs: dict[str, np.ndarray], i: int = 0) -> list[object]:
    """The wrapper's scalar call arguments as plain Python floats and tuples."""
    return [float(inputs[k][i]) if inputs[k].ndim == 1 else tuple(map(float, inputs[k][i]))
            for k in FIELDS]


def sympy_functions(design):
    """The SymPy law lambdified for the math module (scalar) and numpy (batch)."""
    import sympy as sp

    from hovercraft_codegen.analysis.values import symbol_values
    from hovercraft_codegen.symbolic.backstepping import control_law
    from hovercraft_codegen.symbolic.model import symbols

    x, law = symbols(), control_law()
    values = symbol_values(design)
    args = [*x.p, x.c, x.s, x.w, *x.v_hat, *x.f_v_hat, x.f_w_hat,
            *(e for k in range(4) for e in x.pd[k])]
    exprs = [law.T.subs(values), law.tau.subs(values)]
    return sp.lambdify(args, exprs, "math"), sp.lambdify(args, exprs, "numpy")


def lambdify_columns(inputs: dict[str, np.ndarray], i: int | None = None) -> list:
    """Arguments of the lambdified law, of one sample (Python floats) or of all (arrays);
    c = cos ψ and s = sin ψ are computed here, by the caller of the law."""
    if i is not None:
        inputs = {k: v[i] for k, v in inputs.items()}
    cos, sin = (math.cos, math.sin) if i is not None else (np.cos, np.sin)
    psi = inputs["psi"]
    cols = [*inputs["p"].T, cos(psi), sin(psi), inputs["omega"], *inputs["v_hat"].T,
            *inputs["fv_hat"].T, inputs["fomega_hat"]]
    cols += [c for k in REFERENCE.names for c in inputs[k].T]
    return [float(c) for c in cols] if i is not None else cols


# --- the code generation section --------------------------------------------------------

def cold_generation(build_both: bool = True) -> tuple[float, float]:
    """(generate s, compile s): `hovercraft-codegen generate --out TMP` in a subprocess, then
    both extension variants built into a fresh build root."""
    from hovercraft_codegen.layout import VARIANTS
    from hovercraft_codegen.runtime.build import build_extension

    cli = Path(sys.executable).with_name("hovercraft-codegen")
    command = [str(cli)] if cli.exists() else [sys.executable, "-m", "hovercraft_codegen.cli"]
    with tempfile.TemporaryDirectory() as scratch:
        out, build_root = Path(scratch) / "generated", Path(scratch) / "build"
        start = time.perf_counter()
        subprocess.run([*command, "generate", str(DESIGN), "--out", str(out)], check=True,
                       capture_output=True, cwd=ROOT)
        generated = time.perf_counter()
        for variant in VARIANTS if build_both else VARIANTS[:1]:
            build_extension(out, variant, build_root)
        built = time.perf_counter()
    return generated - start, built - generated


def codegen_rows() -> list[Row]:
    """The generated C against the Python-side alternatives, and cold generation."""
    from hovercraft_codegen.design import load_design
    from hovercraft_codegen.emit.kernels import build_kernels
    from hovercraft_codegen.runtime.wrapper import load_generated

    design = load_design(DESIGN)
    rows: list[Row] = []

    c = c_timings()
    step_best, step_median = c["step"]
    rows.append(row(f"C hovercraft_step (-O2; median {step_median:.1f})", step_best, "ns",
                    "≤ 50 ns", step_best <= 50))
    law_best, law_median = c["control_law"]
    rows.append(row(f"C hovercraft_control_law (-O2; median {law_median:.1f})", law_best, "ns"))

    controller = load_generated(precision="double")
    inputs = sample_inputs(BATCH)
    args = scalar_arguments(inputs)
    wrapper_s = best_of(lambda: controller.control_law(*args), number=20_000)
    rows.append(row("wrapper control_law, one call", wrapper_s * 1e6, "µs", "≤ 2 µs",
                    wrapper_s <= 2e-6))

    batch_args = [inputs[k] for k in FIELDS]
    batch_s = best_of(lambda: controller.control_law(*batch_args), number=1, repeats=15) / BATCH
    rows.append(row(f"wrapper control_law, batch of {BATCH:,}", batch_s * 1e9, "ns/sample",
                    "≤ 100 ns", batch_s <= 100e-9))
    packed = packed_rows(inputs)
    out = np.empty((BATCH, 2))
    binding_s = best_of(lambda: controller._c.control_law_batch(*packed, out), number=1,
                        repeats=15) / BATCH
    rows.append(row("  of which the C binding on packed rows", binding_s * 1e9, "ns/sample"))
    state = controller.init(inputs["p"], inputs["psi"], inputs["omega"])
    ref = [inputs[k] for k in REFERENCE.names]
    step_s = best_of(lambda: controller.step(state, inputs["p"], inputs["psi"], inputs["omega"],
                                             *ref), number=1, repeats=15) / BATCH
    rows.append(row(f"wrapper step, batch of {BATCH:,}", step_s * 1e9, "ns/sample"))

    kernel = build_kernels(design).control_law
    y, observer, r = (rows[0] for rows in packed)
    xhat = observer[:ESTIMATE.size]  # the kernel's estimate: the observer struct's derived part
    casadi_s = best_of(lambda: kernel(y, xhat, r), number=2_000)
    rows.append(row("CasADi Function call (numpy arrays)", casadi_s * 1e6, "µs"))
    import casadi as ca

    dm = [ca.DM(v) for v in (y, xhat, r)]
    casadi_dm_s = best_of(lambda: kernel(*dm), number=2_000)
    rows.append(row("CasADi Function call (casadi.DM inputs)", casadi_dm_s * 1e6, "µs"))

    scalar_law, numpy_law = sympy_functions(design)
    scalar_cols = lambdify_columns(inputs, 0)
    sympy_s = best_of(lambda: scalar_law(*scalar_cols), number=5_000)
    rows.append(row("SymPy lambdify (math), one call", sympy_s * 1e6, "µs"))
    sympy_batch_s = best_of(lambda: numpy_law(*lambdify_columns(inputs)), number=1,
                            repeats=5) / BATCH
    rows.append(row(f"SymPy lambdify (numpy), batch of {BATCH:,}", sympy_batch_s * 1e9,
                    "ns/sample"))

    ratio = casadi_s / wrapper_s
    rows.append(row("ratio CasADi call / wrapper call", ratio, "×", "≥ 10×", ratio >= 10))
    rows.append(row("ratio CasADi call (DM) / wrapper call", casadi_dm_s / wrapper_s, "×"))
    rows.append(row("ratio lambdify(math) call / wrapper call", sympy_s / wrapper_s, "×"))
    rows.append(row("ratio lambdify(numpy) batch / wrapper batch", sympy_batch_s / batch_s, "×"))
    rows.append(row("ratio wrapper call / C control_law", wrapper_s * 1e9 / law_best, "×"))

    generate_s, compile_s = cold_generation()
    total = generate_s + compile_s
    rows.append(row(f"cold generate ({generate_s:.1f} s) + build 2 extensions "
                    f"({compile_s:.1f} s)", total, "s", "≤ 20 s", total <= 20))
    return rows


def user_wrapper_rows() -> list[Row]:
    """The wrapper as users call it, against the C harness's floors."""
    return wrapper_rows({name: best for name, (best, _) in c_timings().items()},
                        sample_inputs(BATCH))


SECTIONS: dict[str, Callable[[], list[Row]]] = {"code generation": codegen_rows,
                                                 "wrapper, as users call it": user_wrapper_rows,
                                                 "simulation and tuning": simulation_rows,
                                                 "tuning search": tune_rows,
                                                 "import": import_rows,
                                                 "verify": verify_rows,
                                                 "radio link": lambda: link_rows(c_timings),
                                                 "prove": prove_rows, "target": target_rows}


# --- output -----------------------------------------------------------------------------

def _value(value: float) -> str:
    if value >= 100:
        return f"{value:,.0f}"
    return f"{value:.3g}" if value < 10 else f"{value:.1f}"


def format_table(sections: dict[str, list[Row]]) -> str:
    """One table per section: value, the floor measured in the same run and the ratio to it,
    the target and its verdict."""
    width = max(len(r[0]) for rows in sections.values() for r in rows) + 2
    lines = []
    for title, rows in sections.items():
        lines.append(f"== {title} " + "=" * max(0, width + 58 - len(title)))
        lines.append(f"{'measurement':<{width}}{'value':>10} {'unit':<10}{'floor':>10}"
                     f"{'× floor':>9}  {'target':<12}result")
        for name, value, unit, target, passed, *rest in rows:
            floor = rest[0] if rest else None
            verdict = "" if passed is None else ("PASS" if passed else "FAIL")
            floor_text = "" if floor is None else _value(floor)
            ratio = "" if not floor else f"{value / floor:.1f}"
            lines.append(f"{name:<{width}}{_value(value):>10} {unit:<10}{floor_text:>10}"
                         f"{ratio:>9}  {target or '':<12}{verdict}")
    return "\n".join(lines)


def markdown_table(sections: dict[str, list[Row]]) -> str:
    """The same tables in Markdown, one per section."""
    lines = []
    for title, rows in sections.items():
        lines += [f"## {title}", "", "| measurement | value | unit | floor | × floor | target | result |",
                  "|---|---|---|---|---|---|---|"]
        for name, value, unit, target, passed, *rest in rows:
            floor = rest[0] if rest else None
            cells = [name.strip().replace("|", "\\|"), _value(value), unit,
                     "" if floor is None else _value(floor),
                     "" if not floor else f"{value / floor:.1f}", (target or "").replace("|", "\\|"),
                     "" if passed is None else ("pass" if passed else "**missed**")]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def machine() -> str:
    """The machine a run measured: processor, cores, load at the start, Python, date."""
    cpu = next((line.split(":", 1)[1].strip() for line in
                Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")),
               platform.processor() or platform.machine()) if Path("/proc/cpuinfo").exists() \
        else platform.processor()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{cpu}, {os.cpu_count()} cores, load {load:.2f} at the start; Python "
            f"{platform.python_version()}, {platform.system()} {platform.release()}; "
            f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")


def write_page(path: Path, results: dict[str, list[Row]], seconds: float, where: str) -> None:
    """The run as a page of the documentation: its machine and date, its tables."""
    missed = [r[0].strip() for rows in results.values() for r in rows if r[4] is False]
    text = ["# Benchmark run", "", "Written by `benchmarks/bench.py --page` (this page is its "
            "output, not typed by hand).", "", f"Machine: {where}.", "",
            f"Sections: {', '.join(results)}; {seconds:.0f} s in all. Targets missed: "
            + ("; ".join(missed) if missed else "none") + ".", "", markdown_table(results)]
    path.write_text("\n".join(text), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--section", choices=list(SECTIONS), action="append",
                        help="only these sections (default: all)")
    parser.add_argument("--report-only", action="store_true",
                        help="exit 0 even when a target is missed (default: exit 1)")
    parser.add_argument("--page", type=Path, metavar="FILE.md",
                        help="also write the run as a Markdown page (docs/benchmark-run.md)")
    args = parser.parse_args(argv)
    # every child starts as on a user's machine, writing bytecode: without it an editable
    # install compiles the package again on every start
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    where = machine()
    start = time.perf_counter()
    results = {name: SECTIONS[name]() for name in (args.section or SECTIONS)}
    print(format_table(results))
    verdicts = [r[4] for rows in results.values() for r in rows if r[4] is not None]
    print(f"{sum(verdicts)} of {len(verdicts)} targets met; timings are the best of "
          f"{C_RUNS} × {C_REPEATS} (C, {C_STEPS:,} calls each, one core) or {REPEATS}+ (Python) "
          f"repeats on {os.cpu_count()} cores; {time.perf_counter() - start:.0f} s in all")
    if args.page is not None:
        write_page(args.page, results, time.perf_counter() - start, where)
    missed = [r[0] for rows in results.values() for r in rows if r[4] is False]
    if missed:
        print("missed: " + "; ".join(missed))
    return 0 if args.report_only or not missed else 1


if __name__ == "__main__":
    sys.exit(main())
