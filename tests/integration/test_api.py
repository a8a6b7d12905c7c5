"""The curated top level: every name resolves, lazily; the runtime path loads no generator;
the Python example of docs/python-api.md (the README's too) runs as written."""

from __future__ import annotations

import importlib.metadata
import re
import shutil
import subprocess
import sys

import pytest

import hovercraft_codegen as hc

GENERATOR = ("sympy", "casadi", "control", "scipy", "matplotlib")


def test_every_curated_name_resolves():
    for name in hc.__all__:
        assert getattr(hc, name) is not None, name
        assert name in dir(hc)
    with pytest.raises(AttributeError, match="no_such_name"):
        hc.no_such_name  # noqa: B018


def test_the_curated_names_are_the_stages_own():
    from hovercraft_codegen.design import load_design
    from hovercraft_codegen.runtime.wrapper import load_generated
    from hovercraft_codegen.simulation.sim import simulate

    assert (hc.load_design, hc.load_generated, hc.simulate) == (load_design, load_generated,
                                                                 simulate)


def test_one_version_source():
    assert importlib.metadata.version("hovercraft_codegen") == hc.__version__


def test_loading_the_controller_imports_no_generator():
    code = ("import sys, hovercraft_codegen as h; h.load_generated(); "
            f"print([m for m in {GENERATOR!r} if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def python_api_example(page: str) -> str:
    (block,) = re.findall(r"```python\n(.*?)```", page, re.S)
    return block


@pytest.mark.slow
def test_python_api_example_runs(root, tmp_path, monkeypatch, capsys):
    shutil.copytree(root / "design", tmp_path / "design")
    monkeypatch.chdir(tmp_path)
    page = (root / "docs" / "python-api.md").read_text()
    exec(compile(python_api_example(page), "docs/python-api.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert re.fullmatch(r"RMSE \|z1\| 0\.\d{3} m", printed[0])
    assert printed[1] == "certified: False"
    assert "no_such_design.toml" in printed[2]
    assert (tmp_path / "out" / "k3_generated" / "manifest.json").is_file()
