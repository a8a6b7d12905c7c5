"""The template engine of the emitted C: Jinja2, strict about undefined names.

Templates live in `templates/`; `macros.jinja` holds the pieces they share (struct
definitions, finiteness tests, kernel calls, C literals). A later stage with C of its own
(the FMU's wrapper in `interop/templates/`) renders it in `environment(its package)`, with
the same settings.
"""

from __future__ import annotations

import math
from functools import cache

import jinja2

__all__ = ["environment", "render_template"]

EMIT = "hovercraft_codegen.emit"


@cache
def environment(package: str = EMIT) -> jinja2.Environment:
    """The environment of the templates in `package`'s `templates/` folder, one for every
    package: a misspelt variable fails the render."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader(package, "templates"),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True, autoescape=False)
    env.tests["finite"] = math.isfinite
    return env


def render_template(name: str, **values: object) -> str:
    """Template `name` rendered with `values`."""
    return environment().get_template(name).render(**values)
