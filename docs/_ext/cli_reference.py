"""Writes cli-reference.md, every command's usage and flags, from the command line's own
parser (`hovercraft_codegen.cli.build_parser`) when a build starts: never typed by hand."""

from __future__ import annotations

import os

from generated_page import connect

PAGE = "cli-reference.md"
WIDTH = "100"  # argparse wraps the help at $COLUMNS

HEADER = """# Command-line reference

Every command of `hovercraft-codegen` with its arguments, flags and defaults, as
`hovercraft-codegen COMMAND --help` prints them. This page is generated from the command
line's parser each time the documentation is built. Exit codes: 0 every condition holds, 1 a
condition or verdict fails, 2 unusable input, 3 an internal error (the outputs page says
what each command writes).

"""


def page_text() -> str:
    """The page: the top-level help, then one section per command."""
    from hovercraft_codegen.cli import COMMANDS, build_parser
    from hovercraft_codegen.cli.parser import subcommands

    columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = WIDTH  # the same wrapping on every machine
    try:
        parser = build_parser(COMMANDS)
        parts = [HEADER, "```text\n" + parser.format_help() + "```\n"]
        for name, command in subcommands(parser).items():
            parts += [f"\n## `{name}`\n\n", "```text\n" + command.format_help() + "```\n"]
    finally:
        if columns is None:
            os.environ.pop("COLUMNS")
        else:
            os.environ["COLUMNS"] = columns
    return "".join(parts)


def setup(app) -> dict:
    return connect(app, PAGE, page_text)
