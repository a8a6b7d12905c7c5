"""Writes design-reference.md, the table of every key of the design file, from
`hovercraft_codegen.design.key_rows()` when a build starts: the page is never typed by hand."""

from __future__ import annotations

from generated_page import connect

PAGE = "design-reference.md"

HEADER = """# Design-file reference

Every key of the design file: its unit, meaning, the values it allows and its default
("required" where it has none). A value outside what is allowed is refused with exit 2
before anything runs. This page is generated from the design's schema (the field metadata of
`hovercraft_codegen.design`'s section dataclasses) each time the documentation is built.
`hovercraft-codegen init FILE` writes a design file with every key at its default.

"""


def page_text() -> str:
    """The page: a short header and `markdown_table()`."""
    from hovercraft_codegen.design import markdown_table

    return HEADER + markdown_table() + "\n"


def setup(app) -> dict:
    return connect(app, PAGE, page_text)
