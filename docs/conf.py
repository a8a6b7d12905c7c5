"""Sphinx configuration of the hovercraft_codegen documentation (`make docs`)."""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

from hovercraft_codegen import __version__  # noqa: E402

project = "hovercraft_codegen"
author = "the hovercraft_codegen authors"
copyright = "2026, " + author
release = version = __version__

extensions = [
    "myst_parser",            # the pages are Markdown
    "sphinx.ext.autodoc",     # the API page reads the docstrings
    "numpydoc",               # ... written in numpydoc form
    "design_reference",       # design-reference.md, written from the design's schema
    "cli_reference",          # cli-reference.md, written from the command line's parser
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
smartquotes = False          # values are shown as the design file spells them: "exact", not “exact”
myst_heading_anchors = 3      # [text](page.md#a-heading) links between pages
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
autodoc_typehints = "none"    # the signatures' hints are in the Parameters sections
autodoc_member_order = "bysource"

html_theme = "pydata_sphinx_theme"
html_title = f"hovercraft_codegen {release}"
html_theme_options = {"navigation_depth": 2, "show_toc_level": 2}
