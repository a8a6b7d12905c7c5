"""The analysed loops in compiled C against the same CasADi Functions in CasADi's virtual
machine (the flight driver's delay register, Jacobian product and tangent frame written out
in numpy here), and the build cache of the extension: built once, rebuilt when damaged,
built in a temporary folder when the cache cannot be written."""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import pytest

from hovercraft_codegen.verification import analysed_loops
from hovercraft_codegen.verification.analysed_loops import CORE, LINK, MEASURED, fly, parameters
from hovercraft_codegen.verification.loops import loop_functions
from hovercraft_codegen.verification.sampled import (
    _nominal_start,
    _reference,
    continuous_step,
    sampled_observer,
)

TICKS = 6


def _vm_flight(functions: dict[str, ca.Function], loop: str, state: np.ndarray,
               reference: np.ndarray, params: np.ndarray, frame: np.ndarray,
               orthonormalise: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The driver's loop in numpy, each tick by the CasADi Functions: the delay register
    (oldest first), the frame by the full state's Jacobian, modified Gram-Schmidt."""
    delay = (len(state) - CORE) // len(MEASURED)
    n, outputs, logs = len(state), [], []
    for r in reference:
        core, shift = state[:CORE], state[CORE:].reshape(delay, len(MEASURED))
        now, d_now = (np.array(v) for v in functions["measure"](core))
        y = shift[0] if delay else now.ravel()
        core_next, out, d_core, d_y = (np.array(v) for v in
                                       functions[f"{loop}_jacobian"](core, y, r, params))
        J = np.zeros((n, n))
        J[:CORE, :CORE] = d_core + (0 if delay else d_y @ d_now)
        if delay:
            J[:CORE, CORE:CORE + len(MEASURED)] = d_y
            J[CORE:n - len(MEASURED), CORE + len(MEASURED):] = np.eye(n - CORE - len(MEASURED))
            J[n - len(MEASURED):, :CORE] = d_now
        frame = J @ frame
        if orthonormalise:
            q, rr = np.linalg.qr(frame)
            signs = np.sign(np.diag(rr))
            frame, logs = q * signs, [*logs, np.log(np.abs(np.diag(rr)))]
        state = np.concatenate([core_next.ravel(), *shift[1:], now.ravel()] if delay
                               else [core_next.ravel()])
        outputs.append(out.ravel())
    return state, np.array(outputs), frame, np.array(logs)


@pytest.fixture(scope="module")
def functions(design):
    return {f.name(): f for f in loop_functions(design.simulation.substeps)}


# The link's state per tick: measured, coasting twice, safe, measured, coasting.
LINKS = [LINK[k] for k in ("measured", "coasting", "coasting", "safe", "measured", "coasting")]


@pytest.mark.parametrize("delay", [0, 2])
@pytest.mark.parametrize("kind", ["product", "tangent"])
def test_the_compiled_sampled_loop_is_the_casadi_loop(design, functions, delay, kind):
    h = design.loop.period
    params = parameters(design, h, sampled_observer(design, design.loop.rate_hz), 1.3, 0.7)
    state = _nominal_start(design, delay).s + 0.01  # off the reference: every term at work
    reference = np.column_stack([_reference(design)(np.arange(TICKS) * h), LINKS])
    k = 4 if kind == "tangent" else len(state)
    frame = np.linalg.qr(np.random.default_rng(3).standard_normal((len(state), k)))[0]
    expected = _vm_flight(functions, "sampled", state, reference, params, frame,
                          kind == "tangent")
    got_state, got_out, got_frame, got_logs = fly(design.simulation.substeps, "sampled", state,
                                                  reference, params, kind, frame)
    np.testing.assert_allclose(got_state, expected[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got_out, expected[1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got_frame, expected[2], rtol=1e-10, atol=1e-12)
    if kind == "tangent":
        np.testing.assert_allclose(got_logs, expected[3], rtol=1e-10, atol=1e-12)
    ticks_only = fly(design.simulation.substeps, "sampled", state, reference, params)
    np.testing.assert_array_equal(ticks_only[0], got_state)
    assert ticks_only[2] is None and ticks_only[3] is None


def test_the_compiled_continuous_loop_is_the_casadi_loop(design, functions):
    h = continuous_step(design)
    params = parameters(design, h, None, 0.9, 1.1)
    state = _nominal_start(design, 0).s + 0.01
    t = np.arange(TICKS) * h
    r = _reference(design)
    reference = np.hstack([r(t), r(t + h / 2), r(t + h)])
    expected = _vm_flight(functions, "continuous", state, reference, params, np.eye(CORE), False)
    got = fly(design.simulation.substeps, "continuous", state, reference, params, "product",
              np.eye(CORE))
    for have, want in zip(got[:3], expected[:3]):
        np.testing.assert_allclose(have, want, rtol=1e-10, atol=1e-12)


def test_a_wrong_size_is_refused(design):
    with pytest.raises(ValueError, match="wrong size"):
        analysed_loops.compiled(design.simulation.substeps).fly(
            0, np.zeros(CORE), np.zeros(3), np.zeros(8), np.zeros(analysed_loops.PARAMETERS),
            np.zeros(3), np.empty(0), np.empty(0), 0)


def _fresh(monkeypatch, cache) -> None:
    monkeypatch.setenv("HOVERCRAFT_CODEGEN_CACHE", str(cache))
    analysed_loops.compiled.cache_clear()


def test_the_extension_is_built_once_in_the_background(design, tmp_path, monkeypatch):
    substeps = design.simulation.substeps
    try:
        _fresh(monkeypatch, tmp_path)
        library = analysed_loops._library(substeps)
        assert not library.exists()
        analysed_loops.prepare(substeps)  # the compiler started in the background
        assert substeps in analysed_loops._BUILDS
        analysed_loops.compiled(substeps)  # waits for it
        assert library.exists() and [p.name for p in library.parent.iterdir()] == [library.name]
        analysed_loops.prepare(substeps)
        assert substeps not in analysed_loops._BUILDS  # nothing to build
        built = library.stat().st_mtime_ns
        analysed_loops.compiled.cache_clear()
        analysed_loops.compiled(substeps)
        assert library.stat().st_mtime_ns == built  # loaded, not built again
    finally:
        analysed_loops.compiled.cache_clear()


def test_a_damaged_extension_is_built_again(design, tmp_path, monkeypatch):
    substeps = design.simulation.substeps
    try:
        _fresh(monkeypatch, tmp_path)
        library = analysed_loops._library(substeps)
        library.parent.mkdir(parents=True)
        library.write_bytes(b"not a shared library")
        module = analysed_loops.compiled(substeps)
        assert library.read_bytes()[:4] == b"\x7fELF" and hasattr(module, "fly")
    finally:
        analysed_loops.compiled.cache_clear()


def test_an_unwritable_cache_builds_in_a_temporary_folder(design, tmp_path, monkeypatch):
    blocked = tmp_path / "a_file"
    blocked.write_text("")
    try:
        _fresh(monkeypatch, blocked)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            module = analysed_loops.compiled(design.simulation.substeps)
        assert hasattr(module, "fly")
        assert any("loop cache not written" in str(w.message) for w in caught)
    finally:
        analysed_loops.compiled.cache_clear()


def test_the_sampled_loop_coasts_and_holds_like_the_generated_step(design, functions):
    """Coasting: the tick ignores the measurement (∂/∂y = 0); safe: the estimate held and
    the safe command {clip(0), 0} applied (the thrust output is the command)."""
    h = design.loop.period
    params = parameters(design, h, sampled_observer(design, design.loop.rate_hz))
    core = _nominal_start(design, 0).s + 0.01
    r = _reference(design)(np.zeros(1))[0]
    y = core[list(MEASURED)] + 0.05
    tick = functions["sampled_jacobian"]
    measured = [np.array(v) for v in tick(core, y, [*r, LINK["measured"]], params)]
    coasting = [np.array(v) for v in tick(core, y, [*r, LINK["coasting"]], params)]
    safe = [np.array(v) for v in tick(core, y, [*r, LINK["safe"]], params)]
    assert np.abs(measured[3]).max() > 0.1 and np.abs(coasting[3]).max() == 0.0
    assert np.array_equal(safe[0].ravel()[6:], core[6:]) and np.abs(safe[3]).max() == 0.0
    assert list(safe[1].ravel()[1:]) == [0.0, 0.0]  # T = clip(0) = 0 here, τ = 0
