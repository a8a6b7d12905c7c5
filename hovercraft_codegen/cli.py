"""Command line: `hovercraft-codegen verify|generate|simulate|compare|tune|pil`.

Exit codes: 0 all conditions hold, 1 a condition fails, 2 unusable input, 3 the target or
its tools failed (pil).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

from .design import DesignError, load_design

__all__ = ["main"]

DEFAULT_DESIGN = "design/hovercraft.toml"


class UsageError(Exception):
    """Bad command-line input (exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse exits 2 as well; keep one line
        self.exit(2, f"{self.prog}: error: {message}\n")


def _verify(args: argparse.Namespace) -> int:
    from .verification.report import render_table, verify

    report = verify(load_design(args.design), eps=args.eps)
    print(json.dumps(report, indent=2, ensure_ascii=False) if args.json else render_table(report))
    return 0 if report["passed"] else 1


def _generate(args: argparse.Namespace) -> int:
    from .emit.codegen import generate

    result = generate(load_design(args.design), args.out)
    radius = result.manifest["spectral_radius"]
    print(f"wrote {len(result.files)} files to {result.directory} "
          f"({result.manifest['discretisation']} observer; discrete spectral radius "
          f"euler {radius['euler']:.6f}, exact {radius['exact']:.6f})")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .reports.simulation import write_outputs, write_scenario_table
    from .simulation.sim import simulate

    design = load_design(args.design)
    names = [s.name for s in design.scenarios] if args.scenario == "all" else [args.scenario]
    long_run = args.runs * (args.duration or design.simulation.duration) > 600
    results = []
    for name in names:
        out = Path(args.out) / name if len(names) > 1 else Path(args.out)
        result = simulate(design, duration=args.duration, scenario=name, runs=args.runs,
                          seed=args.seed, progress=long_run and sys.stderr.isatty() or args.progress)
        written = write_outputs(result, design, out)
        s = result.summary
        print(f"scenario {s['scenario']}: {s['runs']} run(s) of {s['duration_s']:g} s; steady "
              f"state from {s['steady_from_s']:g} s: RMSE ‖z1‖ {s['rmse_z1']:.4f} m, ‖z2‖ "
              f"{s['rmse_z2']:.4f} m/s, |z3| {s['rmse_z3']:.4f} rad/s, ‖ṽ‖ {s['rmse_vtilde']:.4f} m/s")
        print(f"wrote {', '.join(written)} to {out}")
        results.append(result)
    if len(names) > 1:
        print(f"wrote {write_scenario_table(results, design, Path(args.out))}")
    return 0 if all(r.summary["finite"] for r in results) else 1


def _compare(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .simulation.compare import best_scheme, render_markdown, sampling_table

    design = load_design(args.design)
    rows = sampling_table(design, duration=args.duration)
    text = render_markdown(rows) + (f"\n\nlowest ‖ṽ‖ at {design.loop.rate_hz:g} Hz: "
                                    f"{best_scheme(rows, design.loop.rate_hz)}\n")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text)
    print(text, end="")
    return 0


def _tune(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from .reports.tuning import write_tuned
    from .tuning.search import cluster, search

    design = load_design(args.design)
    fix = tuple(f for f in (args.fix or "").split(",") if f)
    try:
        with cluster(args.scheduler, args.workers) as client, \
                tqdm(total=args.budget, unit="candidate", disable=not sys.stderr.isatty()) as bar:
            result = search(design, budget=args.budget, fix=fix, seed=args.seed, client=client,
                            progress=bar.update)
    except OSError as error:  # an unreachable --scheduler
        raise UsageError(f"--scheduler {args.scheduler}: {error}") from None
    written = write_tuned(design, result, Path(args.out), args.seed, args.budget)
    w = result.winner
    print(f"{len(result.candidates)} candidates ({result.executor}); winner: certified bound "
          f"{w.bound:.4g}, gains " + ", ".join(f"{k} {v:.4g}" for k, v in w.gains.items()))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _pil(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .errors import BuildError
    from .pil import PilError, fly
    from .reports.pil import render_table, write_pil

    design = load_design(args.design)
    try:
        result = fly(design, scenario=args.scenario, duration=args.duration, seed=args.seed)
    except (PilError, BuildError) as error:
        print(f"hovercraft-codegen pil: {error}", file=sys.stderr)
        return 3
    written = write_pil(result, Path(args.out))
    s = result.summary
    print(f"scenario {s['scenario']}: {s['ticks']} ticks ({s['duration_s']:g} s) flown by the "
          f"Cortex-M4F firmware on QEMU mps2-an386 and by the host double build")
    print(render_table(s))
    for failure in s["failures"]:
        print(f"FAIL: {failure}")
    print(f"wrote {', '.join(written)} to {args.out}")
    return 0 if s["verdict"] == "pass" else 1


def _positive_float(text: str) -> float:
    value = float(text)
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, found {text}")
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number ≥ 1, found {text}")
    return value


def _parser(commands: dict[str, Callable[[argparse.Namespace], int]]) -> argparse.ArgumentParser:
    parser = _Parser(prog="hovercraft-codegen", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    verify = sub.add_parser("verify", help="check the paper's claims and a design's conditions")
    verify.add_argument("design", nargs="?", default=DEFAULT_DESIGN)
    verify.add_argument("--eps", type=float, help="Young's ε (default: the ε maximising min ϑ_i)")
    verify.add_argument("--json", action="store_true", help="machine-readable report")
    verify.set_defaults(run=commands["verify"])
    generate = sub.add_parser("generate", help="emit C and the Python binding for a design")
    generate.add_argument("design", nargs="?", default=DEFAULT_DESIGN)
    generate.add_argument("--out", default="generated", help="output folder (default generated/)")
    generate.set_defaults(run=commands["generate"])
    simulate = sub.add_parser("simulate", help="closed-loop simulation with the generated C")
    simulate.add_argument("design", nargs="?", default=DEFAULT_DESIGN)
    simulate.add_argument("--duration", type=_positive_float, help="seconds (default: design)")
    simulate.add_argument("--scenario", default="nominal", help="a scenario name, or all")
    simulate.add_argument("--runs", type=_positive_int, default=1, help="Monte Carlo runs")
    simulate.add_argument("--seed", type=int)
    simulate.add_argument("--out", default="out/simulation")
    simulate.add_argument("--progress", action="store_true", help="always show a progress bar")
    simulate.set_defaults(run=commands["simulate"])
    compare = sub.add_parser("compare", help="sampling cost: discretisations vs continuous time")
    compare.add_argument("design", nargs="?", default=DEFAULT_DESIGN)
    compare.add_argument("--duration", type=_positive_float, default=200.0)
    compare.add_argument("--out", help="also write the markdown table here")
    compare.set_defaults(run=commands["compare"])
    tune = sub.add_parser("tune", help="search certified gains that work at the loop rate")
    tune.add_argument("design", nargs="?", default=DEFAULT_DESIGN)
    tune.add_argument("--fix", help="comma-separated gains to hold, e.g. k1,zeta_v")
    tune.add_argument("--budget", type=_positive_int, default=200, help="candidates to evaluate")
    tune.add_argument("--seed", type=int, default=0)
    tune.add_argument("--out", default="tuned.toml")
    tune.add_argument("--scheduler", help="address of a running Dask scheduler")
    tune.add_argument("--workers", type=int, default=2, help="local Dask workers (0: serial)")
    tune.set_defaults(run=commands["tune"])
    pil = sub.add_parser("pil", help="processor in the loop: the Cortex-M4F build on QEMU")
    pil.add_argument("design", nargs="?", default=DEFAULT_DESIGN)
    pil.add_argument("--scenario", default="nominal", help="a scenario of the design")
    pil.add_argument("--duration", type=_positive_float, default=60.0, help="seconds (default 60)")
    pil.add_argument("--seed", type=int)
    pil.add_argument("--out", default="out/pil")
    pil.set_defaults(run=commands["pil"])
    return parser


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "verify": _verify, "generate": _generate, "simulate": _simulate, "compare": _compare,
    "tune": _tune, "pil": _pil}


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser(COMMANDS).parse_args(argv)
    try:
        return args.run(args)
    except (DesignError, UsageError) as error:
        print(f"hovercraft-codegen: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
