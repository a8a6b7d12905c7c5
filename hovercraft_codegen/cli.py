"""Command line: `hovercraft-codegen init|verify|generate|simulate|replay|compare|tune|pil|fmu`.

Exit codes: 0 every condition holds (the flight passes), 1 a condition or verdict fails,
2 unusable input (a design value, an argument, an output path, a missing tool; one line
naming it), 3 an internal error (one line; the traceback with --debug).
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from pathlib import Path

from ._version import __version__
from .design import BUDGET, OBJECTIVES, REFERENCE_KINDS, Design, check_argument, load_design
from .errors import HovercraftError, OutputError, VerdictError, gathered_warnings
from .paths import DESIGN_FILE, default_design
from .tuning import MIN_BUDGET, STRATEGIES
from .verification.scenario_flights import FLIGHTS

__all__ = ["main", "EXIT_PASS", "EXIT_FAIL", "EXIT_USAGE", "EXIT_INTERNAL"]

EXIT_PASS, EXIT_FAIL, EXIT_USAGE, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
PROG = "hovercraft-codegen"
LONG_FLIGHT_S = 600  # simulated seconds (runs × duration) from which simulate reports progress


class UsageError(HovercraftError):
    """Bad command-line input (exit 2)."""


def _design(args: argparse.Namespace, reference: bool = True) -> Design:
    """The design file given, else design/hovercraft.toml here or in the checkout; its
    reference built at once unless `reference` is false."""
    if args.design is not None:
        return _load(args.design, reference)
    found = default_design()
    if found is None:
        raise UsageError("no design file given, and no design/hovercraft.toml in this folder "
                         "(nor a checkout to take it from): pass the path of a design file")
    return _load(found, reference)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        """argparse's usage errors in the tool's own form: one line, the command named."""
        command = self.prog.removeprefix(PROG).strip()
        self.exit(2, f"{PROG}: {command + ': ' if command else ''}{message}\n")


def _load(path: str, reference: bool = True):
    """The design file, its reference built at once (unless `reference` is false): a
    formula or a path that cannot be flown is unusable input before any work starts."""
    design = load_design(path)
    if reference:
        from .analysis.trajectory import reference_trajectory

        reference_trajectory(design)
    return design


def _verify(args: argparse.Namespace) -> int:
    from .verification.scenario_flights import start_flights

    design = _design(args, reference=False)
    if args.prove:
        from .verification.proof import require

        require()  # before any work: exit 2 without python-flint
    if args.flights != "none":
        _generated_once(design)
    flying = start_flights(design, args.flights)  # in C while SymPy loads and the checks run

    from .outputs import strict_json
    from .verification.report import render_table, verify

    with _ProofProgress() as progress:
        report = verify(design, eps=args.eps, flights=args.flights, flying=flying, prove=args.prove,
                        progress=progress)
    print(strict_json(report) if args.json else render_table(report), end="" if args.json else "\n")
    return EXIT_PASS if report["passed"] else EXIT_FAIL


class _ProofProgress:
    """The prover's progress (cells done of a total it learns on the way), a bar or lines."""

    def __init__(self) -> None:
        self.bar = None

    def __call__(self, done: int, total: int, note: str) -> None:
        from .reports.progress import Progress

        if self.bar is None:
            self.bar = Progress("prove", total, "cells")
        self.bar.update(done, note)

    def __enter__(self) -> "_ProofProgress":
        return self

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.close()


def _verified(design: Design, args: argparse.Namespace) -> dict:
    """`verify` before writing code: one warning line naming the failed checks of whether
    the design flies (exit 1 with --strict); the record for the manifest."""
    from .verification.report import release_record, verify

    record = release_record(verify(design, flights=args.flights))
    failed = record["failed_flying_checks"]
    if failed:
        message = (f"the design fails {', '.join(failed)} (`{PROG} verify` says why)")
        if args.strict:
            raise VerdictError(message + "; nothing written (--strict)")
        _say(f"warning: {message}")
    return record


def _generate(args: argparse.Namespace) -> int:
    from .emit.codegen import generate

    design = _design(args)
    result = generate(design, args.out, force=args.force, verification=_verified(design, args))
    radius = result.manifest["spectral_radius"]
    print(f"wrote {len(result.files)} files to {result.directory} "
          f"({result.manifest['discretisation']} observer; discrete spectral radius "
          f"euler {radius['euler']:.6f}, exact {radius['exact']:.6f})")
    return EXIT_PASS


def _simulate(args: argparse.Namespace) -> int:
    from .outputs import output_folder
    from .reports.progress import Progress
    from .reports.simulation import write_outputs, write_scenario_table
    from .simulation.sim import estimate, simulate

    design = _design(args, reference=False)
    if args.csv and args.runs > 1:
        raise UsageError(f"--csv writes the time series of one flight; --runs {args.runs} keeps "
                         "the error norms per run only")
    names = [s.name for s in design.scenarios] if args.scenario == "all" else [args.scenario]
    for name in names:
        design.scenario(name)  # an unknown name fails before anything runs
    cost = estimate(design, duration=args.duration, runs=args.runs, seed=args.seed)
    # the controller first: generating it builds the reference (a cached one was generated,
    # so its reference built, from exactly this design), before any flight starts
    _generated_once(design)
    duration = args.duration or design.simulation.duration
    long_flight = args.progress or args.runs * duration > LONG_FLIGHT_S
    results = []
    with output_folder(args.out, force=args.force) as staging:
        for name in names:
            with (Progress(f"simulate {name}", cost.ticks, "ticks") if long_flight
                  else nullcontext(False)) as progress:
                result = simulate(design, duration=args.duration, scenario=name, runs=args.runs,
                                  seed=args.seed, progress=progress)
            written = write_outputs(result, design, staging / name if len(names) > 1 else staging,
                                    csv=args.csv)
            s = result.summary
            print(f"scenario {s['scenario']}: {s['runs']} run(s) of {s['duration_s']:g} s; steady "
                  f"state from {s['steady_from_s']:g} s: RMSE ‖z1‖ {s['rmse_z1']:.4f} m, ‖z2‖ "
                  f"{s['rmse_z2']:.4f} m/s, |z3| {s['rmse_z3']:.4f} rad/s, ‖ṽ‖ "
                  f"{s['rmse_vtilde']:.4f} m/s; saturated "
                  f"{100 * s['steady_saturated_fraction']:.2f} % of the steady ticks; "
                  + _verdict_text(s))
            for line in s["warnings"]:
                print(f"  numerical warning: {line}")
            where = Path(args.out) / name if len(names) > 1 else Path(args.out)
            print(f"wrote {', '.join(written)} to {where}")
            results.append(result)
        if len(names) > 1:
            table = write_scenario_table(results, design, staging)
            print(f"wrote {Path(args.out) / table.name}")
    return EXIT_PASS if all(r.summary["verdict"] == "pass" for r in results) else EXIT_FAIL


def _replay(args: argparse.Namespace) -> int:
    from .reports.replay import replay_summary, write_replay
    from .simulation.controller import controller_for
    from .simulation.replay import read_log, replay

    design = _design(args)
    log = read_log(args.log, design.loop.rate_hz)  # a bad row: exit 2 before anything is built
    _generated_once(design)
    result = replay(log, controller_for(design))
    written = write_replay(result, design, Path(args.out), force=args.force)
    s = replay_summary(result)
    print(f"replay {args.log}: {s['ticks']} ticks; missing {100 * s['missing_fraction']:.2f} %, "
          f"coasting {100 * s['coasting_fraction']:.2f} %, gated {100 * s['gated_fraction']:.2f} "
          f"%, safe command {100 * s['safe_fraction']:.2f} % of the ticks")
    print(f"wrote {', '.join(written)} to {args.out}")
    return EXIT_PASS


def _generated_once(design: Design) -> None:
    """The design's generated controller, saying so on stderr when it must be generated and
    built first (seconds, once per design)."""
    import time

    from .simulation.controller import generated_at_hand, generated_for

    if generated_at_hand(design) is not None:
        return
    from .analysis.trajectory import reference_trajectory

    reference_trajectory(design)  # a reference that cannot be built is refused first
    start = time.perf_counter()
    _say("generating and building this design's controller (once per design)")
    generated_for(design)
    _say(f"built in {time.perf_counter() - start:.1f} s")


def _verdict_text(summary: dict) -> str:
    """pass, or FAIL and why (for a Monte Carlo, the fraction of runs that fail)."""
    if summary["verdict"] == "pass":
        return "pass"
    runs = (f" ({100 * summary['failed_fraction']:.1f} % of {summary['runs']} runs)"
            if summary["runs"] > 1 else "")
    return f"FAIL{runs}: " + "; ".join(summary["reasons"])


def _compare(args: argparse.Namespace) -> int:
    from .outputs import output_files
    from .reports.progress import Progress
    from .simulation import compare

    design = _design(args)
    compare.check_comparison(design, args.duration)  # before the progress line
    with output_files([args.out] if args.out else []) as temporaries:
        with Progress("compare", compare.row_count(), "flights",
                      steps=compare.row_count()) as progress:
            rows = compare.sampling_table(design, duration=args.duration,
                                          progress=lambda label: progress.update(1, label))
        text = compare.render_markdown(rows) + (f"\n\nlowest ‖ṽ‖ at {design.loop.rate_hz:g} Hz: "
                                                f"{compare.best_scheme(rows, design.loop.rate_hz)}\n")
        for temporary in temporaries:
            temporary.write_text(text, encoding="utf-8")
    print(text, end="")
    return EXIT_PASS


def _tune(args: argparse.Namespace) -> int:
    from .outputs import output_files
    from .reports.progress import Progress
    from .reports.tuning import tuned_outputs, write_tuned
    from .tuning.optimise import optimise
    from .tuning.search import check_search, check_tuning, cluster
    from .tuning.select import select

    design = _tuning_design(args)
    fix = tuple(f for f in (args.fix or "").split(",") if f)
    budget = design.tuning.budget
    check_search(budget=budget, fix=fix, seed=args.seed)  # before a cluster starts
    check_tuning(design)
    with output_files(tuned_outputs(Path(args.out))) as temporaries:
        try:
            with cluster(args.scheduler, args.workers) as client, \
                    Progress("tune", budget, "candidates") as bar:
                result = optimise(design, fix=fix, seed=args.seed, strategy=args.strategy,
                                  client=client, progress=bar.update)
        except OSError as error:  # an unreachable --scheduler
            raise UsageError(f"--scheduler {args.scheduler}: {error}") from None
        if result.note is not None:
            print(f"tune: {result.note}", file=sys.stderr)
        selection = select(design, result.candidates)
        header = {"strategy": args.strategy, "seed": str(args.seed), "budget": str(budget),
                  "objective": design.tuning.objective}
        write_tuned(design, result, selection, Path(args.out), header, into=temporaries)
    w = selection.winner
    print(f"{len(result.candidates)} candidates ({result.executor}); winner "
          f"({design.tuning.objective}): worst-scenario RMSE ‖z1‖ {w.rmse:.4f} m, certified "
          f"bound {w.bound:.4g}, gains " + ", ".join(f"{k} {v:.4g}" for k, v in w.gains.items()))
    print("wrote " + ", ".join(str(p) for p in tuned_outputs(Path(args.out))))
    return EXIT_PASS


def _tuning_design(args: argparse.Namespace) -> Design:
    """The design with the command line's --budget and --objective in its [tuning]."""
    design = _design(args)
    if args.budget is not None:
        check_argument("budget", args.budget, BUDGET)  # the flag named, not the section
    given = {k: getattr(args, k) for k in ("budget", "objective") if getattr(args, k) is not None}
    return design.replace(tuning=given) if given else design


def _pil(args: argparse.Namespace) -> int:
    from .pil import fly
    from .reports.pil import render_table, write_pil

    design = _design(args)
    result = fly(design, scenario=args.scenario, duration=args.duration, seed=args.seed)
    written = write_pil(result, Path(args.out))
    s = result.summary
    print(f"scenario {s['scenario']}: {s['ticks']} ticks ({s['duration_s']:g} s) flown by the "
          f"Cortex-M4F firmware on QEMU mps2-an386 and by the host double build")
    print(render_table(s))
    for failure in s["failures"]:
        print(f"FAIL: {failure}")
    print(f"wrote {', '.join(written)} to {args.out}")
    return EXIT_PASS if s["verdict"] == "pass" else EXIT_FAIL


def _fmu(args: argparse.Namespace) -> int:
    from .interop.fmu import write_fmu

    design = _design(args)
    _verified(design, args)
    result = write_fmu(design, args.out)  # a compiler that fails: BuildError, exit 2
    built = (f"binary for {result.binary}" if result.binary else
             "no binary (this machine is not one of FMI 2.0's platforms): sources only")
    print(f"wrote {result.path}: FMI 2.0 co-simulation, GUID {result.guid}, {built}")
    return EXIT_PASS


def _init(args: argparse.Namespace) -> int:
    from .starter import write_starter

    try:
        path = write_starter(args.file, args.reference, force=args.force)
    except OutputError as error:
        if error.forcible:
            raise UsageError(f"{error}; --force replaces it") from None
        raise
    print(f"wrote {path}: a complete design, reference of kind {args.reference}; check it "
          f"with `{PROG} verify {path}`")
    return EXIT_PASS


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
  hovercraft-codegen init my_design.toml             a complete design file to start from
  hovercraft-codegen verify                          the paper's claims and the design's conditions
  hovercraft-codegen verify --json > report.json     the same, machine-readable
  hovercraft-codegen generate --out generated        C and the Python binding (make generate)
  hovercraft-codegen simulate --scenario all         400 s flights of every scenario, figures in out/
  hovercraft-codegen simulate --scenario experiment --runs 1000 --duration 60
  hovercraft-codegen simulate --scenario radio --csv --out out/radio
  hovercraft-codegen replay out/radio/timeseries.csv --out out/replay   a log through the C
  hovercraft-codegen compare --duration 60           observer discretisations against continuous time
  hovercraft-codegen tune --budget 400 --out tuned.toml
  hovercraft-codegen pil --duration 60               the Cortex-M4F build flown on QEMU
  hovercraft-codegen fmu --out hovercraft.fmu        an FMI 2.0 co-simulation FMU of the controller

exit codes: 0 every condition holds, 1 a condition or verdict fails, 2 unusable input
(one line naming it), 3 an internal error (--debug shows the traceback).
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


def _scenario_names(design: Path | None) -> str:
    """The scenarios of a design file, read without validation (for the help text)."""
    import tomllib

    try:
        names = list(tomllib.loads(design.read_text())["scenario"])
    except (AttributeError, OSError, KeyError, ValueError, TypeError):
        return "its [scenario.NAME] tables"
    return ", ".join(["nominal"] + [n for n in names if n != "nominal"])


def _command(sub, name: str, help: str, run: Callable[[argparse.Namespace], int],
             design: bool = True) -> argparse.ArgumentParser:
    parser = sub.add_parser(name, help=help, description=help[0].upper() + help[1:] + ".",
                            formatter_class=_Formatter)
    if design:
        parser.add_argument("design", nargs="?", help=f"design file (default: {DESIGN_FILE})")
    _debug_flag(parser, argparse.SUPPRESS)
    parser.set_defaults(run=run)
    return parser


def _flights_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--flights", choices=FLIGHTS, default="all",
                        help="scenarios flown for the design's duration, each with its "
                             "verdict: none, nominal, or all of the design's")


def _verify_flags(parser: argparse.ArgumentParser) -> None:
    """The flags of a command that verifies the design before it writes its code."""
    _flights_flag(parser)
    parser.add_argument("--strict", action="store_true",
                        help="exit 1, writing nothing, when the design fails a stability, "
                             "limits or flight check (default: a warning)")


def _debug_flag(parser: argparse.ArgumentParser, default: object) -> None:
    parser.add_argument("--debug", action="store_true", default=default,
                        help="print the traceback of an error (default: one line)")


def _parser(commands: dict[str, Callable[[argparse.Namespace], int]]) -> argparse.ArgumentParser:
    parser = _Parser(prog="hovercraft-codegen", formatter_class=_Formatter, epilog=EXAMPLES,
                     description="Verify, generate, simulate, replay, compare, tune, fly on the target "
                                 "and export the observer-based backstepping controller of a "
                                 "hovercraft.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    _debug_flag(parser, False)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser,
                                title="commands", metavar="COMMAND")
    init = _command(sub, "init", "write a complete, commented design file to start from",
                    commands["init"], design=False)
    init.add_argument("file", metavar="FILE", help="the design file to write (required, no default)")
    init.add_argument("--reference", choices=REFERENCE_KINDS, default="ellipse",
                      help="the reference's kind")
    init.add_argument("--force", action="store_true", help="replace the file if it exists")
    verify = _command(sub, "verify", "check the paper's claims and a design's conditions",
                      commands["verify"])
    verify.add_argument("--eps", type=float,
                        help="Young's ε (default: the ε maximising min ϑ_i)")
    verify.add_argument("--json", action="store_true", help="a machine-readable report")
    verify.add_argument("--prove", action="store_true",
                        help="prove the steady nominal flight in ball arithmetic (sampled.proof; "
                             "a claim not proved fails the check, exit 1; needs "
                             "pip install '.[prove]')")
    _flights_flag(verify)
    generate = _command(sub, "generate", "emit C and the Python binding for a design",
                        commands["generate"])
    generate.add_argument("--out", default="generated", metavar="DIR", help="output folder")
    generate.add_argument("--force", action="store_true",
                          help="replace the folder even if it holds files generate did not write")
    _verify_flags(generate)
    simulate = _command(sub, "simulate", "fly the generated C against the true plant",
                        commands["simulate"])
    simulate.add_argument("--duration", type=_positive_float, metavar="S",
                          help="seconds (default: the design's [simulation] duration)")
    simulate.add_argument("--scenario", default="nominal", metavar="NAME",
                          help="a scenario of the design file, or all; in "
                               f"{DESIGN_FILE}: {_scenario_names(default_design())} "
                               "(default: %(default)s)")
    simulate.add_argument("--runs", type=_positive_int, default=1, metavar="N",
                          help="Monte Carlo runs (random initial conditions, disturbances, noise)")
    simulate.add_argument("--seed", type=int, metavar="S",
                          help="random seed (default: the design's [simulation] seed)")
    simulate.add_argument("--out", default="out/simulation", metavar="DIR",
                          help="output folder (one subfolder per scenario for all)")
    simulate.add_argument("--force", action="store_true",
                          help="replace the folder even if it holds files simulate did not write")
    simulate.add_argument("--progress", action="store_true",
                          help="report progress on any flight (default: only on long ones)")
    simulate.add_argument("--csv", action="store_true",
                          help="also write the time series as timeseries.csv (a log replay reads)")
    replay = _command(sub, "replay", "a logged flight through the generated controller",
                      commands["replay"], design=False)
    replay.add_argument("log", metavar="LOG.csv",
                        help="the flight log: columns t, p_x, p_y, psi, omega, a row per tick "
                             "(empty or NaN: missing); required, no default")
    replay.add_argument("design", nargs="?", help=f"design file (default: {DESIGN_FILE})")
    replay.add_argument("--out", default="out/replay", metavar="DIR", help="output folder")
    replay.add_argument("--force", action="store_true",
                        help="replace the folder even if it holds files replay did not write")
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
    tune.add_argument("--budget", type=_at_least(MIN_BUDGET), metavar="N",
                      help=f"candidates to evaluate, at least {MIN_BUDGET} (default: the "
                           "design's [tuning] budget)")
    tune.add_argument("--objective", choices=OBJECTIVES,
                      help="the winner: lowest worst-scenario RMSE (tracking), smallest "
                           "certified bound (bound), the front's knee (balanced) (default: "
                           "the design's [tuning] objective)")
    tune.add_argument("--strategy", choices=STRATEGIES, default="tpe",
                      help="the sampler: multi-objective TPE, NSGA-II, or the earlier "
                           "hand-written search (refine)")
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
    _verify_flags(fmu)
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
    "init": _init, "verify": _verify, "generate": _generate, "simulate": _simulate,
    "replay": _replay, "compare": _compare,
    "tune": _tune, "pil": _pil, "fmu": _fmu}


def _with_flag(error: HovercraftError, args: argparse.Namespace) -> str:
    """The library's message with the command line's flag for the parameter it names."""
    message = str(error).splitlines()[0] if str(error) else type(error).__name__
    parameter = error.parameter
    if parameter is None or parameter == "design" or not hasattr(args, parameter):
        return message
    flag = "--" + parameter.replace("_", "-")
    if isinstance(error, OutputError):
        hint = "; --force replaces it anyway" if error.forcible and hasattr(args, "force") else ""
        return f"{flag} {message}{hint}"
    if message.startswith(f"{parameter} = "):
        return f"{flag} {message[len(parameter) + 3:]}"
    return f"{flag}: {message}"


def _say(message: str) -> None:
    print(f"{PROG}: {message}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    """The command, with the exit code of each way it can end."""
    debug = getattr(args, "debug", False)
    try:
        return args.run(args)
    except VerdictError as error:
        _say(_with_flag(error, args))
        return EXIT_FAIL
    except HovercraftError as error:
        if debug:
            traceback.print_exc()
        _say(_with_flag(error, args) + ("" if debug or "\n" not in str(error) else
                                        " (--debug shows the full output)"))
        return EXIT_USAGE
    except KeyboardInterrupt:
        _say("interrupted; the previous outputs are as they were")
        return EXIT_INTERRUPTED
    except Exception as error:  # a crash is never a finding
        if debug:
            traceback.print_exc()
        text = str(error).splitlines()[0] if str(error) else ""
        _say(f"internal error ({type(error).__name__}{': ' + text if text else ''}); please "
             "report it with the command and the design file" +
             ("" if debug else "; --debug shows the traceback"))
        return EXIT_INTERNAL


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns its exit code (see the module's docstring)."""
    args = _parser(COMMANDS).parse_args(argv)  # a usage error exits 2 here, with one line
    with gathered_warnings() as found:
        code = _run(args)
    for line in found:
        _say(f"warning: {line}")
    return code


if __name__ == "__main__":
    sys.exit(main())
