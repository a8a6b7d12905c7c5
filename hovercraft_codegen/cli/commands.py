"""The commands of the command line, one function each: the parsed arguments in, the exit
code out (errors raise; `cli.main` turns them into exit codes and one-line messages)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from contextlib import nullcontext
from pathlib import Path

from ..design import BUDGET, Design, check_argument, load_design
from ..errors import HovercraftError, OutputError, VerdictError
from ..paths import default_design

__all__ = ["COMMANDS", "UsageError", "say", "EXIT_PASS", "EXIT_FAIL", "EXIT_USAGE", "EXIT_INTERNAL",
           "EXIT_INTERRUPTED", "PROG"]

EXIT_PASS, EXIT_FAIL, EXIT_USAGE, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
PROG = "hovercraft-codegen"
LONG_FLIGHT_S = 600  # simulated seconds (runs × duration) from which simulate reports progress


def say(message: str) -> None:
    """A line on stderr in the tool's name."""
    print(f"{PROG}: {message}", file=sys.stderr)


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



def _load(path: str, reference: bool = True):
    """The design file, its reference built at once (unless `reference` is false): a
    formula or a path that cannot be flown is unusable input before any work starts."""
    design = load_design(path)
    if reference:
        from ..analysis.trajectory import reference_trajectory

        reference_trajectory(design)
    return design


def _verify(args: argparse.Namespace) -> int:
    from ..verification.scenario_flights import start_flights

    design = _design(args, reference=False)
    if args.prove:
        from ..verification.proof import require

        require()  # before any work: exit 2 without python-flint
    if args.flights != "none":
        _generated_once(design)
    flying = start_flights(design, args.flights)  # in C while SymPy loads and the checks run

    from ..outputs import strict_json
    from ..verification.report import render_table, verify

    with _ProofProgress() as progress:
        report = verify(design, eps=args.eps, flights=args.flights, flying=flying,
                        prove=args.prove, progress=progress)
    print(strict_json(report.as_json()) if args.json else render_table(report),
          end="" if args.json else "\n")
    return EXIT_PASS if report.passed else EXIT_FAIL


class _ProofProgress:
    """The prover's progress (cells done of a total it learns on the way), a bar or lines."""

    def __init__(self) -> None:
        self.bar = None

    def __call__(self, done: int, total: int, note: str) -> None:
        from ..reports.progress import Progress

        if self.bar is None:
            self.bar = Progress("prove", total, "cells")
        self.bar.update(done, note)

    def __enter__(self) -> "_ProofProgress":
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.close()


def _verified(design: Design, args: argparse.Namespace) -> dict:
    """`verify` before writing code: one warning line naming the failed checks of whether
    the design flies (exit 1 with --strict); the record for the manifest."""
    from ..verification.report import release_record, verify

    record = release_record(verify(design, flights=args.flights))
    failed = record["failed_flying_checks"]
    if failed:
        message = (f"the design fails {', '.join(failed)} (`{PROG} verify` says why)")
        if args.strict:
            raise VerdictError(message + "; nothing written (--strict)")
        say(f"warning: {message}")
    return record


def _generate(args: argparse.Namespace) -> int:
    from ..emit.codegen import generate

    design = _design(args)
    result = generate(design, args.out, force=args.force, verification=_verified(design, args))
    radius = result.manifest["spectral_radius"]
    print(f"wrote {len(result.files)} files to {result.directory} "
          f"({result.manifest['discretisation']} observer; discrete spectral radius "
          f"euler {radius['euler']:.6f}, exact {radius['exact']:.6f})")
    return EXIT_PASS


def _simulate(args: argparse.Namespace) -> int:
    from ..outputs import output_folder
    from ..reports.progress import Progress
    from ..reports.simulation import summary_line, write_outputs, write_scenario_table
    from ..simulation.sim import estimate, simulate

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
            with (Progress(f"simulate {name}", cost.ticks, "ticks", plain=args.progress)
                  if long_flight else nullcontext(False)) as progress:
                result = simulate(design, duration=args.duration, scenario=name, runs=args.runs,
                                  seed=args.seed, progress=progress)
            written = write_outputs(result, design, staging / name if len(names) > 1 else staging,
                                    csv=args.csv)
            print(summary_line(result.summary))
            for line in result.summary.warnings:
                print(f"  numerical warning: {line}")
            where = Path(args.out) / name if len(names) > 1 else Path(args.out)
            print(f"wrote {', '.join(written)} to {where}")
            results.append(result)
        if len(names) > 1:
            table = write_scenario_table(results, design, staging)
            print(f"wrote {Path(args.out) / table.name}")
    return EXIT_PASS if all(r.summary.passed for r in results) else EXIT_FAIL


def _replay(args: argparse.Namespace) -> int:
    from ..reports.replay import replay_summary, write_replay
    from ..simulation.controller import controller_for
    from ..simulation.replay import read_log, replay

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

    from ..simulation.controller import generated_at_hand, generated_for

    if generated_at_hand(design) is not None:
        return
    from ..analysis.trajectory import reference_trajectory

    reference_trajectory(design)  # a reference that cannot be built is refused first
    start = time.perf_counter()
    say("generating and building this design's controller (once per design)")
    generated_for(design)
    say(f"built in {time.perf_counter() - start:.1f} s")


def _compare(args: argparse.Namespace) -> int:
    from ..outputs import output_files
    from ..reports.progress import Progress
    from ..simulation import compare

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
    from ..outputs import output_files
    from ..reports.progress import Progress
    from ..reports.tuning import tuned_outputs, write_tuned
    from ..tuning.executor import cluster
    from ..tuning.optimise import optimise
    from ..tuning.search import check_search, check_tuning
    from ..tuning.select import select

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
    from ..pil import fly
    from ..reports.pil import render_table, write_pil
    from ..reports.progress import Progress

    design = _design(args)
    ticks = round(args.duration * design.loop.rate_hz)
    with Progress("pil", ticks, "ticks") as bar:  # the target's flight: a bar on a terminal
        result = fly(design, scenario=args.scenario, duration=args.duration, seed=args.seed,
                     progress=bar)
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
    from ..interop.fmu import write_fmu

    design = _design(args)
    _verified(design, args)
    result = write_fmu(design, args.out)  # a compiler that fails: BuildError, exit 2
    built = (f"binary for {result.binary}" if result.binary else
             "no binary (this machine is not one of FMI 2.0's platforms): sources only")
    print(f"wrote {result.path}: FMI 2.0 co-simulation, GUID {result.guid}, {built}")
    return EXIT_PASS


def _init(args: argparse.Namespace) -> int:
    from ..starter import write_starter

    try:
        path = write_starter(args.file, args.reference, force=args.force)
    except OutputError as error:
        if error.forcible:
            raise UsageError(f"{error}; --force replaces it") from None
        raise
    print(f"wrote {path}: a complete design, reference of kind {args.reference}; check it "
          f"with `{PROG} verify {path}`")
    return EXIT_PASS



COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "init": _init, "verify": _verify, "generate": _generate, "simulate": _simulate,
    "replay": _replay, "compare": _compare,
    "tune": _tune, "pil": _pil, "fmu": _fmu}


