"""The command line's parser: every command's flags, the shared ones defined once (parent
parsers), argparse's errors in the tool's one-line form. Building it reads no file."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from .._version import __version__
from ..design import OBJECTIVES, REFERENCE_KINDS
from ..paths import DESIGN_FILE, default_design
from ..tuning import MIN_BUDGET, STRATEGIES
from ..verification.scenario_flights import FLIGHTS
from .commands import PROG

__all__ = ["build_parser", "subcommands"]

Command = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        """argparse's usage errors in the tool's own form: one line, the command named."""
        command = self.prog.removeprefix(PROG).strip()
        self.exit(2, f"{PROG}: {command + ': ' if command else ''}{message}\n")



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
    """Examples kept as written; every argument's default shown, unless its help says it;
    the default design's scenarios read only when a help that names them is shown."""

    def _expand_help(self, action: argparse.Action) -> str:
        text = super()._expand_help(action)
        return text.replace(SCENARIOS, _scenario_names(default_design())) if SCENARIOS in text \
            else text

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if isinstance(action, argparse._StoreTrueAction) and "default" not in text:
            return text + " (default: off)"
        if "default" in text or any(action.default is v for v in (None, False, argparse.SUPPRESS)):
            return text
        return super()._get_help_string(action)


SCENARIOS = "{scenarios}"  # filled in when the help is shown: building the parser reads no file


def _scenario_names(design: Path | None) -> str:
    """The scenarios of a design file, read without validation (for the help text)."""
    import tomllib

    try:
        names = list(tomllib.loads(design.read_text())["scenario"])
    except (AttributeError, OSError, KeyError, ValueError, TypeError):
        return "its [scenario.NAME] tables"
    return ", ".join(["nominal"] + [n for n in names if n != "nominal"])


def _command(sub, name: str, help: str, run: Command, design: bool,
             parents: list[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    parser = sub.add_parser(name, help=help, description=help[0].upper() + help[1:] + ".",
                            formatter_class=_Formatter, parents=parents)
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


def _shared() -> dict[str, argparse.ArgumentParser]:
    """The flags several commands share, each defined once (argparse parents)."""
    def parent(*flags: tuple[str, dict]) -> argparse.ArgumentParser:
        made = argparse.ArgumentParser(add_help=False)
        for name, options in flags:
            made.add_argument(name, **options)
        return made

    return {
        "force": parent(("--force", dict(action="store_true", help="replace an existing output, "
                                          "even one holding files this command did not write"))),
        "seed": parent(("--seed", dict(type=int, metavar="S", help="random seed (default: the "
                                       "design's [simulation] seed)"))),
        "scenario": parent(("--scenario", dict(default="nominal", metavar="NAME",
                                               help="a scenario of the design file; in "
                                                    f"{DESIGN_FILE}: {SCENARIOS}"))),
    }


def _out(parser: argparse.ArgumentParser, default: str | None, metavar: str, what: str) -> None:
    parser.add_argument("--out", default=default, metavar=metavar, help=what)


def _duration(parser: argparse.ArgumentParser, default: float | None, what: str) -> None:
    parser.add_argument("--duration", type=_positive_float, default=default, metavar="S", help=what)


def _init_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="the design file to write (required, no default)")
    p.add_argument("--reference", choices=REFERENCE_KINDS, default="ellipse",
                   help="the reference's kind")


def _verify_command_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--eps", type=float, help="Young's ε (default: the ε maximising min ϑ_i)")
    p.add_argument("--json", action="store_true", help="a machine-readable report")
    p.add_argument("--prove", action="store_true",
                   help="prove the steady nominal flight in ball arithmetic (sampled.proof; a claim "
                        "not proved fails the check, exit 1; needs pip install '.[prove]')")
    _flights_flag(p)


def _generate_flags(p: argparse.ArgumentParser) -> None:
    _out(p, "generated", "DIR", "output folder")
    _verify_flags(p)


def _simulate_flags(p: argparse.ArgumentParser) -> None:
    _duration(p, None, "seconds (default: the design's [simulation] duration)")
    p.add_argument("--runs", type=_positive_int, default=1, metavar="N",
                   help="Monte Carlo runs (random initial conditions, disturbances, noise)")
    _out(p, "out/simulation", "DIR", "output folder (one subfolder per scenario for all)")
    p.add_argument("--progress", action="store_true",
                   help="report progress on any flight (default: only on long ones)")
    p.add_argument("--csv", action="store_true",
                   help="also write the time series as timeseries.csv (a log replay reads)")


def _replay_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG.csv", help="the flight log: columns t, p_x, p_y, psi, "
                   "omega, a row per tick (empty or NaN: missing); required, no default")
    p.add_argument("design", nargs="?", help=f"design file (default: {DESIGN_FILE})")
    _out(p, "out/replay", "DIR", "output folder")


def _compare_flags(p: argparse.ArgumentParser) -> None:
    _duration(p, 200.0, "seconds per flight")
    _out(p, None, "FILE", "also write the markdown table here (default: print only)")


def _tune_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fix", metavar="NAMES",
                   help="comma-separated gains to hold, e.g. k1,zeta_v (default: none)")
    p.add_argument("--budget", type=_at_least(MIN_BUDGET), metavar="N",
                   help=f"candidates to evaluate, at least {MIN_BUDGET} (default: the design's "
                        "[tuning] budget)")
    p.add_argument("--objective", choices=OBJECTIVES,
                   help="the winner: lowest worst-scenario RMSE (tracking), smallest certified "
                        "bound (bound), the front's knee (balanced) (default: the design's "
                        "[tuning] objective)")
    p.add_argument("--strategy", choices=STRATEGIES, default="tpe",
                   help="the sampler: multi-objective TPE, NSGA-II, or the earlier hand-written "
                        "search (refine)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="the search's random seed")
    _out(p, "tuned.toml", "FILE", "tuned design file (report and Pareto plot beside it)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="local Dask workers, 0 for serial")


def _fmu_flags(p: argparse.ArgumentParser) -> None:
    _out(p, "hovercraft.fmu", "FILE.fmu", "the FMU")
    _verify_flags(p)


def _pil_flags(p: argparse.ArgumentParser) -> None:
    _duration(p, 60.0, "seconds")
    _out(p, "out/pil", "DIR", "output folder")


# command: (what it does, its own flags, the shared flags it takes, whether it reads a design)
SPEC: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None], tuple[str, ...], bool]] = {
    "init": ("write a complete, commented design file to start from", _init_flags, ("force",),
             False),
    "verify": ("check the paper's claims and a design's conditions", _verify_command_flags, (),
               True),
    "generate": ("emit C and the Python binding for a design", _generate_flags, ("force",), True),
    "simulate": ("fly the generated C against the true plant", _simulate_flags,
                 ("scenario", "seed", "force"), True),
    "replay": ("a logged flight through the generated controller", _replay_flags, ("force",),
               False),
    "compare": ("what sampling costs: discretisations vs continuous time", _compare_flags, (),
                True),
    "tune": ("search certified gains that work at the loop rate", _tune_flags, (), True),
    "fmu": ("an FMI 2.0 co-simulation FMU of the generated controller", _fmu_flags, (), True),
    "pil": ("processor in the loop: the Cortex-M4F build on QEMU", _pil_flags,
            ("scenario", "seed"), True),
}


def build_parser(commands: dict[str, Command]) -> argparse.ArgumentParser:
    """The whole command line, each of `commands` (name → function) with its flags."""
    parser = _Parser(prog=PROG, formatter_class=_Formatter, epilog=EXAMPLES,
                     description="Verify, generate, simulate, replay, compare, tune, fly on the target "
                                 "and export the observer-based backstepping controller of a "
                                 "hovercraft.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    _debug_flag(parser, False)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser,
                                title="commands", metavar="COMMAND")
    shared = _shared()
    for name, (what, flags, parents, design) in SPEC.items():
        command = _command(sub, name, what, commands[name], design,
                           [shared[p] for p in parents])
        flags(command)
    return parser


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The commands of a parser `build_parser` made, by name, in their order."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)
