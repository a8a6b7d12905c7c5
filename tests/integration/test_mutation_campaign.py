"""The mutation campaign's plugin (tests/mutants.py): a mutant's cache holds only what its
mutated module cannot have changed, so no mutant is served the clean code's results."""

from __future__ import annotations

import pickle

from tests import mutants

PKG = "hovercraft_codegen"


def test_the_mutated_module_is_read_from_mutmuts_names():
    assert mutants.mutated_module(f"{PKG}.verification.steady.x__exponents__mutmut_12") == \
        f"{PKG}.verification.steady"
    assert mutants.mutated_module(f"{PKG}.verification.sampled.xǁ_Searchesǁstable__mutmut_3") == \
        f"{PKG}.verification.sampled"
    for run in ("", "stats", "fail", "mutant_generation"):
        assert mutants.mutated_module(run) is None


def test_a_module_reaches_what_it_imports_and_not_what_imports_it():
    assert mutants.reaches(f"{PKG}.verification.analysed_loops", f"{PKG}.symbolic.derived")
    assert mutants.reaches(f"{PKG}.verification.claims", f"{PKG}.analysis.ultimate")
    assert not mutants.reaches(f"{PKG}.verification.claims", f"{PKG}.verification.steady")
    assert not mutants.reaches(f"{PKG}.symbolic.backstepping", f"{PKG}.verification.sampled")


def _entry(folder, name: str, function: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_bytes(pickle.dumps((1, "0" * 24, f"{function}()", 3.0)))


def test_a_mutants_cache_is_seeded_only_with_what_its_module_cannot_change(tmp_path):
    clean = tmp_path / "clean"
    derivations = clean / "derivations" / ("0" * 24)
    _entry(derivations, "below.pickle", f"{PKG}.symbolic.backstepping.lyapunov_analysis")
    _entry(derivations, "above.pickle", f"{PKG}.verification.claims.claim_values")
    for area in ("loops", "designs", "extensions"):
        (clean / area).mkdir()
    (tmp_path / "analysis").mkdir()
    mutants.seed(clean, tmp_path / "analysis", f"{PKG}.analysis.ultimate")
    (tmp_path / "model").mkdir()
    mutants.seed(clean, tmp_path / "model", f"{PKG}.symbolic.model")
    below, above = f"derivations/{'0' * 24}/below.pickle", f"derivations/{'0' * 24}/above.pickle"
    # the Lyapunov ultimate bound: claims imports it; the symbolic stage and the builds do not
    assert _seeded(tmp_path / "analysis") >= {below, "loops", "designs", "extensions"}
    assert above not in _seeded(tmp_path / "analysis")
    # the symbolic model: everything derived or generated from it is computed anew
    assert _seeded(tmp_path / "model") & {below, above, "loops", "designs"} == set()
    assert "extensions" in _seeded(tmp_path / "model")  # content-keyed C builds


def _seeded(own) -> set[str]:
    return {p.relative_to(own).as_posix() for p in own.rglob("*")}
