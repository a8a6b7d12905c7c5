"""The derivation cache: entries persisted per version of the code, written atomically,
rebuilt (never a crash) when missing, damaged or stale; every real entry survives pickling
exactly; the numeric stand-ins for python-control agree with it."""

import dataclasses
import pickle
import subprocess
import sys

import control
import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from hovercraft_codegen.analysis.conditions import theta_coefficient_expressions
from hovercraft_codegen.analysis.discretise import ackermann, discretise
from hovercraft_codegen.analysis.lyapunov import lyapunov_numeric
from hovercraft_codegen.symbolic import derived as cache
from hovercraft_codegen.symbolic.backstepping import control_law, lyapunov_analysis
from hovercraft_codegen.symbolic.certificate import cross_terms, derived_thetas
from hovercraft_codegen.symbolic.observer import error_dynamics, lyapunov_closed_form, scalar_matrix
from hovercraft_codegen.symbolic.observer_form import observer_form
from hovercraft_codegen.symbolic.paper import matrix_C

X = sp.Symbol("x", positive=True)
calls: list[int] = []


@cache.derived
def power_sum(n: int) -> sp.Expr:
    """A derivation that counts how often it really runs."""
    calls.append(n)
    return sp.Add(*(X**k / (k + 1) for k in range(n)), evaluate=False) * (X + 1)


def entry(n: int) -> str:
    return f"{__name__}.power_sum({n!r})"


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """An empty cache folder and no value held in memory."""
    monkeypatch.setenv("HOVERCRAFT_CODEGEN_CACHE", str(tmp_path))
    power_sum.cache_clear()
    calls.clear()
    yield tmp_path
    power_sum.cache_clear()


def stored_path(n: int):
    return cache._entry_path(entry(n))


def test_an_entry_is_derived_once_then_read(fresh):
    first = power_sum(4)
    assert calls == [4] and stored_path(4).is_file()
    assert stored_path(4).is_relative_to(fresh / "derivations" / cache.code_key())
    power_sum.cache_clear()  # as a new process would start
    again = power_sum(4)
    assert calls == [4] and again == first and sp.srepr(again) == sp.srepr(first)
    assert power_sum(5) != first and calls == [4, 5]  # arguments are part of the entry


def test_the_versions_a_derivation_depends_on_join_its_entry(fresh):
    """derived(versions_of=...) names the modules' versions in the entry, so that a new numpy
    derives again instead of reading a result it might compute otherwise."""
    def halve(n: int) -> float:
        return n / 2

    versioned = cache.derived(versions_of=("numpy", "sympy"))(halve)
    assert versioned(3) == 1.5
    name = f"{__name__}.{halve.__qualname__}(3) numpy={np.__version__} sympy={sp.__version__}"
    assert cache._entry_path(name).is_file()
    assert not cache._entry_path(f"{__name__}.{halve.__qualname__}(3)").exists()


def test_the_written_entry_names_its_key_and_leaves_no_temporary_file(fresh):
    power_sum(3)
    stored = pickle.loads(stored_path(3).read_bytes())
    assert stored[:3] == (cache.FORMAT, cache.code_key(), entry(3))
    assert [p.name for p in stored_path(3).parent.iterdir()] == [stored_path(3).name]


@pytest.mark.parametrize("damage", [
    lambda data: data[: len(data) // 2],          # truncated (a writer killed mid-way)
    lambda data: b"not a pickle at all",          # garbage
    lambda data: b"",                             # empty
    lambda data: pickle.dumps((cache.FORMAT, "another version", entry(3), 42)),  # stale key
    lambda data: pickle.dumps((cache.FORMAT, cache.code_key(), "some other entry", 42)),
    lambda data: pickle.dumps(["no", "header"]),
], ids=["truncated", "garbage", "empty", "stale", "other-entry", "no-header"])
def test_a_damaged_or_stale_entry_is_rebuilt(fresh, damage):
    expected = power_sum(3)
    path = stored_path(3)
    path.write_bytes(damage(path.read_bytes()))
    power_sum.cache_clear()
    assert power_sum(3) == expected and calls == [3, 3]
    power_sum.cache_clear()  # and the rebuilt entry was written back whole
    assert power_sum(3) == expected and calls == [3, 3]


def test_an_unwritable_cache_costs_time_not_an_error(tmp_path, monkeypatch):
    blocker = tmp_path / "a file"
    blocker.write_text("")
    monkeypatch.setenv("HOVERCRAFT_CODEGEN_CACHE", str(blocker))
    power_sum.cache_clear()
    with pytest.warns(UserWarning, match="derivation cache not written"):
        value = power_sum(2)
    assert value == power_sum(2)
    power_sum.cache_clear()


def test_the_key_follows_the_code(monkeypatch, tmp_path):
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "a.py").write_text("x = 1\n")
    monkeypatch.setattr(cache, "PACKAGE", package)
    key = cache.code_key.__wrapped__()
    (package / "a.py").write_text("x = 2\n")
    assert cache.code_key.__wrapped__() != key
    monkeypatch.setattr(cache.sp, "__version__", "0.0")
    (package / "a.py").write_text("x = 1\n")
    assert cache.code_key.__wrapped__() != key


def test_another_process_reads_what_one_wrote(fresh):
    code = ("from hovercraft_codegen.symbolic.observer import lyapunov_closed_form; "
            "lyapunov_closed_form()")
    subprocess.run([sys.executable, "-c", code], check=True)
    name = "hovercraft_codegen.symbolic.observer.lyapunov_closed_form()"
    assert cache._load(name) == lyapunov_closed_form()


REAL_ENTRIES = [control_law, lyapunov_analysis, cross_terms, derived_thetas, observer_form,
                lyapunov_closed_form, theta_coefficient_expressions,
                lambda: error_dynamics("v", 1), lambda: error_dynamics("omega", 2),
                lambda: scalar_matrix("v", 2)]


def tree(value):
    """A value's exact structure: srepr of every SymPy part (argument order included)."""
    if dataclasses.is_dataclass(value):
        return tuple(tree(getattr(value, f.name)) for f in dataclasses.fields(value))
    if isinstance(value, (tuple, list)):
        return tuple(tree(v) for v in value)
    if isinstance(value, dict):
        return tuple((tree(k), tree(v)) for k, v in value.items())
    return sp.srepr(value) if isinstance(value, (sp.Basic, sp.MatrixBase)) else value


@pytest.mark.parametrize("derivation", REAL_ENTRIES)
def test_every_derivation_survives_the_cache_exactly(derivation):
    """The same tree, argument order included: the generated C depends on it."""
    value = derivation()
    loaded = pickle.loads(cache._dumps(value))
    assert loaded == value and tree(loaded) == tree(value)


def test_an_entry_that_does_not_round_trip_is_not_stored(fresh, monkeypatch):
    monkeypatch.setattr(cache, "_dumps", lambda value: pickle.dumps(value[:3] + (None,)))
    with pytest.warns(UserWarning, match="does not survive pickling"):
        power_sum(2)
    assert not stored_path(2).exists()


# --- the numeric solvers that stand in for python-control on verify's path --------------

@pytest.mark.parametrize("zeta", [0.002, 0.01, 1.0, 8.5])
@pytest.mark.parametrize("dim", [1, 2])
def test_lyapunov_solution_agrees_with_python_control_and_scipy(zeta, dim):
    C = np.array(matrix_C(zeta, dim), dtype=float)
    Q = lyapunov_numeric(C)
    assert np.allclose(C.T @ Q + Q @ C, -np.eye(C.shape[0]), atol=1e-9 * np.abs(Q).max())
    for reference in (control.lyap(C.T, np.eye(C.shape[0])),
                      scipy.linalg.solve_continuous_lyapunov(C.T, -np.eye(C.shape[0]))):
        assert np.abs(Q - reference).max() <= 1e-9 * np.abs(reference).max()


def test_ackermann_is_python_control_acker_to_the_bit(design):
    observer = discretise(design, "exact")
    rows = [0, 2, 4]
    block = observer.Phi[np.ix_(rows, rows)]
    poles = np.exp(np.array([-30.0, -25.0 + 3j, -25.0 - 3j]) * observer.period)
    b = np.array([1.0, 0.0, 0.0])
    assert np.array_equal(ackermann(block.T, b, poles),
                          np.asarray(control.acker(block.T, b[:, None], poles)).ravel())
    with pytest.raises(ValueError, match="not reachable"):
        ackermann(np.eye(3), b, poles)
