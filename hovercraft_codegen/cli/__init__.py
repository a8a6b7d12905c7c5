"""Command line: `hovercraft-codegen init|verify|generate|simulate|replay|compare|tune|pil|fmu`.

Exit codes: 0 every condition holds (the flight passes), 1 a condition or verdict fails,
2 unusable input (a design value, an argument, an output path, a missing tool; one line
naming it), 3 an internal error (one line; the traceback with --debug).
"""

from __future__ import annotations

import argparse
import traceback
from collections.abc import Sequence

from ..errors import HovercraftError, OutputError, VerdictError, gathered_warnings
from .commands import (
    COMMANDS,
    EXIT_FAIL,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_PASS,
    EXIT_USAGE,
    PROG,
    say,
)
from .parser import build_parser

__all__ = ["main", "COMMANDS", "build_parser", "EXIT_PASS", "EXIT_FAIL", "EXIT_USAGE",
           "EXIT_INTERNAL", "PROG"]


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
    if error.value is not None and error.problem is not None:
        return f"{flag} {error.value}: {error.problem}"
    return f"{flag}: {message}"


def _run(args: argparse.Namespace) -> int:
    """The command, with the exit code of each way it can end."""
    debug = getattr(args, "debug", False)
    try:
        return args.run(args)
    except VerdictError as error:
        say(_with_flag(error, args))
        return EXIT_FAIL
    except HovercraftError as error:
        if debug:
            traceback.print_exc()
        say(_with_flag(error, args) + ("" if debug or "\n" not in str(error) else
                                        " (--debug shows the full output)"))
        return EXIT_USAGE
    except KeyboardInterrupt:
        say("interrupted; the previous outputs are as they were")
        return EXIT_INTERRUPTED
    except Exception as error:  # a crash is never a finding
        if debug:
            traceback.print_exc()
        text = str(error).splitlines()[0] if str(error) else ""
        say(f"internal error ({type(error).__name__}{': ' + text if text else ''}); please "
             "report it with the command and the design file" +
             ("" if debug else "; --debug shows the traceback"))
        return EXIT_INTERNAL


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns its exit code (see the module's docstring)."""
    args = build_parser(COMMANDS).parse_args(argv)  # a usage error exits 2 here, with one line
    with gathered_warnings() as found:
        code = _run(args)
    for line in found:
        say(f"warning: {line}")
    return code
