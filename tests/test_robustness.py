"""Nothing breaks, nothing is half-written: the exit-code contract, the range of every input,
atomic outputs, strict JSON, gathered warnings, shapes at the Python boundary.

Each case of `BREAKAGES` is one way main used to crash (a traceback, exit 1 for a crash, or
a silent acceptance); each now ends with one line and the code of the contract.
"""

from __future__ import annotations

import json
import re
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

from hovercraft_codegen import cli
from hovercraft_codegen.cli import main
from hovercraft_codegen.design import DesignError, dump_design
from hovercraft_codegen.errors import BuildError, OutputError, VerdictError
from hovercraft_codegen.outputs import RECORD, output_files, output_folder, strict_json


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


# --- (1) the exit-code contract ----------------------------------------------------------

def test_an_unexpected_exception_exits_3_with_one_line(capsys, monkeypatch):
    def crash(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setitem(cli.COMMANDS, "verify", crash)
    code, out, err = run(capsys, "verify")
    line = one_line(err)
    assert code == 3 and "internal error" in line and "ZeroDivisionError" in line
    assert "report" in line and "--debug" in line


def test_debug_shows_the_traceback(capsys, monkeypatch):
    def crash(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setitem(cli.COMMANDS, "verify", crash)
    for argv in (["--debug", "verify"], ["verify", "--debug"]):
        code, _, err = run(capsys, *argv)
        assert code == 3 and "Traceback" in err and "ZeroDivisionError" in err


@pytest.mark.parametrize("error, code", [
    (DesignError("k1 = 0: must be positive"), 2),
    (BuildError("gcc failed: hovercraft.c:1: error: x\nmore diagnostics"), 2),
    (OutputError("/x: is a file", path=Path("/x")), 2),
    (VerdictError("no candidate is eligible"), 1),
    (KeyboardInterrupt(), 130),
])
def test_each_kind_of_error_has_its_code(capsys, monkeypatch, error, code):
    def fail(args):
        raise error

    monkeypatch.setitem(cli.COMMANDS, "verify", fail)
    got, _, err = run(capsys, "verify")
    assert got == code
    one_line(err)


def test_the_cli_adds_the_flag_to_a_library_message(capsys):
    code, _, err = run(capsys, "verify", "--eps", "-1")
    assert code == 2 and one_line(err) == ("hovercraft-codegen: --eps -1.0: must be a finite "
                                           "number in [1e-09, 1e+09]")


# --- (2) ranges: each breakage of main, now exit 2 with one line naming the value -------------

BREAKAGES = {
    # id: (command and arguments, (a line of the design file, its replacement), expected)
    "verify k1 = 1e308 (LinAlgError)":
        (["verify"], ("k1 = 2.0", "k1 = 1e308"), r"\[controller\] k1 = 1e\+308"),
    "verify sigma_v = 1e308 (OverflowError)":
        (["verify"], ("sigma_v = 30.0", "sigma_v = 1e308"), r"\[observer\] sigma_v = 1e\+308"),
    "verify zeta_omega = 5e-324 (LinAlgError)":
        (["verify"], ("zeta_omega = 0.002", "zeta_omega = 5e-324"),
         r"\[observer\] zeta_omega = 5e-324"),
    "verify k1 = 10**400 (int too large)":
        (["verify"], ("k1 = 2.0", "k1 = 1" + "0" * 400), r"\[controller\] k1 = 1000"),
    "simulate dy = 12345678901234567890 (singular matrix)":
        (["simulate", "--duration", "1"], ("dy = 1.2", "dy = 12345678901234567890"),
         r"\[reference\] dy"),
    "generate rate_hz = 1e9 (System not reachable)":
        (["generate"], ("rate_hz = 45.0", "rate_hz = 1e9"),
         r"\[loop\] rate_hz = 1000000000.0: must be .*\[0.1, 2000\] Hz"),
    "generate rate_hz = 1e6 (advice: raise the rate)":
        (["generate"], ("rate_hz = 45.0", "rate_hz = 1e6"), r"\[loop\] rate_hz = 1000000.0"),
    "simulate substeps = 2000 (minutes, no feedback)":
        (["simulate"], ("substeps = 8", "substeps = 2000"),
         r"\[simulation\] substeps = 2000: must be a whole number in \[1, 64\]"),
    "simulate delay = 100000 (accepted)":
        (["simulate"], ("delay = 1", "delay = 100000"), r"\[scenario.experiment\] delay = 100000"),
    "simulate a scenario name that is a path":
        (["simulate"], ("[scenario.offset]", '[scenario."../../x"]'), r"scenario name '\.\./\.\./x'"),
    "a huge string is cut in the message":
        (["verify"], ('kind = "ellipse"', 'kind = "' + "x" * 100000 + '"'),
         r"kind = 'xxx+…: must be one of"),
    "simulate --seed -1 (ValueError)":
        (["simulate", "--seed", "-1"], None, r"--seed -1: must be a whole number"),
    "tune --seed -1 (ValueError)":
        (["tune", "--seed", "-1", "--workers", "0"], None, r"--seed -1: must be"),
    "tune --workers -1 (ZeroDivisionError)":
        (["tune", "--workers", "-1"], None, r"--workers -1: must be"),
    "tune --budget 10**9":
        (["tune", "--budget", "1000000000", "--workers", "0"], None,
         r"--budget 1000000000: must be a whole number in \[4, 10000\]"),
    "simulate --duration 0.001 (IndexError)":
        (["simulate", "--duration", "0.001"], None, r"--duration 0.001: is 0 control period\(s\) at 45 Hz"),
    "compare --duration 0.001 (AttributeError)":
        (["compare", "--duration", "0.001"], None, r"--duration 0.001: is 0 control period"),
    "compare --duration 1e9 (hours of DOP853)":
        (["compare", "--duration", "1e9"], None,
         r"--duration 1000000000.0: must be a finite number in \(0, 3600\] s"),
    "simulate --runs 10**5 --duration 1e5 (memory)":
        (["simulate", "--runs", "100000", "--duration", "100000"], None, r"GiB of time series \(limit"),
    "simulate --runs 0":
        (["simulate", "--runs", "0"], None, r"argument --runs: must be a whole number ≥ 1, found 0"),
    "simulate --runs 10**6":
        (["simulate", "--runs", "1000000"], None, r"--runs 1000000: must be a whole number in \[1, 100000\]"),
    "simulate --duration nan":
        (["simulate", "--duration", "nan"], None, r"argument --duration: must be a finite number > 0"),
    "simulate --scenario unknown":
        (["simulate", "--scenario", "windy"], None, r"--scenario 'windy': no such scenario"),
    "tune --fix unknown":
        (["tune", "--fix", "k9", "--workers", "0"], None, r"--fix 'k9': not a searched gain"),
}


@pytest.mark.parametrize("case", BREAKAGES.values(), ids=BREAKAGES.keys())
def test_breakages_of_main_exit_2_with_one_line(design_path, tmp_path, capsys, monkeypatch, case):
    argv, edit, expected = case
    monkeypatch.chdir(tmp_path)  # every default output lands here, and none should appear
    design = design_with(design_path, tmp_path, *edit) if edit else str(design_path)
    out = tmp_path / ("out.toml" if argv[0] in ("tune", "compare") else "out")
    code, stdout, err = run(capsys, argv[0], design, *argv[1:],
                            *(["--out", out] if argv[0] != "verify" else []))
    assert code == 2, err
    assert re.search(expected, one_line(err)), err
    assert len(one_line(err)) < 400
    assert not out.exists() and leftovers(tmp_path) == []


def test_make_verify_fails_for_unusable_input(root, design_path, tmp_path):
    """`make verify` accepts exit 1 (a finding) only: a crash or exit 2 fails make."""
    bad = design_with(design_path, tmp_path, "k1 = 2.0", "k1 = 1e308")
    result = subprocess.run(["make", "-s", "-o", ".venv/.installed-stamp", "verify", f"DESIGN={bad}"],
                            cwd=root, capture_output=True, text=True, timeout=300)
    assert result.returncode != 0
    assert "Traceback" not in result.stderr and "[controller] k1 = 1e+308" in result.stderr


def test_design_replace_validates_as_the_loader_does(design):
    for sections, message in [({"observer": {"sigma_v": -5.0}}, r"\[observer\] sigma_v = -5.0"),
                              ({"observer": {"zeta_v": 12.0}}, r"\[observer\] zeta_v = 12.0"),
                              ({"loop": {"discretisation": "rk4"}}, r'one of "euler", "exact"'),
                              ({"vehicle": {"weight": 1.0}}, r"\[vehicle\].*weight"),
                              ({"gains": {}}, r"no section 'gains'")]:
        with pytest.raises(DesignError, match=message):
            design.replace(**sections)
    assert design.replace(observer={"sigma_v": 40.0}).observer.sigma_v == 40.0


# --- (3) atomic outputs ------------------------------------------------------------------

def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


@pytest.mark.parametrize("command", ["generate", "simulate", "compare", "tune"])
@pytest.mark.parametrize("where", ["below a file", "in /proc"])
def test_an_unwritable_out_exits_2_before_any_work(design_path, tmp_path, capsys, monkeypatch, command,
                                                   where):
    monkeypatch.chdir(tmp_path)
    for name in ("render", "simulate", "sampling_table", "search"):  # none of them may run
        module = {"render": "hovercraft_codegen.emit.codegen",
                  "simulate": "hovercraft_codegen.simulation.sim",
                  "sampling_table": "hovercraft_codegen.simulation.compare",
                  "search": "hovercraft_codegen.tuning.refine"}[name]
        monkeypatch.setattr(f"{module}.{name}", lambda *a, **k: pytest.fail("ran before --out was checked"))
    (tmp_path / "a_file").write_text("x")
    out = tmp_path / "a_file" / "out" if where == "below a file" else Path("/proc/hovercraft/out")
    extra = ["--workers", "0"] if command == "tune" else []
    code, _, err = run(capsys, command, design_path, "--out", out, *extra)
    assert code == 2 and "--out" in one_line(err) and "cannot" in one_line(err)
    assert (tmp_path / "a_file").read_text() == "x"


@pytest.mark.parametrize("command, target", [("simulate", "a file"), ("compare", "a folder"),
                                             ("tune", "a folder"), ("generate", "a file")])
def test_an_out_of_the_wrong_kind_exits_2_before_any_work(design_path, tmp_path, capsys, monkeypatch,
                                                          command, target):
    monkeypatch.setattr("hovercraft_codegen.tuning.refine.search",
                        lambda *a, **k: pytest.fail("the search ran before --out was checked"))
    out = tmp_path / "out"
    if target == "a file":
        out.write_text("mine")
    else:
        out.mkdir()
    extra = ["--workers", "0"] if command == "tune" else []
    code, _, err = run(capsys, command, design_path, "--out", out, *extra)
    assert code == 2 and re.search(r"is a (file|folder)", one_line(err))
    assert (out.read_text() == "mine") if target == "a file" else list(out.iterdir()) == []
    assert leftovers(tmp_path) == []


def test_a_failed_simulate_leaves_the_previous_output_byte_identical(tmp_path, capsys, monkeypatch):
    out = tmp_path / "sim"
    assert main(["simulate", "--duration", "2", "--out", str(out)]) in (0, 1)  # a verdict
    before = snapshot(out)

    def broken(*args, **kwargs):
        raise RuntimeError("figure backend failed")

    monkeypatch.setattr("hovercraft_codegen.reports.simulation.flight_figures", broken)
    code, _, err = run(capsys, "simulate", "--duration", "3", "--out", out)
    assert code == 3 and "internal error" in one_line(err, progress=True)
    assert snapshot(out) == before and leftovers(tmp_path) == []


def test_a_rerun_replaces_the_whole_folder(tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--duration", "2", "--runs", "3", "--out", str(out)]) in (0, 1)
    assert (out / "mc_histogram.png").exists()
    assert main(["simulate", "--duration", "2", "--out", str(out)]) in (0, 1)  # a verdict
    names = set(snapshot(out))
    assert "mc_histogram.png" not in names and "fig4_path.png" in names  # no stale figure
    assert main(["simulate", "--duration", "2", "--runs", "3", "--out", str(out)]) in (0, 1)
    assert "fig4_path.png" not in set(snapshot(out))
    assert leftovers(tmp_path) == []


def test_simulate_refuses_to_delete_files_it_did_not_write(tmp_path, capsys):
    out = tmp_path / "results"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    code, _, err = run(capsys, "simulate", "--duration", "2", "--out", out)
    assert code == 2 and "thesis.tex" in one_line(err) and "--force" in one_line(err)
    assert (out / "thesis.tex").read_text() == "years of work"


def test_generate_refuses_to_delete_added_files_unless_forced(design, tmp_path, capsys):
    out = tmp_path / "gen"
    assert main(["generate", "--out", str(out)]) == 0
    (out / "my_notes.md").write_text("mine")
    (out / "extra.c").write_text("/* mine too */")
    before = snapshot(out)
    code, _, err = run(capsys, "generate", "--out", out)
    line = one_line(err)
    assert code == 2 and "extra.c, my_notes.md" in line and "--force" in line
    assert snapshot(out) == before
    assert main(["generate", "--out", str(out), "--force"]) == 0
    assert not (out / "my_notes.md").exists() and (out / "manifest.json").exists()


def test_tune_and_compare_write_all_or_nothing(tmp_path):
    targets = [tmp_path / "a.toml", tmp_path / "a_report.md"]
    targets[0].write_text("previous")
    with pytest.raises(RuntimeError), output_files(targets) as temporaries:
        temporaries[0].write_text("new")
        raise RuntimeError("the search failed")
    assert targets[0].read_text() == "previous" and not targets[1].exists()
    assert leftovers(tmp_path) == []
    with output_files(targets) as temporaries:
        for t in temporaries:
            t.write_text("new")
    assert [t.read_text() for t in targets] == ["new", "new"] and leftovers(tmp_path) == []


def test_an_output_folder_records_what_it_wrote(tmp_path):
    with output_folder(tmp_path / "out") as staging:
        (staging / "sub").mkdir()
        (staging / "sub" / "a.txt").write_text("a")
    assert (tmp_path / "out" / RECORD).read_text() == "sub/a.txt\n"
    with output_folder(tmp_path / "out") as staging:  # replaceable: all of it is ours
        (staging / "b.txt").write_text("b")
    assert set(snapshot(tmp_path / "out")) == {"b.txt", RECORD}


# --- (7) strict JSON and gathered warnings -------------------------------------------------

def strict_loads(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_strict_json_replaces_non_finite_numbers_and_flags_them():
    text = strict_json({"a": float("inf"), "b": [1.0, float("nan")], "c": {"d": np.float64("-inf")},
                        "e": 2.5})
    data = strict_loads(text)
    assert data == {"a": None, "b": [1.0, None], "c": {"d": None}, "e": 2.5,
                    "non_finite": ["a", "b[1]", "c.d"]}


def test_summary_json_is_strict_and_says_when_a_flight_is_not_finite(tmp_path, monkeypatch):
    from hovercraft_codegen.simulation import sim

    original = sim.summarise

    def with_an_infinite_peak(*args, **kwargs):
        commands = args[4]
        commands[0, 0, 0] = np.inf  # as an unlimited command once gave
        return original(*args, **kwargs)

    monkeypatch.setattr(sim, "summarise", with_an_infinite_peak)
    assert main(["simulate", "--duration", "2", "--out", str(tmp_path / "sim")]) == 1
    summary = strict_loads((tmp_path / "sim" / "summary.json").read_text())
    assert summary["finite"] is False and summary["peak_thrust"] is None
    assert summary["non_finite"] == ["peak_thrust"]


def test_verify_json_is_strict(capsys):
    code, out, _ = run(capsys, "verify", "--json")
    data = strict_loads(out)
    assert code == 1 and data["warnings"] == [] and "non_finite" in data


def test_numpy_warnings_are_findings_not_leaks(capsys, monkeypatch, recwarn):
    from hovercraft_codegen.verification import report

    original = report.certify

    def noisy(*args, **kwargs):
        np.float64(1e308) * 10  # an overflow inside the computation
        return original(*args, **kwargs)

    monkeypatch.setattr(report, "certify", noisy)
    code, out, err = run(capsys, "verify", "--json")
    data = strict_loads(out)
    assert code == 1 and any("overflow" in w for w in data["warnings"])
    numerics = next(c for c in data["checks"] if c["name"] == "numerics")
    assert numerics["passed"] is False
    assert "RuntimeWarning" not in err and len(recwarn) == 0


def test_warnings_outside_a_report_are_one_line_each(capsys, monkeypatch):
    def warns(args):
        for _ in range(3):
            warnings.warn("something odd", RuntimeWarning, stacklevel=1)
        return 0

    monkeypatch.setitem(cli.COMMANDS, "verify", warns)
    code, _, err = run(capsys, "verify")
    assert code == 0 and err == "hovercraft-codegen: warning: RuntimeWarning: something odd (3 times)\n"


# --- (5) shapes at the Python boundary -------------------------------------------------------

@pytest.fixture(scope="module")
def ctrl():
    from hovercraft_codegen import load_generated

    return load_generated()


def test_a_transposed_batch_is_refused_naming_the_argument(ctrl):
    n = 5
    state = ctrl.init(np.zeros((n, 2)), np.zeros(n), np.zeros(n))
    ref = ctrl.reference(np.zeros(n))
    with pytest.raises(ValueError, match=r"^p: expected shape \(2,\) or \(5, 2\), found \(2, 5\)$"):
        ctrl.step(state, np.zeros((2, n)), np.zeros(n), np.zeros(n), *ref[:4])
    with pytest.raises(ValueError, match=r"^pd1: expected shape \(2,\) or \(5, 2\), found \(2, 5\)$"):
        ctrl.step(state, np.zeros((n, 2)), np.zeros(n), np.zeros(n), ref.pd, ref.pd1.T, ref.pd2, ref.pd3)
    with pytest.raises(ValueError, match=r"^v_hat: expected shape \(2,\) or \(5, 2\), found \(2, 5\)$"):
        ctrl.control_law(np.zeros((n, 2)), np.zeros(n), 0.0, np.zeros((2, n)), [0, 0], 0.0, *ref[:4])
    with pytest.raises(ValueError, match=r"^p: expected shape \(2,\) or \(5, 2\), found \(2, 5\)$"):
        ctrl.init(np.zeros((2, n)), np.zeros(n), np.zeros(n))
    with pytest.raises(ValueError, match=r"^psi: expected a number or shape \(N,\), found \(5, 1\)$"):
        ctrl.init(np.zeros((n, 2)), np.zeros((n, 1)), np.zeros(n))


def test_complex_and_text_arguments_are_type_errors(ctrl):
    with pytest.raises(TypeError, match="^p: expected real numbers, found complex"):
        ctrl.init(np.array([1j, 0]), 0.0, 0.0)
    with pytest.raises(TypeError, match="^omega: expected real numbers"):
        ctrl.init([0.0, 0.0], 0.0, "fast")
    with pytest.raises(ValueError, match=r"^pd3: expected shape \(2,\), found \(1, 2\)$"):
        ctrl.control_law([0, 0], 0.0, 0.0, [0, 0], [0, 0], 0.0, [0, 0], [0, 0], [0, 0], [[0, 0]])


# --- (6) a wheel that works ----------------------------------------------------------------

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


def test_a_compiler_failure_names_the_first_error_on_its_first_line(tmp_path):
    out = tmp_path / "gen"
    assert main(["generate", "--out", str(out)]) == 0
    source = out / "hovercraft.c"
    source.write_text(source.read_text() + "\nthis is not C;\n")
    from hovercraft_codegen.runtime.wrapper import load_generated

    with pytest.raises(BuildError) as info:
        load_generated(out, build_root=tmp_path / "build")
    first = str(info.value).splitlines()[0]
    assert first.startswith("gcc failed (exit 1): ") and "error" in first


def test_an_exact_observer_lost_to_rounding_is_not_told_to_raise_the_rate(design, tmp_path, capsys):
    """At 1 MHz main advised "raise the rate"; inside the ranges, the exact observer's slow
    poles can still round to the unit circle, and the advice is the opposite."""
    slow = design.replace(observer={"sigma_v": 0.01, "zeta_v": 1e-4}, loop={"rate_hz": 2000.0})
    path = tmp_path / "slow.toml"
    path.write_text(dump_design(slow))
    code, _, err = run(capsys, "generate", path, "--out", tmp_path / "gen")
    line = one_line(err)
    assert code == 2 and "exact observer is unstable" in line and "lower the rate" in line
    assert "raise the rate" not in line and not (tmp_path / "gen").exists()


def test_an_exact_observer_near_the_end_of_theorem_2_is_told_to_move_zeta(design, tmp_path,
                                                                        capsys):
    """Found by the fuzz test: ζ_v just below 9 puts a pole on the imaginary axis."""
    marginal = design.replace(observer={"zeta_v": 8.999999999999998})
    path = tmp_path / "marginal.toml"
    path.write_text(dump_design(marginal))
    code, _, err = run(capsys, "generate", path, "--out", tmp_path / "gen")
    line = one_line(err)
    assert code == 2 and "move ζ away from 0 and 9" in line and "raise ζ" not in line
