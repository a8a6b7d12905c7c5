"""The documentation site builds warning-free (as `make docs` builds it), its design-file
reference is the table the schema gives, and the README's example is the docs' own."""

from __future__ import annotations

import html
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hovercraft_codegen.design import key_rows, markdown_table, ranges

SPHINX = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html"]


def build(source: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*SPHINX, str(source), str(out / "html"), "-d", str(out / "doctrees")],
                          capture_output=True, text=True, timeout=300)


def test_make_docs_builds_with_warnings_as_errors(root):
    assert "sphinx-build -W --keep-going -q -b html docs build/docs" in (root / "Makefile").read_text()


@pytest.fixture(scope="module")
def site(root, tmp_path_factory):
    out = tmp_path_factory.mktemp("docs")
    result = build(root / "docs", out)
    return result, out / "html"


@pytest.mark.slow
def test_the_site_builds_without_a_warning(site):
    result, html_dir = site
    assert result.returncode == 0 and result.stderr == "", result.stderr
    for page in ("index", "getting-started", "design-reference", "api", "changelog"):
        assert (html_dir / f"{page}.html").is_file(), page


@pytest.mark.slow
def test_the_key_reference_is_the_schemas_table(root, site):
    """The generated page holds markdown_table() whole, its HTML shows every key with its
    allowed values, and every key has a meaning and what it allows."""
    _, html_dir = site
    page = (root / "docs" / "design-reference.md").read_text(encoding="utf-8")
    assert markdown_table() in page
    shown = html.unescape(re.sub(r"<[^>]+>", "", (html_dir / "design-reference.html").read_text()))
    for row in key_rows():
        assert row.meaning and row.allowed, row.label
        assert row.label in shown and row.allowed in shown, row.label
    assert len(key_rows()) == len(ranges()) == 79  # a new key changes this count on purpose


@pytest.mark.slow
def test_the_api_page_documents_every_curated_name(site):
    import hovercraft_codegen as hc

    _, html_dir = site
    text = (html_dir / "api.html").read_text()
    for name in hc.__all__:
        if name != "__version__":
            assert f'id="hovercraft_codegen.{name}"' in text, name


@pytest.mark.parametrize("link, fails", [("getting-started.md", False), ("no-such-page.md", True)])
def test_a_broken_link_fails_the_build(root, tmp_path, link, fails):
    """The site's own configuration with one page linking to `link`: a missing target is an
    error, an existing one is not."""
    source = tmp_path / "docs"
    shutil.copytree(root / "docs" / "_ext", source / "_ext")
    shutil.copy(root / "docs" / "conf.py", source)
    (source / "index.md").write_text("# Index\n\n```{toctree}\ngetting-started\ndesign-reference\n"
                                     "```\n")
    (source / "getting-started.md").write_text(f"# Start\n\nSee [the page]({link}).\n")
    result = build(source, tmp_path / "out")
    assert (result.returncode != 0) == fails, result.stderr
    assert ("no-such-page.md" in result.stderr) == fails


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, re.S)


def test_the_readmes_example_is_the_python_api_pages(root):
    """The README's example is the one tests/test_api.py runs from docs/python-api.md."""
    (readme_block,) = python_blocks((root / "README.md").read_text())
    (docs_block,) = python_blocks((root / "docs" / "python-api.md").read_text())
    assert readme_block == docs_block


def test_the_readme_is_a_front_door(root):
    readme = (root / "README.md").read_text()
    assert len(readme.splitlines()) <= 150
    assert "make        # main job" in readme and "make test   # the test suite (about 6 minutes" in readme
    for link in re.findall(r"\]\((docs/[^)#]+)", readme):
        target = root / link
        assert target.exists() or link == "docs/design-reference.md", link
