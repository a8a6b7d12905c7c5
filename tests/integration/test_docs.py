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
                                     "cli-reference\n```\n")
    (source / "getting-started.md").write_text(f"# Start\n\nSee [the page]({link}).\n")
    result = build(source, tmp_path / "out")
    assert (result.returncode != 0) == fails, result.stderr
    assert ("no-such-page.md" in result.stderr) == fails


@pytest.mark.slow
def test_the_cli_reference_is_the_parsers_help(root, site):
    """The generated page has a section for every command holding each of its flags, as
    the parser defines them (no flag typed by hand, none missing)."""
    from hovercraft_codegen.cli import COMMANDS, build_parser
    from hovercraft_codegen.cli.parser import subcommands

    _, html_dir = site
    page = (root / "docs" / "cli-reference.md").read_text(encoding="utf-8")
    sections = dict(re.findall(r"\n## `(\w+)`\n\n```text\n(.*?)```", page, re.S))
    commands = subcommands(build_parser(COMMANDS))
    assert list(sections) == list(commands) and set(commands) == set(COMMANDS)
    for name, command in commands.items():
        flags = {o for a in command._actions for o in a.option_strings}
        assert flags and all(flag in sections[name] for flag in flags), name
    assert (html_dir / "cli-reference.html").is_file()


def shell_commands(text: str) -> list[str]:
    """Each `hovercraft-codegen ...` command of the page's shell blocks and inline code (from
    the venv's bin too), comments cut."""
    lines = [line.split("  #")[0].strip() for block in re.findall(r"```(?:sh|console|bash)\n(.*?)```",
                                                                   text, re.S)
             for line in block.splitlines()]
    lines += re.findall(r"(?<!`)`((?:\.venv/bin/)?hovercraft-codegen [^`]+)`(?!`)", text)  # inline
    commands = [line.removeprefix("$ ").removeprefix(".venv/bin/") for line in lines]
    return [line for line in commands if line.startswith("hovercraft-codegen ")
            and not set("[|<") & set(line) and " / " not in line  # a synopsis, not a command
            and len(line.split()) > 2]  # more than a command's name


def test_every_command_on_the_pages_parses(root):
    """Every `hovercraft-codegen` command shown in the docs and the README is one the
    parser accepts (a renamed or dropped flag in the text fails here)."""
    import shlex

    from hovercraft_codegen.cli import COMMANDS, build_parser

    parser = build_parser(COMMANDS)
    pages = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    commands = [(page.name, line) for page in pages for line in shell_commands(page.read_text())]
    assert len(commands) > 15 and len({line.split()[1] for _, line in commands}) >= 6
    for page, line in commands:
        argv = shlex.split(line)[1:]
        if {"--help", "-h", "--version"} & set(argv):
            continue
        try:
            parser.parse_args(argv)
        except SystemExit:
            pytest.fail(f"{page}: {line}")


def test_the_command_check_sees_a_wrong_flag():
    from hovercraft_codegen.cli import COMMANDS, build_parser

    parser = build_parser(COMMANDS)
    text = "```sh\nhovercraft-codegen simulate --no-such-flag 1\n```\n"
    (line,) = shell_commands(text)
    with pytest.raises(SystemExit):
        parser.parse_args(line.split()[1:])


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, re.S)


# The pages' Python blocks and the test that runs each (a new block needs one).
RUN_BY = {"README.md": "test_the_readmes_example_is_the_python_api_pages",
          "python-api.md": "tests/integration/test_api.py::test_python_api_example_runs",
          "interop.md": "tests/interop/test_iosys.py", "generate.md": "test_the_generated_functions_block_runs"}


def test_every_python_block_of_the_pages_is_run(root):
    pages = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    assert {page.name for page in pages if python_blocks(page.read_text())} == set(RUN_BY)


def test_the_generated_functions_block_runs(root):
    """generate.md's block, on one vehicle's sample inputs (its names are the arguments)."""
    import math

    (block,) = python_blocks((root / "docs" / "generate.md").read_text())
    names = dict(nan=math.nan, p=[0.1, -0.2], psi=0.3, omega=0.05, v_hat=[0.2, 0.0],
                 fv_hat=[0.0, 0.0], fomega_hat=0.0, pd=[0.0, 0.0], pd1=[0.1, 0.0],
                 pd2=[0.0, 0.1], pd3=[0.0, 0.0], t=1.5)
    exec(compile(block, "generate.md", "exec"), names)  # noqa: S102 - the page's own example
    assert math.isfinite(names["T"]) and math.isfinite(names["tau"]) and names["status"] >= 0


def test_the_readmes_example_is_the_python_api_pages(root):
    """The README's example is the one tests/test_api.py runs from docs/python-api.md."""
    (readme_block,) = python_blocks((root / "README.md").read_text())
    (docs_block,) = python_blocks((root / "docs" / "python-api.md").read_text())
    assert readme_block == docs_block


GENERATED_PAGES = ("docs/design-reference.md", "docs/cli-reference.md")  # written at build time


def test_the_readme_is_a_front_door(root):
    readme = (root / "README.md").read_text()
    assert len(readme.splitlines()) <= 150
    assert "make        # main job" in readme and "make test   # the test suite (6 to 7 minutes" in readme
    for link in re.findall(r"\]\((docs/[^)#]+)", readme):
        target = root / link
        assert target.exists() or link in GENERATED_PAGES, link
