"""Shapes and types at the Python boundary of the generated controller, and the
compiler's first error on the first line."""

from __future__ import annotations

import numpy as np
import pytest

from hovercraft_codegen.cli import main
from hovercraft_codegen.errors import BuildError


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
    with pytest.raises(ValueError, match=r"^psi: expected a number or shape \(N,\), found \(5, 1\)$"):
        ctrl.control_law(np.zeros((n, 2)), np.zeros((n, 1)), 0.0, np.zeros((n, 2)), [0, 0], 0.0, *ref[:4])


def test_complex_and_text_arguments_are_type_errors(ctrl):
    with pytest.raises(TypeError, match="^p: expected real numbers, found complex"):
        ctrl.init(np.array([1j, 0]), 0.0, 0.0)
    with pytest.raises(TypeError, match="^omega: expected real numbers"):
        ctrl.init([0.0, 0.0], 0.0, "fast")
    with pytest.raises(ValueError, match=r"^pd3: expected shape \(2,\), found \(1, 2\)$"):
        ctrl.control_law([0, 0], 0.0, 0.0, [0, 0], [0, 0], 0.0, [0, 0], [0, 0], [0, 0], [[0, 0]])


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
