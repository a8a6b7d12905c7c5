"""Code generation: golden files, determinism, refusal of unstable designs, atomic output,
stamps and manifest, and the SymPy → CasADi translation of the law."""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from hovercraft_codegen.analysis.discretise import discretise
from hovercraft_codegen.analysis.values import symbol_values
from hovercraft_codegen.design import load_design
from hovercraft_codegen.emit.codegen import generate, render, uncarried_inputs, unchecked_lvalues
from hovercraft_codegen.emit.kernels import _compact, build_kernels
from hovercraft_codegen.errors import GenerationError
from hovercraft_codegen.symbolic.backstepping import control_law
from hovercraft_codegen.symbolic.model import symbols
from tests.inputs import kernel_columns, random_points
from tests.oracles import direct_control_law

HASH_SEEDS = ("0", "12345")


def cli_command(*args: str) -> list[str]:
    """`hovercraft-codegen ARGS` through the installed console script of this venv."""
    script = Path(sys.executable).with_name("hovercraft-codegen")
    if script.exists():
        return [str(script), *args]
    return [sys.executable, "-m", "hovercraft_codegen.cli", *args]


def unstable_design_text(text: str) -> str:
    """The default design with a huge σ_v and the Euler observer (unstable at 45 Hz)."""
    out, n_sigma = re.subn(r"(?m)^sigma_v\s*=\s*[^#\n]*", "sigma_v = 2000.0 ", text)
    out, n_scheme = re.subn(r'(?m)^discretisation\s*=\s*"[a-z]+"', 'discretisation = "euler"', out)
    assert n_sigma == 1 and n_scheme == 1, "design file layout changed"
    return out


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """Every file under `folder` with its bytes and modification time."""
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def leftovers(parent: Path, name: str) -> list[str]:
    """Staging or retired folders that generate() left next to `parent / name`."""
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{name}."))


def previous_output(parent: Path) -> Path:
    """A folder an earlier `generate` wrote: its manifest lists its files."""
    out = parent / "out"
    out.mkdir()
    (out / "manifest.json").write_text('{"files": {"hovercraft.c": "0", "old.c": "0"}}\n')
    (out / "hovercraft.c").write_text("/* previous contents */\n")
    (out / "old.c").write_text("/* a file of an older generator */\n")
    return out


@pytest.fixture(scope="module")
def verification(design) -> dict:
    """What `generate` records of the design in its manifest: what `verify` found."""
    from hovercraft_codegen.verification.report import release_record, verify

    return release_record(verify(design))


@pytest.fixture(scope="module")
def rendered(design, verification) -> dict[str, str]:
    return render(design, verification=verification)


@pytest.fixture(scope="module")
def cli_runs(tmp_path_factory, root, design_path):
    """The CLI in subprocesses, run concurrently: `generate` under two hash seeds, and
    `generate` of an unstable design over an existing output folder."""
    folder = tmp_path_factory.mktemp("cli")
    bad = folder / "unstable.toml"
    bad.write_text(unstable_design_text(design_path.read_text()))
    previous = previous_output(folder)
    before = snapshot(previous)
    jobs = {}
    for seed in HASH_SEEDS:
        env = os.environ | {"PYTHONHASHSEED": seed}
        jobs[seed] = subprocess.Popen(
            cli_command("generate", str(design_path), "--out", str(folder / f"seed{seed}")),
            cwd=root, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    jobs["unstable"] = subprocess.Popen(
        cli_command("generate", str(bad), "--out", str(previous)), cwd=root,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    results = {}
    for key, job in jobs.items():
        out, err = job.communicate(timeout=300)
        results[key] = subprocess.CompletedProcess(job.args, job.returncode, out, err)
    return dict(root=folder, results=results, previous=previous, before=before)


# --- (a) golden files ---------------------------------------------------------------

def golden_differences(folder: Path, rendered: dict[str, str]) -> list[str]:
    """What differs between `folder` and the generator's output, byte for byte."""
    on_disk = {p.name for p in folder.iterdir()}
    problems = [f"extra file {n}" for n in sorted(on_disk - set(rendered))]
    problems += [f"missing file {n}" for n in sorted(set(rendered) - on_disk)]
    problems += [f"{n} differs" for n in sorted(on_disk & set(rendered))
                 if (folder / n).read_bytes() != rendered[n].encode("utf-8")]
    return problems


def test_generated_folder_matches_the_generator(rendered, generated_dir):
    """generated/ is exactly what the generator renders from design/hovercraft.toml:
    an edited, missing or extra file fails here (regenerate with `make generate`)."""
    assert golden_differences(generated_dir, rendered) == []


@pytest.mark.parametrize("edit", ["byte", "extra", "missing"])
def test_golden_comparison_catches_edits(rendered, tmp_path, generated_dir, edit):
    copy = tmp_path / "generated"
    copy.mkdir()
    for name in rendered:
        (copy / name).write_bytes((generated_dir / name).read_bytes())
    assert golden_differences(copy, rendered) == []
    if edit == "byte":
        data = bytearray((copy / "hovercraft.c").read_bytes())
        data[len(data) // 2] ^= 0x01
        (copy / "hovercraft.c").write_bytes(bytes(data))
    elif edit == "extra":
        (copy / "notes.txt").write_text("hand-made\n")
    else:
        (copy / "hovercraft.h").unlink()
    assert len(golden_differences(copy, rendered)) == 1


def test_render_uses_the_design_file(rendered, design_path, verification):
    assert rendered == render(load_design(design_path), verification=verification)


# --- (b) determinism across processes --------------------------------------------

@pytest.mark.slow
def test_generate_is_deterministic_across_hash_seeds(cli_runs, generated_dir):
    folders = []
    for seed in HASH_SEEDS:
        result = cli_runs["results"][seed]
        assert result.returncode == 0, result.stderr
        assert result.stderr == ""
        assert "wrote" in result.stdout
        folders.append(snapshot(cli_runs["root"] / f"seed{seed}"))
    contents = [{name: data for name, (data, _) in folder.items()} for folder in folders]
    assert contents[0] == contents[1]
    checked_in = {p.name: p.read_bytes() for p in generated_dir.iterdir()}
    assert contents[0] == checked_in


# --- (c) refusal of an unstable discrete observer and atomic output ----------------

@pytest.fixture(scope="module")
def unstable(design):
    bad = design.replace(observer={"sigma_v": 2000.0}, loop={"discretisation": "euler"})
    assert not discretise(bad).stable and discretise(bad).spectral_radius > 1
    assert discretise(bad, "exact").stable  # the exact scheme maps the poles inside
    return bad


def test_unstable_observer_is_refused(unstable, tmp_path):
    previous = previous_output(tmp_path)
    before = snapshot(previous)
    with pytest.raises(GenerationError) as info:
        generate(unstable, previous)
    message = str(info.value)
    assert "\n" not in message and "unstable" in message and "spectral radius" in message
    assert snapshot(previous) == before
    assert leftovers(tmp_path, "out") == []
    with pytest.raises(GenerationError):
        generate(unstable, tmp_path / "fresh")
    assert not (tmp_path / "fresh").exists() and leftovers(tmp_path, "fresh") == []


@pytest.mark.slow
def test_cli_refuses_with_exit_code_2_and_one_line(cli_runs):
    result = cli_runs["results"]["unstable"]
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("hovercraft-codegen: "), result.stderr
    assert "unstable" in lines[0] and "Traceback" not in result.stderr
    assert snapshot(cli_runs["previous"]) == cli_runs["before"]
    assert leftovers(cli_runs["root"], "out") == []


def test_generate_replaces_the_folder(design, rendered, verification, tmp_path):
    previous = previous_output(tmp_path)
    result = generate(design, previous, verification=verification)
    assert result.directory == previous.resolve()
    assert sorted(p.name for p in previous.iterdir()) == sorted(rendered)  # old.c is gone
    assert all((previous / n).read_text(encoding="utf-8") == t for n, t in rendered.items())
    assert result.manifest == json.loads(rendered["manifest.json"])
    assert leftovers(tmp_path, "out") == []


def test_generated_folder_is_readable_like_any_other(design, tmp_path):
    """Not the private 0700 mode of a temporary directory: the umask decides."""
    mask = os.umask(0o022)
    try:
        generate(design, tmp_path / "out")
    finally:
        os.umask(mask)
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o755


def _failing_after(count: int, original):
    """Path.write_text that fails after `count` writes into a staging folder of generate()."""
    calls = {"n": 0}

    def method(self, *args, **kwargs):
        if self.parent.name.startswith(".out.new-"):
            calls["n"] += 1
            if calls["n"] > count:
                raise OSError(28, "No space left on device (simulated)")
        return original(self, *args, **kwargs)

    method.calls = calls
    return method


def test_failure_while_writing_keeps_the_previous_folder(design, tmp_path, monkeypatch):
    previous = previous_output(tmp_path)
    before = snapshot(previous)
    failing = _failing_after(3, Path.write_text)
    monkeypatch.setattr(Path, "write_text", failing)
    with pytest.raises(OSError, match="simulated"):
        generate(design, previous)
    monkeypatch.undo()
    assert failing.calls["n"] == 4  # three files written, the fourth failed
    assert snapshot(previous) == before
    assert leftovers(tmp_path, "out") == []


def test_failure_while_swapping_keeps_the_previous_folder(design, tmp_path, monkeypatch):
    """The swap is two renames (old folder away, new folder in); a failure of the second
    must put the old folder back."""
    previous = previous_output(tmp_path)
    before = snapshot(previous)
    original = Path.rename

    def rename(self, target):
        if self.name.startswith(".out.new-"):
            raise OSError(5, "Input/output error (simulated)")
        return original(self, target)

    monkeypatch.setattr(Path, "rename", rename)
    with pytest.raises(OSError, match="simulated"):
        generate(design, previous)
    monkeypatch.undo()
    assert snapshot(previous) == before
    assert leftovers(tmp_path, "out") == []


def test_interrupt_while_writing_cleans_up(design, tmp_path, monkeypatch):
    original = Path.write_text

    def interrupted(self, *args, **kwargs):
        if self.parent.name.startswith(".out.new-"):
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", interrupted)
    with pytest.raises(KeyboardInterrupt):
        generate(design, tmp_path / "out")
    monkeypatch.undo()
    assert not (tmp_path / "out").exists() and leftovers(tmp_path, "out") == []


# --- (d) stamps and manifest ---------------------------------------------------------

def test_every_c_file_is_stamped(design, rendered):
    sources = [name for name in rendered if name.endswith((".c", ".h"))]
    assert len(sources) == 6
    for name in sources:
        head = "\n".join(rendered[name].splitlines()[:3])
        assert "DO NOT EDIT" in head, name
        assert f"design sha256 {design.digest}" in head, name


def test_manifest(design, rendered):
    manifest = json.loads(rendered["manifest.json"])
    assert manifest["design_digest"] == design.digest
    assert manifest["discretisation"] == design.loop.discretisation
    assert manifest["rate_hz"] == design.loop.rate_hz
    radius = manifest["spectral_radius"]
    assert set(radius) == {"euler", "exact"}
    for scheme in ("euler", "exact"):
        assert radius[scheme] == pytest.approx(discretise(design, scheme).spectral_radius,
                                               abs=1e-9)
        assert 0 < radius[scheme] < 1
    expected = {name for name in rendered if name != "manifest.json"}
    assert set(manifest["files"]) == expected
    for name, digest in manifest["files"].items():
        assert hashlib.sha256(rendered[name].encode()).hexdigest() == digest, name
    assert set(manifest["instructions"]) == {"init", "control_law", "step", "coast", "reference"}


# --- (e) the SymPy → CasADi law against CasADi's own derivation --------------------

def test_translated_law_equals_direct_casadi_derivation(design):
    n = 4000
    y, xhat, r = kernel_columns(random_points(np.random.default_rng(7), n))
    translated = np.array(build_kernels(design).control_law.map(n)(y, xhat, r))
    direct = np.array(direct_control_law(design).map(n)(y, xhat, r))
    error = np.abs(translated - direct) / np.maximum(np.abs(direct), 1.0)
    assert error.max() <= 1e-12, error.max(axis=1)
    assert np.ptp(direct, axis=1).min() > 0.1  # the points exercise the law


def test_generate_refuses_to_replace_what_it_did_not_write(tmp_path):
    from hovercraft_codegen.cli import main

    precious = tmp_path / "project"
    precious.mkdir()
    (precious / "notes.txt").write_text("keep me")
    assert main(["generate", "--out", str(precious)]) == 2
    assert (precious / "notes.txt").read_text() == "keep me"
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    assert main(["generate", "--out", str(a_file)]) == 2
    assert a_file.read_text() == "x"


# --- (e) compact law and the step's finiteness argument -----------------------------


def test_compact_law_is_the_law_with_fewer_operations(design):
    x, values = symbols(), symbol_values(design)
    for expr in (control_law().T, control_law().tau):
        expanded = sp.expand(expr.subs(values))
        compact = _compact(expanded)
        assert sp.expand(compact - expanded) == 0
        assert sp.count_ops(compact) < 0.8 * sp.count_ops(sp.collect(expanded, [x.c, x.s, x.w]))


def test_every_step_input_reaches_a_checked_output(design, rendered):
    """The paper's step carries each input to u or x̂⁺ through NaN- and ∞-carrying
    operations, so the C step needs no separate test of its inputs."""
    step = build_kernels(design).step
    assert uncarried_inputs(step, ("u", "xhat_next")) == []
    source = rendered["hovercraft.c"]
    step_start = source.index("hovercraft_status hovercraft_step(")
    before_kernel = source[step_start:source.index("hovercraft_kernel_step(arg", step_start)]
    assert "isfinite" not in before_kernel
    # the clamped command alone carries nothing: comparisons can drop a NaN
    assert len(uncarried_inputs(step, ("u_applied",))) == 21


def test_inputs_that_may_be_dropped_get_an_explicit_test():
    y, xhat, r = ca.SX.sym("y", 4), ca.SX.sym("xhat", 9), ca.SX.sym("r", 8)
    u = ca.vertcat(ca.sin(y[2]) * ca.sum1(y) + ca.sum1(xhat[:4]) / r[7],
                   ca.if_else(r[6] > 0, 1, 0) + ca.sum1(r[:6]))
    nxt = ca.vertcat(xhat[4:] * ca.floor(y[0]), xhat[:4] - u[0])
    step = ca.Function("step", [y, xhat, r], [u, u, nxt], ["y", "xhat", "r"],
                       ["u", "u_applied", "xhat_next"])
    uncarried = uncarried_inputs(step, ("u", "xhat_next"))
    assert uncarried == [("r", 6), ("r", 7)]
    assert unchecked_lvalues(uncarried) == [("ref", "pd3[0]"), ("ref", "pd3[1]")]
