"""Running the command line in tests: its exit code and output, one-line errors, edited
design files and what a command leaves behind."""

from __future__ import annotations

import json
import re
from pathlib import Path

from hovercraft_codegen.cli import main


def design_with(design_path: Path, tmp_path: Path, old: str, new: str) -> str:
    """A copy of the paper's design file with one line changed."""
    text = design_path.read_text()
    assert old in text, old
    path = tmp_path / "design.toml"
    path.write_text(text.replace(old, new, 1))
    return str(path)


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        code = main([str(a) for a in argv])
    except SystemExit as stop:  # argparse's usage errors
        code = stop.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def one_line(err: str, progress: bool = False) -> str:
    """The one message on stderr (with `progress`, the progress lines of work that had
    started aside; unusable input is refused before any)."""
    assert "Traceback" not in err, err
    lines = [line for line in err.strip().splitlines()
             if not (progress and PROGRESS.fullmatch(line))]
    assert len(lines) == 1, err
    assert lines[0].startswith("hovercraft-codegen"), err
    return lines[0]


PROGRESS = re.compile(r"(simulate \S+|compare|tune): \d+/\d+ \w+.*")


def leftovers(folder: Path) -> list[str]:
    """Temporary siblings a writer left behind."""
    return sorted(p.name for p in folder.iterdir() if re.search(r"\.(new|old)-|\.tmp$", p.name))


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def strict_loads(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


