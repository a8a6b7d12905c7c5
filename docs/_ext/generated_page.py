"""A page of the site written from the code when a build starts, never typed by hand: the
shared part of the design and command-line references."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path


def connect(app, page: str, text: Callable[[], str]) -> dict:
    """Have `app` write `page` into its source folder from `text()` when a build starts
    (only when the text changed, so an unchanged page is not read again)."""

    def write(app) -> None:
        path = Path(app.srcdir) / page
        wanted = text()
        if not path.is_file() or path.read_text(encoding="utf-8") != wanted:
            path.write_text(wanted, encoding="utf-8")

    app.connect("builder-inited", write)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
