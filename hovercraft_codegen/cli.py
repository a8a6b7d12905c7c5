"""Command line: `hovercraft-codegen verify|generate|simulate|compare|tune|pil|fmu`.

Exit codes: 0 all conditions hold, 1 a condition fails, 2 unusable input, 3 the target or
its tools failed (pil).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

from ._version import __version__
from .design import DesignError, load_design
from .tuning import MIN_BUDGET

__all__ = ["main"]

DEFAULT_DESIGN = "design/hovercraft.toml"
LONG_FLIGHT_S = 600  # simulated seconds (runs × duration) from which simulate reports progress


class UsageError(Exception):
    """Bad command-line input (exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse exits 2 as well; keep one line
        self.exit(2, f"{self.prog}: error: {message}\n")


def _load(path: str):
    """The design file, its reference built at once: a formula or a path that cannot be
    flown is unusable input before any work starts."""
    from .analysis.trajectory import reference_trajectory

    design = load_design(path)
    reference_trajectory(design)
    return design


def _verify(args: argparse.Namespace) -> int:
    from .verification.report import render_table, verify

    report = verify(_load(args.design), eps=args.eps)
    print(json.dumps(report, indent=2, ensure_ascii=False) if args.json else render_table(report))
    return 0 if report["passed"] else 1


def _generate(args: argparse.Namespace) -> int:
    from .emit.codegen import generate

    result = generate(_load(args.design), args.out)
    radius = result.manifest["spectral_radius"]
    print(f"wrote {len(result.files)} files to {result.directory} "
          f"({result.manifest['discretisation']} observer; discrete spectral radius "
          f"euler {radius['euler']:.6f}, exact {radius['exact']:.6f})")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .reports.progress import Progress
    from .reports.simulation import write_outputs, write_scenario_table
    from .simulation.sim import simulate

    design = _load(args.design)
    names = [s.name for s in design.scenarios] if args.scenario == "all" else [args.scenario]
    duration = args.duration or design.simulation.duration
    ticks = int(round(duration * design.loop.rate_hz))
    results = []
    for name in names:
        out = Path(args.out) / name if len(names) > 1 else Path(args.out)
        with Progress(f"simulate {name}", ticks, "ticks") as progress:
            result = simulate(design, duration=args.duration, scenario=name, runs=args.runs,
                              seed=args.seed, progress=progress if args.progress or
                              args.runs * duration > LONG_FLIGHT_S else False)
        written = write_outputs(result, design, out)
        s = result.summary
        print(f"scenario {s['scenario']}: {s['runs']} run(s) of {s['duration_s']:g} s; steady "
              f"state from {s['steady_from_s']:g} s: RMSE ‖z1‖ {s['rmse_z1']:.4f} m, ‖z2‖ "
              f"{s['rmse_z2']:.4f} m/s, |z3| {s['rmse_z3']:.4f} rad/s, ‖ṽ‖ {s['rmse_vtilde']:.4f} "
              f"m/s; saturated {100 * s['steady_saturated_fraction']:.2f} % of the steady ticks; "
              + _verdict_text(s))
        print(f"wrote {', '.join(written)} to {out}")
        results.append(result)
    if len(names) > 1:
        print(f"wrote {write_scenario_table(results, design, Path(args.out))}")
    return 0 if all(r.summary["verdict"] == "pass" for r in results) else 1


def _verdict_text(summary: dict) -> str:
    """pass, or FAIL and why (for a Monte Carlo, the fraction of runs that fail)."""
    if summary["verdict"] == "pass":
        return "pass"
    runs = (f" ({100 * summary['failed_fraction']:.1f} % of {summary['runs']} runs)"
            if summary["runs"] > 1 else "")
    return f"FAIL{runs}: " + "; ".join(summary["reasons"])


def _compare(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .reports.progress import Progress
    from .simulation.compare import best_scheme, render_markdown, row_count, sampling_table

    design = _load(args.design)
    with Progress("compare", row_count(), "flights", steps=row_count()) as progress:
        rows = sampling_table(design, duration=args.duration,
                              progress=lambda label: progress.update(1, label))
    text = render_markdown(rows) + (f"\n\nlowest ‖ṽ‖ at {design.loop.rate_hz:g} Hz: "
                                    f"{best_scheme(rows, design.loop.rate_hz)}\n")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text)
    print(text, end="")
    return 0


def _tune(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .reports.progress import Progress
    from .reports.tuning import write_tuned
    from .tuning.search import cluster, search

    design = _load(args.design)
    fix = tuple(f for f in (args.fix or "").split(",") if f)
    try:
        with cluster(args.scheduler, args.workers) as client, \
                Progress("tune", args.budget, "candidates") as bar:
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

    design = _load(args.design)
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


def _fmu(args: argparse.Namespace) -> int:
    from .errors import BuildError
    from .interop.fmu import write_fmu

    try:
        result = write_fmu(_load(args.design), args.out)
    except BuildError as error:
        raise UsageError(str(error)) from None
    built = (f"binary for {result.binary}" if result.binary else
             "no binary (this machine is not one of FMI 2.0's platforms): sources only")
    print(f"wrote {result.path}: FMI 2.0 co-simulation, GUID {result.guid}, {built}")
    return 0


def _positive_float(text: str) -> float:
    value = float(text)
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, found {text}")
    return value


def _at_least(minimum: int) -> Callable[[str], int]:
    """An argparse type: a whole number ≥ minimum, refused at parse time with the minimum."""

    def whole(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number, found {text}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be a whole number ≥ {minimum}, found {text}")
        return value

    whole.__name__ = f"whole number ≥ {minimum}"
    return whole


_positive_int = _at_least(1)

EXAMPLES = """\
examples:
  hovercraft-codegen verify                          the paper's claims and the design's conditions
  hovercraft-codegen verify --json > report.json     the same, machine-readable
  hovercraft-codegen generate --out generated        C and the Python binding (make generate)
  hovercraft-codegen simulate --scenario all         400 s flights of every scenario, figures in out/
  hovercraft-codegen simulate --scenario experiment --runs 1000 --duration 60
  hovercraft-codegen compare --duration 60           observer discretisations against continuous time
  hovercraft-codegen tune --budget 200 --out tuned.toml
  hovercraft-codegen pil --duration 60               the Cortex-M4F build flown on QEMU
  hovercraft-codegen fmu --out hovercraft.fmu        an FMI 2.0 co-simulation FMU of the controller

exit codes: 0 every condition holds, 1 a condition fails, 2 unusable input,
3 the target or its tools failed (pil).
"""


class _Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Examples kept as written; every argument's default shown, unless its help says it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if isinstance(action, argparse._StoreTrueAction) and "default" not in text:
            return text + " (default: off)"
        if "default" in text or any(action.default is v for v in (None, False, argparse.SUPPRESS)):
            return text
        return super()._get_help_string(action)


def _scenario_names(design: str) -> str:
    """The scenarios of a design file, read without validation (for the help text)."""
    import tomllib
    from pathlib import Path

    try:
        names = list(tomllib.loads(Path(design).read_text())["scenario"])
    except (OSError, KeyError, ValueError, TypeError):
        return "its [scenario.NAME] tables"
    return ", ".join(["nominal"] + [n for n in names if n != "nominal"])


def _command(sub, name: str, help: str, run: Callable[[argparse.Namespace], int],
             design: bool = True) -> argparse.ArgumentParser:
    parser = sub.add_parser(name, help=help, description=help[0].upper() + help[1:] + ".",
                            formatter_class=_Formatter)
    if design:
        parser.add_argument("design", nargs="?", default=DEFAULT_DESIGN, help="design file")
    parser.set_defaults(run=run)
    return parser


def _parser(commands: dict[str, Callable[[argparse.Namespace], int]]) -> argparse.ArgumentParser:
    parser = _Parser(prog="hovercraft-codegen", formatter_class=_Formatter, epilog=EXAMPLES,
                     description="Verify, generate, simulate, compare, tune, fly on the target "
                                 "and export the observer-based backstepping controller of a "
                                 "hovercraft.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser,
                                title="commands", metavar="COMMAND")
    verify = _command(sub, "verify", "check the paper's claims and a design's conditions",
                      commands["verify"])
    verify.add_argument("--eps", type=float,
                        help="Young's ε (default: the ε maximising min ϑ_i)")
    verify.add_argument("--json", action="store_true", help="a machine-readable report")
    generate = _command(sub, "generate", "emit C and the Python binding for a design",
                        commands["generate"])
    generate.add_argument("--out", default="generated", metavar="DIR", help="output folder")
    simulate = _command(sub, "simulate", "fly the generated C against the true plant",
                        commands["simulate"])
    simulate.add_argument("--duration", type=_positive_float, metavar="S",
                          help="seconds (default: the design's [simulation] duration)")
    simulate.add_argument("--scenario", default="nominal", metavar="NAME",
                          help="a scenario of the design file, or all; in "
                               f"{DEFAULT_DESIGN}: {_scenario_names(DEFAULT_DESIGN)} "
                               "(default: %(default)s)")
    simulate.add_argument("--runs", type=_positive_int, default=1, metavar="N",
                          help="Monte Carlo runs (random initial conditions, disturbances, noise)")
    simulate.add_argument("--seed", type=int, metavar="S",
                          help="random seed (default: the design's [simulation] seed)")
    simulate.add_argument("--out", default="out/simulation", metavar="DIR",
                          help="output folder (one subfolder per scenario for all)")
    simulate.add_argument("--progress", action="store_true",
                          help="report progress on any flight (default: only on long ones)")
    compare = _command(sub, "compare", "what sampling costs: discretisations vs continuous time",
                       commands["compare"])
    compare.add_argument("--duration", type=_positive_float, default=200.0, metavar="S",
                         help="seconds per flight")
    compare.add_argument("--out", metavar="FILE",
                         help="also write the markdown table here (default: print only)")
    tune = _command(sub, "tune", "search certified gains that work at the loop rate",
                    commands["tune"])
    tune.add_argument("--fix", metavar="NAMES",
                      help="comma-separated gains to hold, e.g. k1,zeta_v (default: none)")
    tune.add_argument("--budget", type=_at_least(MIN_BUDGET), default=200, metavar="N",
                      help=f"candidates to evaluate, at least {MIN_BUDGET}")
    tune.add_argument("--seed", type=int, default=0, metavar="S", help="random seed")
    tune.add_argument("--out", default="tuned.toml", metavar="FILE",
                      help="tuned design file (report and Pareto plot beside it)")
    tune.add_argument("--scheduler", metavar="ADDRESS",
                      help="address of a running Dask scheduler (default: a local cluster)")
    tune.add_argument("--workers", type=int, default=2, metavar="N",
                      help="local Dask workers, 0 for serial")
    fmu = _command(sub, "fmu", "an FMI 2.0 co-simulation FMU of the generated controller",
                   commands["fmu"])
    fmu.add_argument("--out", default="hovercraft.fmu", metavar="FILE.fmu", help="the FMU")
    pil = _command(sub, "pil", "processor in the loop: the Cortex-M4F build on QEMU",
                   commands["pil"])
    pil.add_argument("--scenario", default="nominal", metavar="NAME",
                     help="a scenario of the design file")
    pil.add_argument("--duration", type=_positive_float, default=60.0, metavar="S",
                     help="seconds")
    pil.add_argument("--seed", type=int, metavar="S",
                     help="random seed (default: the design's [simulation] seed)")
    pil.add_argument("--out", default="out/pil", metavar="DIR", help="output folder")
    return parser


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "verify": _verify, "generate": _generate, "simulate": _simulate, "compare": _compare,
    "tune": _tune, "pil": _pil, "fmu": _fmu}


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser(COMMANDS).parse_args(argv)
    try:
        return args.run(args)
    except (DesignError, UsageError) as error:
        print(f"hovercraft-codegen: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
