"""`hovercraft-codegen init`: a complete, commented design file that verify reads and passes."""

from __future__ import annotations

import tomllib

import pytest

from hovercraft_codegen.cli import main
from hovercraft_codegen.design import REFERENCES, SECTIONS, keys, load_design

KINDS = ("ellipse", "point", "lissajous", "expression", "waypoints")


@pytest.mark.parametrize("kind", KINDS)
def test_init_writes_a_design_that_verify_passes(tmp_path, capsys, kind):
    path = tmp_path / f"{kind}.toml"
    assert main(["init", str(path), "--reference", kind]) == 0
    assert f"reference of kind {kind}" in capsys.readouterr().out
    assert load_design(path).reference.kind == kind
    assert main(["verify", str(path), "--flights", "nominal"]) == 0, capsys.readouterr().out


@pytest.mark.parametrize("kind", KINDS)
def test_every_key_is_written_out_with_a_comment(tmp_path, kind):
    """Every section, every key of the kind and every scenario key (the experiment's), each
    on a line with its comment (a unit or a meaning) or under a commented section."""
    path = tmp_path / "d.toml"
    assert main(["init", str(path), "--reference", kind]) == 0
    data = tomllib.loads(path.read_text())
    for section, cls in SECTIONS.items():
        if section == "scenario":
            assert set(data["scenario"]["experiment"]) == set(keys(cls))
            continue
        expected = set(keys(REFERENCES[kind] if section == "reference" else cls))
        if section == "reference" and kind == "waypoints":  # times or speed: times in a comment
            expected -= {"times"}
            assert "(or times = [...], s, at each point)" in path.read_text()
        assert set(data[section]) == expected, section
    lines = [line for line in path.read_text().splitlines() if "=" in line and not line.startswith("#")]
    bare = [line for line in lines if "#" not in line]
    assert len(bare) <= 3, bare  # only keys whose name says it all (e.g. zeta_omega beside zeta_v)


def test_init_refuses_to_overwrite_without_force(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    path.write_text("# my notes\n")
    assert main(["init", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists" in err and "--force" in err
    assert path.read_text() == "# my notes\n"
    assert main(["init", str(path), "--force"]) == 0
    assert load_design(path).reference.kind == "ellipse"


def test_the_starters_tuning_section_is_the_defaults(tmp_path):
    """[tuning] is written out as the defaults of `Tuning` (the search a user gets without
    the section): a default changed in the design module and not in the starter fails here."""
    import dataclasses

    from hovercraft_codegen.design import Tuning

    path = tmp_path / "d.toml"
    assert main(["init", str(path)]) == 0
    written = tomllib.loads(path.read_text())["tuning"]
    defaults = {f.name: f.default for f in dataclasses.fields(Tuning)}
    assert {k: tuple(v) if isinstance(v, list) else v for k, v in written.items()} == defaults
