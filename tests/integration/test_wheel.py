"""A wheel that works: installed elsewhere, run from any folder, nothing written beside
the package."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

INSTALLED_CHECK = """
import sys, numpy as np
import hovercraft_codegen as h
from hovercraft_codegen import cli, paths
from hovercraft_codegen.errors import BuildError
assert h.__file__.startswith(sys.argv[1]), h.__file__
assert paths.checkout_root() is None and paths.default_design() is None
ctrl = h.load_generated("gen")
T, tau = ctrl.control_law([1.0, 0.0], 0.1, 0.0, [0, 0], [0, 0], 0.0, *ctrl.reference(0.0)[:4])
assert np.isfinite(T) and np.isfinite(tau)
try:
    h.load_generated()
except BuildError as error:
    print("no default:", error)
print("verify without a design:", cli.main(["verify"]))
print("simulate:", cli.main(["simulate", "my.toml", "--duration", "2", "--out", "sim"]))
"""


@pytest.mark.slow
def test_a_wheel_install_works_from_any_folder(root, design_path, tmp_path):
    """`pip install .` (not editable) into a fresh venv that sees the project's dependencies:
    every command from a folder outside the checkout, build caches in the user cache."""
    import sys
    import sysconfig

    source = tmp_path / "source"
    for name in subprocess.run(["git", "ls-files"], cwd=root, capture_output=True, text=True,
                               check=True).stdout.splitlines():
        if (root / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            (source / name).write_bytes((root / name).read_bytes())
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    where = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    site = Path(subprocess.run([str(python), "-c", where], capture_output=True, text=True,
                               check=True).stdout.strip())
    (site / "project_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    # Offline and fast: the project's setuptools builds the wheel, no dependency is fetched.
    build = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install",
                            "--quiet", "--no-deps", "--no-build-isolation", "--no-index", str(source)],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    installed = sorted(p.name for p in site.iterdir())
    assert "hovercraft_codegen" in installed
    package = source / "hovercraft_codegen"
    data = {p.relative_to(package) for p in package.rglob("*") if p.is_file() and p.suffix != ".py"}
    assert {p.relative_to(site / "hovercraft_codegen") for p in
            (site / "hovercraft_codegen").rglob("*") if p.is_file()} >= data  # templates, firmware
    elsewhere, cache = tmp_path / "elsewhere", tmp_path / "cache"
    elsewhere.mkdir()
    (elsewhere / "my.toml").write_text(design_path.read_text())
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path / "home"),
           "HOVERCRAFT_CODEGEN_CACHE": str(cache)}

    def cli(*argv: str) -> subprocess.CompletedProcess:
        return subprocess.run([str(venv / "bin" / "hovercraft-codegen"), *argv], cwd=elsewhere,
                              env=env, capture_output=True, text=True, timeout=600)

    verified = cli("verify", "my.toml")
    assert verified.returncode == 1 and "a condition FAILS" in verified.stdout, verified.stderr
    generated = cli("generate", "my.toml", "--out", "gen")
    assert generated.returncode == 0 and (elsewhere / "gen" / "hovercraft.c").exists(), generated.stderr
    check = subprocess.run([str(python), "-c", INSTALLED_CHECK, str(site)], cwd=elsewhere, env=env,
                           capture_output=True, text=True, timeout=600)
    assert check.returncode == 0, check.stderr
    assert "no default: no generated/ folder" in check.stdout
    assert "verify without a design: 2" in check.stdout and "no design file given" in check.stderr
    assert "simulate: 0" in check.stdout and (elsewhere / "sim" / "summary.json").exists()
    assert sorted(p.name for p in site.iterdir()) == installed  # nothing written beside the package
    assert not list((site / "hovercraft_codegen").rglob("*.so"))
    assert {p.name for p in cache.iterdir()} >= {"extensions", "flights", "designs"}
