"""Outputs are written all or nothing: a failure leaves the previous output as it was,
and files a command did not write are not deleted unless forced."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hovercraft_codegen.cli import main
from hovercraft_codegen.outputs import RECORD, output_files, output_folder
from tests.running import leftovers, one_line, run, snapshot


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
