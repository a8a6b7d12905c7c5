"""The wrapper as users call it, for `make bench`: one vehicle with numpy arrays (the README's
pattern: state and reference from the wrapper, p an array, ψ and ω floats) and with tuples,
and batches; each against the Python path it replaced (the class's own method, which the
entries now fall back to) and against its floor, the C function called from C."""

from __future__ import annotations

import time
import timeit

import numpy as np

Row = tuple  # (name, value, unit, target, passed, floor)
CALLS = 2_000     # per timing: a few ms, shorter than a time slice on a busy machine
REPEATS = 40
BATCH = 100_000
NOISE = 1.15  # "unchanged or better" for a batch allows 15 % of run-to-run noise


def per_call(statement: str, names: dict, number: int = CALLS, repeats: int = REPEATS) -> float:
    """Seconds per call of `statement` on local names (no harness work in the loop), best of
    `repeats` wall-clock timings after a warm-up."""
    timeit.timeit(statement, globals=names, number=max(1, number // 10))
    return min(timeit.repeat(statement, globals=names, number=number, repeat=repeats,
                             timer=time.perf_counter)) / number


def interleaved(statement: str, after: dict, before: dict, rounds: int = 15) -> tuple[float, float]:
    """Best seconds of one call of `statement` on the `after` and the `before` names, timed
    alternately, so that both see the same load."""
    best = [float("inf"), float("inf")]
    for _ in range(rounds):
        for i, names in enumerate((after, before)):
            best[i] = min(best[i], timeit.timeit(statement, globals=names, number=1))
    return best[0], best[1]


def _single(ctrl, dtype) -> dict:
    """One vehicle's arguments: arrays as the wrapper returns them and as users hold them."""
    ref = ctrl.reference(3.7)
    p, psi, omega = np.array([0.05, -0.2], dtype), 0.3, 0.1
    state = ctrl.init(p, psi, omega)
    return dict(p=p, psi=psi, omega=omega, v=state[2:4].copy(), f=state[4:6].copy(),
                fo=0.05, pd=ref.pd, pd1=ref.pd1, pd2=ref.pd2, pd3=ref.pd3, state=state,
                t=3.7, psi_a=np.array(psi, dtype), omega_a=np.array(omega, dtype),
                fo_a=np.array(0.05, dtype))


def _tuples(names: dict) -> dict:
    as_tuple = lambda a: tuple(float(x) for x in a)  # noqa: E731
    return names | {k: as_tuple(names[k]) for k in ("p", "v", "f", "pd", "pd1", "pd2", "pd3")}


LAW = "law(p, psi_a, omega_a, v, f, fo_a, pd, pd1, pd2, pd3)"
LAW_FLOATS = "law(p, psi, omega, v, f, fo, pd, pd1, pd2, pd3)"
STEP = "step(state, p, psi, omega, pd, pd1, pd2, pd3)"


def _entries(ctrl) -> dict:
    return dict(law=ctrl.control_law, step=ctrl.step, ref=ctrl.reference, init=ctrl.init)


def _python_paths(ctrl) -> dict:
    cls = type(ctrl)
    return dict(law=cls.control_law.__get__(ctrl), step=cls.step.__get__(ctrl),
                ref=cls.reference.__get__(ctrl), init=cls.init.__get__(ctrl))


def _target(name: str, after: float, before: float, floor_ns: float | None, limit_us: float
            ) -> list[Row]:
    return [(f"{name}: Python path (before)", before * 1e6, "µs", None, None, None),
            (f"{name}", after * 1e6, "µs", f"≤ {limit_us:g} µs", after <= limit_us * 1e-6,
             None if floor_ns is None else floor_ns / 1e3)]


def _no_slower(name: str, after: float, before: float) -> list[Row]:
    return [(f"{name}: Python path (before)", before * 1e6, "µs", None, None, None),
            (f"{name}", after * 1e6, "µs", "≤ before", after <= before * NOISE, None)]


def single_rows(ctrl, floors: dict) -> list[Row]:
    """control_law, step, reference and init for one vehicle."""
    names = _single(ctrl, ctrl.dtype)
    fast, slow = names | _entries(ctrl), names | _python_paths(ctrl)
    tuples_fast, tuples_slow = _tuples(fast), _tuples(slow)
    rows: list[Row] = []
    rows += _target("control_law, numpy arrays", per_call(LAW, fast), per_call(LAW, slow),
                    floors["control_law"], 0.5)
    rows += _no_slower("control_law, tuples and floats", per_call(LAW_FLOATS, tuples_fast),
                       per_call(LAW_FLOATS, tuples_slow))
    rows += _target("step, numpy arrays (README's call)", per_call(STEP, fast),
                    per_call(STEP, slow), floors["step"], 0.8)
    rows += _no_slower("step, tuples and floats", per_call(STEP, tuples_fast),
                       per_call(STEP, tuples_slow))
    rows += _target("reference(t), t a float", per_call("ref(t)", fast), per_call("ref(t)", slow),
                    floors["reference_at"], 1.0)
    rows += _target("init, numpy arrays", per_call("init(p, psi, omega)", fast),
                    per_call("init(p, psi, omega)", slow), floors["init"], 1.0)
    return rows


def batch_rows(ctrl, inputs: dict) -> list[Row]:
    """control_law and step over BATCH vehicles, per sample, against the Python path."""
    law_args = [inputs[k] for k in ("p", "psi", "omega", "v_hat", "fv_hat", "fomega_hat",
                                    "pd", "pd1", "pd2", "pd3")]
    state = ctrl.init(inputs["p"], inputs["psi"], inputs["omega"])
    step_args = [state, inputs["p"], inputs["psi"], inputs["omega"],
                 *(inputs[k] for k in ("pd", "pd1", "pd2", "pd3"))]
    names = dict(law_args=law_args, step_args=step_args)
    rows: list[Row] = []
    for label, statement in (("control_law", "law(*law_args)"), ("step", "step(*step_args)")):
        after, before = interleaved(statement, names | _entries(ctrl), names | _python_paths(ctrl))
        rows += [(f"{label}, batch of {BATCH:,}: Python path (before)", before / BATCH * 1e9,
                  "ns/sample", None, None, None),
                 (f"{label}, batch of {BATCH:,}", after / BATCH * 1e9, "ns/sample", "≤ before",
                  after <= before * NOISE, None)]
    return rows


def wrapper_rows(floors: dict, inputs: dict) -> list[Row]:
    """floors: {C function: ns per call} from the C harness; inputs: the batch's columns."""
    from hovercraft_codegen.runtime.wrapper import load_generated

    ctrl = load_generated(precision="double")
    rows = single_rows(ctrl, floors) + batch_rows(ctrl, inputs)
    single = load_generated(precision="single")
    names = _single(single, single.dtype) | _entries(single)
    law32 = per_call(LAW, names)
    rows.append(("float32 variant: control_law, float32 arrays", law32 * 1e6, "µs", "≤ 0.5 µs",
                 law32 <= 0.5e-6, None))
    return rows
