"""The binding's entries (read in place, single or batch decided in C) against the wrapper's
Python methods they fall back to: the same results for every form of input."""

import numpy as np
import pytest

from hovercraft_codegen.runtime.wrapper import GeneratedController, Reference, load_generated

LAW = ("p", "psi", "omega", "v_hat", "fv_hat", "fomega_hat", "pd", "pd1", "pd2", "pd3")
PAIRS = {"p", "v_hat", "fv_hat", "pd", "pd1", "pd2", "pd3"}


@pytest.fixture(scope="module", params=["double", "single"])
def ctrl(request, generated_dir):
    return load_generated(generated_dir, precision=request.param)


def _python(ctrl, name):
    return getattr(GeneratedController, name).__get__(ctrl)


def _law_arguments(dtype, n=None, seed=0):
    rng = np.random.default_rng(seed)
    shape = lambda k: (k,) if n is None else (n, k)  # noqa: E731
    return {k: rng.uniform(-1, 1, shape(2) if k in PAIRS else shape(1)[:-1] or ()).astype(dtype)
            for k in LAW}


def _same(a, b) -> bool:
    if isinstance(a, tuple):
        return type(a) is type(b) and len(a) == len(b) and all(map(_same, a, b))
    return np.array_equal(np.asarray(a), np.asarray(b)) and np.asarray(a).dtype == np.asarray(b).dtype


def test_control_law_reads_every_form_alike(ctrl):
    arrays = _law_arguments(ctrl.dtype)
    forms = {
        "arrays": arrays,
        "tuples and floats": {k: tuple(map(float, v)) if v.ndim else float(v) for k, v in arrays.items()},
        "lists": {k: list(map(float, v)) if v.ndim else float(v) for k, v in arrays.items()},
        "ints (fallback)": {k: [1, 0] if k in PAIRS else 1 for k in LAW},
        "batch": _law_arguments(ctrl.dtype, n=5),
        "batch, a row broadcast": _law_arguments(ctrl.dtype, n=4) | {"pd": (0.5, -0.25)},
        "nested lists (fallback)": {k: v.tolist() for k, v in _law_arguments(ctrl.dtype, n=3).items()},
    }
    for name, kwargs in forms.items():
        fast = ctrl.control_law(**kwargs)
        assert _same(fast, _python(ctrl, "control_law")(**kwargs)), name
        assert _same(fast, ctrl.control_law(*kwargs.values())), name


def test_step_init_and_reference_match_the_python_methods(ctrl):
    for n in (None, 6):
        args = _law_arguments(ctrl.dtype, n=n, seed=3)
        y = [args[k] for k in ("p", "psi", "omega")]
        r = [args[k] for k in ("pd", "pd1", "pd2", "pd3")]
        fast_state, slow_state = ctrl.init(*y), _python(ctrl, "init")(*y)
        assert _same(fast_state, slow_state)
        assert _same(ctrl.step(fast_state, *y, *r), _python(ctrl, "step")(slow_state, *y, *r))
        assert _same(fast_state, slow_state)
    for t in (3.7, np.array(3.7), np.array(3.7, ctrl.dtype), np.linspace(0, 9, 7),
              np.linspace(0, 9, 7).astype(ctrl.dtype), 2):
        fast = ctrl.reference(t)
        assert isinstance(fast, Reference) and _same(fast, _python(ctrl, "reference")(t))


def test_what_the_entries_cannot_read_gets_the_python_errors(ctrl):
    args = _law_arguments(ctrl.dtype)
    with pytest.raises(ValueError, match="finite"):
        ctrl.reference(float("nan"))
    with pytest.raises(ValueError, match="not finite"):
        ctrl.init(np.array([np.nan, 0.0], ctrl.dtype), 0.0, 0.0)
    with pytest.raises(TypeError):
        ctrl.control_law(*list(args.values())[:9])
    with pytest.raises(TypeError):
        ctrl.control_law(**args, extra=1.0)
    with pytest.raises(TypeError, match="state must be"):
        ctrl.step(np.zeros(9, np.int64), *(args[k] for k in ("p", "psi", "omega", "pd", "pd1",
                                                               "pd2", "pd3")))
