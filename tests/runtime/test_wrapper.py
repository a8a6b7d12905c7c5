"""The generated C through the Python wrapper: against the SymPy derivation (double and
float32), batches against scalar calls, the reference, heading wrap, saturation against
CasADi, non-finite input and bad arguments."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from hovercraft_codegen.analysis.trajectory import reference_trajectory
from hovercraft_codegen.analysis.values import symbol_values
from hovercraft_codegen.design import Limits
from hovercraft_codegen.emit.codegen import generate
from hovercraft_codegen.emit.kernels import build_kernels
from hovercraft_codegen.layout import ESTIMATE, MEASUREMENT, OBSERVER, REFERENCE, Struct
from hovercraft_codegen.runtime.wrapper import load_generated
from hovercraft_codegen.symbolic.backstepping import control_law as derived_law
from hovercraft_codegen.symbolic.model import symbols
from tests.inputs import LAW_FIELDS as FIELDS
from tests.inputs import random_points

N_POINTS = 20_000
TOLERANCE = {"double": 1e-12, "single": 1e-4}


def _reals(struct: Struct) -> list[tuple[str, int | None]]:
    """(field, index) of each real of `struct`; the index is None for a scalar field."""
    return [(f.name, i if f.width > 1 else None) for f in struct.fields for i in range(f.width)]


MEASUREMENT_FIELDS = _reals(MEASUREMENT)  # p[0], p[1], psi, omega
REFERENCE_FIELDS = _reals(REFERENCE)
PSI_HAT = OBSERVER.offset("psi_hat")
BAD_VALUES = [math.nan, math.inf, -math.inf]


@pytest.fixture(scope="module")
def ctrl():
    return load_generated(precision="double")


@pytest.fixture(scope="module")
def ctrl32():
    return load_generated(precision="single")


@pytest.fixture(scope="module", params=["double", "single"])
def any_ctrl(request, ctrl, ctrl32):
    return ctrl if request.param == "double" else ctrl32


def row(points: dict[str, np.ndarray], i: int) -> dict[str, object]:
    return {k: (float(v[i]) if v.ndim == 1 else [float(e) for e in v[i]])
            for k, v in points.items()}


@pytest.fixture(scope="module")
def sympy_law(design):
    """T and τ of the SymPy derivation with the design's numbers, vectorised by numpy."""
    x, law = symbols(), derived_law()
    values = symbol_values(design)
    args = [*x.p, x.c, x.s, x.w, *x.v_hat, *x.f_v_hat, x.f_w_hat,
            *(e for k in range(4) for e in x.pd[k])]
    exprs = [law.T.subs(values), law.tau.subs(values)]
    assert set().union(*(e.free_symbols for e in exprs)) <= set(args)
    function = sp.lambdify(args, exprs, "numpy")

    def evaluate(pts: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        psi = pts["psi"]
        columns = [*pts["p"].T, np.cos(psi), np.sin(psi), pts["omega"], *pts["v_hat"].T,
                   *pts["fv_hat"].T, pts["fomega_hat"],
                   *(c for k in ("pd", "pd1", "pd2", "pd3") for c in pts[k].T)]
        T, tau = function(*columns)
        return np.broadcast_to(T, psi.shape), np.broadcast_to(tau, psi.shape)

    return evaluate


def law_error(c_value: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """|c - s| / max(|s|, 1), per point."""
    return np.abs(np.asarray(c_value, float) - reference) / np.maximum(np.abs(reference), 1.0)


# --- (a) the generated C against the SymPy expressions --------------------------------

@pytest.mark.parametrize("precision", ["double", "single"])
def test_generated_law_matches_sympy(precision, ctrl, ctrl32, sympy_law, record_property):
    controller = ctrl if precision == "double" else ctrl32
    points = random_points(np.random.default_rng(2024), N_POINTS)
    T_ref, tau_ref = sympy_law(points)
    T, tau = controller.control_law(*(points[k] for k in FIELDS))
    worst = {}
    for name, value, expected in (("T", T, T_ref), ("tau", tau, tau_ref)):
        error = law_error(value, expected)
        i = int(np.argmax(error))
        worst[name] = (float(error[i]), float(value[i]), float(expected[i]))
        record_property(f"worst_{precision}_{name}", worst[name])
    print(f"\n{precision}: worst |c - s| / max(|s|, 1) over {N_POINTS} points: "
          + ", ".join(f"{k} {e:.3g} (C {c:.17g}, SymPy {s:.17g})"
                      for k, (e, c, s) in worst.items()))
    if precision == "single":  # the same at the inputs as float32 represents them
        rounded = {k: v.astype(np.float32).astype(float) for k, v in points.items()}
        at_rounded = [law_error(v, e).max() for v, e in zip((T, tau), sympy_law(rounded))]
        print(f"single at float32-rounded inputs: T {at_rounded[0]:.3g}, "
              f"tau {at_rounded[1]:.3g}")
    assert max(e for e, _, _ in worst.values()) <= TOLERANCE[precision]
    assert np.ptp(T_ref) > 1 and np.ptp(tau_ref) > 0.1  # the points exercise the law


# --- (b) batches are loops of scalar calls ------------------------------------------

def test_batch_control_law_equals_scalar_calls(any_ctrl):
    points = random_points(np.random.default_rng(5), 300)
    T, tau = any_ctrl.control_law(*(points[k] for k in FIELDS))
    assert T.shape == tau.shape == (300,) and T.dtype == any_ctrl.dtype
    scalar = np.array([any_ctrl.control_law(**row(points, i)) for i in range(300)])
    assert np.array_equal(scalar[:, 0].astype(any_ctrl.dtype), T)
    assert np.array_equal(scalar[:, 1].astype(any_ctrl.dtype), tau)


def test_batch_init_and_step_equal_scalar_calls(any_ctrl):
    rng = np.random.default_rng(6)
    n = 200
    pts = random_points(rng, n)
    batch = any_ctrl.init(pts["p"], pts["psi"], pts["omega"])
    assert batch.shape == (n, OBSERVER.size) and batch.dtype == any_ctrl.dtype
    singles = [any_ctrl.init(pts["p"][i], float(pts["psi"][i]), float(pts["omega"][i]))
               for i in range(n)]
    assert np.array_equal(np.array(singles), batch)
    ref = [pts[k] for k in ("pd", "pd1", "pd2", "pd3")]
    for _ in range(3):  # a few ticks, from states that moved away from init
        y = (rng.uniform(-3, 3, (n, 2)), rng.uniform(-4, 4, n), rng.uniform(-3, 3, n))
        T, tau, status = any_ctrl.step(batch, *y, *ref)
        for i in range(n):
            out = any_ctrl.step(singles[i], y[0][i], float(y[1][i]), float(y[2][i]),
                                *(r[i] for r in ref))
            assert (any_ctrl.dtype.type(out[0]), any_ctrl.dtype.type(out[1]), out[2]) == \
                   (T[i], tau[i], status[i])
        assert np.array_equal(np.array(singles), batch)


def test_batch_reference_equals_scalar_calls(any_ctrl):
    t = np.linspace(-5, 60, 101)
    batch = any_ctrl.reference(t)
    for i in (0, 17, 50, 100):
        single = any_ctrl.reference(float(t[i]))
        for a, b in zip(single, batch):
            assert np.array_equal(a, b[i])


# --- (c) the reference against SymPy's derivatives of the ellipse -------------------

@pytest.mark.parametrize("precision", ["double", "single"])
def test_reference_matches_sympy_derivatives(precision, design, ctrl, ctrl32):
    controller = ctrl if precision == "double" else ctrl32
    t_sym = sp.Symbol("t", real=True)
    exprs = reference_trajectory(design).derivatives
    assert len(exprs) == 5
    ref = design.reference  # p_d(t) = [dx cos(rx t) + cx, dy sin(ry t) + cy]
    assert sp.simplify(exprs[0][0] - (ref.dx * sp.cos(ref.rx * t_sym) + ref.center[0])) == 0
    assert sp.simplify(exprs[0][1] - (ref.dy * sp.sin(ref.ry * t_sym) + ref.center[1])) == 0
    t = np.concatenate([np.linspace(0, 60, 1201), [-3.0, 1e-9, 123.456]])
    t_c = t.astype(controller.dtype).astype(float)  # the times the C code receives
    got = controller.reference(t)
    tolerance = 1e-12 if precision == "double" else 1e-5
    for k, (expr, value) in enumerate(zip(exprs, got)):
        f = sp.lambdify(t_sym, list(expr), "numpy")
        expected = np.column_stack([np.broadcast_to(e, t.shape) for e in f(t_c)])
        error = np.abs(value - expected) / np.maximum(np.abs(expected), 1.0)
        assert error.max() <= tolerance, (k, error.max())


# --- (d) heading measurements continuous or wrapped ----------------------------------

def wrap_half_open(angle: np.ndarray) -> np.ndarray:
    """The representative in (-π, π]."""
    return np.pi - np.mod(np.pi - angle, 2 * np.pi)


def run_sequence(controller, psi: np.ndarray, omega: float) -> tuple[np.ndarray, ...]:
    """A fixed sequence of ticks along the reference: commands, status, states after."""
    n = len(psi)
    ref = controller.reference(np.arange(n) / controller.rate_hz)
    rng = np.random.default_rng(11)
    p = ref.pd + rng.uniform(-0.05, 0.05, (n, 2))  # within the design's innovation gate
    w = omega + rng.uniform(-0.1, 0.1, n)
    state = controller.init(p[0], float(psi[0]), float(w[0]))
    commands, states = [], []
    for k in range(n):
        T, tau, status = controller.step(state, p[k], float(psi[k]), float(w[k]), ref.pd[k],
                                         ref.pd1[k], ref.pd2[k], ref.pd3[k])
        commands.append((T, tau, status))
        states.append(state.copy())
    return np.array(commands), np.array(states, dtype=float)


@pytest.mark.parametrize("rate", [0.05, -0.05], ids=["increasing", "decreasing"])
def test_heading_wrap_does_not_matter(any_ctrl, rate):
    """Equal to 1e-9 in double; float32 rounds the angles differently (1e-3 there, while
    a mishandled wrap would differ by O(1))."""
    ctrl = any_ctrl
    tolerance = 1e-9 if ctrl.precision == "double" else 1e-3
    n = 300  # 15 rad of heading: through ±π, ±3π, ±5π
    continuous = (2.6 if rate > 0 else -2.6) + rate * np.arange(n)
    wrapped = wrap_half_open(continuous)
    assert np.abs(np.diff(continuous)).max() < 0.1
    assert (np.abs(np.diff(wrapped)) > 6).sum() == 3 and np.abs(wrapped).max() <= np.pi
    omega = rate * ctrl.rate_hz
    cmd_a, states_a = run_sequence(ctrl, continuous, omega)
    cmd_b, states_b = run_sequence(ctrl, wrapped, omega)
    assert np.array_equal(cmd_a[:, 2], cmd_b[:, 2])
    assert np.abs(cmd_a[:, :2] - cmd_b[:, :2]).max() <= tolerance
    psi_difference = wrap_half_open(states_a[:, PSI_HAT] - states_b[:, PSI_HAT])
    assert np.abs(psi_difference).max() <= tolerance
    others = [i for i in range(OBSERVER.size) if i != PSI_HAT]  # p̂, v̂, f̂_v, ω̂, f̂_ω, missed
    assert np.abs(states_a[:, others] - states_b[:, others]).max() <= tolerance
    assert np.abs(states_a[:, PSI_HAT]).max() <= np.pi  # ψ̂ is kept in [-π, π)
    assert np.ptp(cmd_a[:, 1]) > 0 and not np.all(cmd_a[:, 2] == 0)


# --- (e) saturation: applied command and the observer fed with it -------------------

LIMITS = {"thrust_min": 0.1, "thrust_max": 0.3, "torque_max": 0.01}


@pytest.fixture(scope="module")
def limited(design, tmp_path_factory):
    """The design with tight limits, no coasting and no gate (random measurements far from
    the estimates are taken as they come), generated and built in a temporary folder."""
    small = design.replace(limits=LIMITS, loop={"max_coast": 0, "innovation_gate": 0.0})
    folder = tmp_path_factory.mktemp("limited")
    generate(small, folder / "generated")
    build = folder / "build"
    return dict(design=small, ctrl=load_generated(folder / "generated", build_root=build),
                ctrl32=load_generated(folder / "generated", precision="single",
                                      build_root=build))


def test_saturation_matches_casadi_step(limited):
    small, controller = limited["design"], limited["ctrl"]
    step = build_kernels(small).step
    rng = np.random.default_rng(21)
    counts = {"torque": 0, "thrust": 0, "free": 0}
    for i in range(300):
        pts = row(random_points(rng, 1), 0)
        state = controller.init(pts["p"], pts["psi"], pts["omega"])
        state[:ESTIMATE.size] = np.concatenate([rng.uniform(-3, 3, 2), pts["v_hat"], pts["fv_hat"],
                                   [rng.uniform(-3, 3), rng.uniform(-3, 3), pts["fomega_hat"]]])
        if i % 3 == 0:  # near p_d, heading along p̈_d, small estimates: unsaturated ticks
            state[OBSERVER.indices(["v_hat", "fv_hat", "fomega_hat"])] = 0.0
            pts |= dict(p=list(state[:2] + rng.uniform(-0.01, 0.01, 2)),
                        psi=rng.uniform(-0.01, 0.01), omega=0.0, pd=list(state[:2]),
                        pd1=[0.0, 0.0], pd2=[0.5, 0.0], pd3=[0.0, 0.0])
        y = [*pts["p"], pts["psi"], pts["omega"]]
        r = [e for k in ("pd", "pd1", "pd2", "pd3") for e in pts[k]]
        u, applied, xhat_next = (np.array(v).ravel() for v in step(y, state[:ESTIMATE.size], r))
        T, tau, status = controller.step(state, pts["p"], pts["psi"], pts["omega"], pts["pd"],
                                         pts["pd1"], pts["pd2"], pts["pd3"])
        assert np.allclose([T, tau], applied, rtol=1e-12, atol=1e-15)  # FMA may differ
        assert np.abs(state[:ESTIMATE.size] - xhat_next).max() <= 1e-12 * max(1.0, np.abs(xhat_next).max())
        torque_saturated = abs(u[1]) > LIMITS["torque_max"]
        thrust_saturated = not LIMITS["thrust_min"] <= u[0] <= LIMITS["thrust_max"]
        assert bool(status & controller.TORQUE_SATURATED) == torque_saturated
        assert bool(status & controller.THRUST_SATURATED) == thrust_saturated
        if torque_saturated:
            counts["torque"] += 1
            assert tau == math.copysign(LIMITS["torque_max"], u[1])
        if thrust_saturated:
            counts["thrust"] += 1
            assert T == (LIMITS["thrust_min"] if u[0] < LIMITS["thrust_min"]
                         else LIMITS["thrust_max"])
        if not (torque_saturated or thrust_saturated):
            counts["free"] += 1
            assert np.allclose([T, tau], u, rtol=1e-12, atol=1e-15)
    assert min(counts.values()) >= 50, counts


def test_observer_uses_the_applied_command(limited, design):
    """With the torque saturated, x̂⁺ differs from the update with the unsaturated torque:
    the observer is fed what the actuators did."""
    small, controller = limited["design"], limited["ctrl"]
    unlimited = build_kernels(design.replace(limits=Limits())).step
    state = controller.init([0.5, -0.2], 0.3, 0.0)
    y, r = [0.5, -0.2, 0.3, 0.0], [1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0]
    u, _, raw_next = (np.array(v).ravel() for v in unlimited(y, state[:ESTIMATE.size], r))
    assert abs(u[1]) > 10 * LIMITS["torque_max"]
    T, tau, status = controller.step(state, y[:2], y[2], y[3], r[0:2], r[2:4], r[4:6], r[6:8])
    assert status & controller.TORQUE_SATURATED and abs(tau) == LIMITS["torque_max"]
    J = small.vehicle.inertia
    # ω̂ integrates τ/J over the period: the two updates differ by about (τ - u_τ) h / J
    expected = (tau - u[1]) / J / controller.rate_hz
    assert state[7] - raw_next[7] == pytest.approx(expected, rel=1e-6)


# --- (f) non-finite measurement or reference ----------------------------------------

def nominal_inputs() -> dict[str, object]:
    return dict(p=[0.4, -0.3], psi=0.7, omega=0.2, pd=[0.5, -0.2], pd1=[0.1, 1.2],
                pd2=[-1.1, 0.0], pd3=[0.0, -1.2])


def corrupt(inputs: dict[str, object], name: str, index: int | None, value: float):
    bad = {k: (list(v) if isinstance(v, list) else v) for k, v in inputs.items()}
    if index is None:
        bad[name] = value
    else:
        bad[name][index] = value
    return bad


def check_rejected(controller, limits: Limits, bad: dict[str, object], flag: str) -> None:
    """The safe command, the whole state untouched, status `flag` alone."""
    state = controller.init([0.4, -0.3], 0.7, 0.2)
    state[2:ESTIMATE.size] = [0.1, -0.2, 0.05, 0.02, 0.6, 0.3, -0.1]
    before = state.copy()
    T, tau, status = controller.step(state, **bad)
    assert status == getattr(controller, flag)
    safe = controller.dtype.type(min(max(0.0, limits.thrust_min), limits.thrust_max))
    assert T == safe and tau == 0.0
    assert state.tobytes() == before.tobytes()


@pytest.mark.parametrize("value", BAD_VALUES, ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("name, index", MEASUREMENT_FIELDS + REFERENCE_FIELDS,
                         ids=[f"{n}{'' if i is None else i}"
                              for n, i in MEASUREMENT_FIELDS + REFERENCE_FIELDS])
def test_non_finite_input_is_rejected(any_ctrl, design, limited, name, index, value):
    """A non-finite reference: INVALID_INPUT; a non-finite measurement is a missing one,
    with max_coast = 0 the safe command at once (SAFE; the paper's design coasts, test_link)."""
    bad = corrupt(nominal_inputs(), name, index, value)
    measured = name in MEASUREMENT.names
    if not measured:
        check_rejected(any_ctrl, design.limits, bad, "INVALID_INPUT")
    tight = limited["ctrl"] if any_ctrl.precision == "double" else limited["ctrl32"]
    check_rejected(tight, limited["design"].limits, bad,  # clip(0) = thrust_min = 0.1 here
                   "SAFE" if measured else "INVALID_INPUT")


def test_non_finite_row_of_a_batch(any_ctrl):
    n = 4
    state = any_ctrl.init(np.zeros((n, 2)), np.zeros(n), np.zeros(n))
    before = state.copy()
    pd = np.array([[0.5, -0.2], [0.5, -0.2], [np.nan, -0.2], [0.5, -0.2]])
    psi = np.array([0.1, np.nan, 0.2, 0.3])
    T, tau, status = any_ctrl.step(state, np.full((n, 2), 0.1), psi, np.zeros(n), pd,
                                   [0.1, 1.2], [-1.1, 0.0], [0.0, -1.2])
    assert status[2] == any_ctrl.INVALID_INPUT and T[2] == 0 and tau[2] == 0
    assert np.array_equal(state[2], before[2])
    assert status[1] & any_ctrl.COASTING and state[1, OBSERVER.offset("missed")] == 1
    assert not np.any(status[[0, 1, 3]] & any_ctrl.INVALID_INPUT)
    assert not np.array_equal(state[0], before[0])


@pytest.mark.parametrize("value", BAD_VALUES, ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("which", ["p", "psi", "omega", "batch"])
def test_init_with_non_finite_measurement_raises(any_ctrl, which, value):
    args = {"p": [0.0, 0.0], "psi": 0.0, "omega": 0.0}
    if which == "batch":
        args = {"p": np.zeros((3, 2)), "psi": np.array([0.0, value, 0.0]), "omega": np.zeros(3)}
    elif which == "p":
        args["p"] = [0.0, value]
    else:
        args[which] = value
    with pytest.raises(ValueError, match="not finite"):
        any_ctrl.init(**args)


# --- (g) bad arguments are Python exceptions, not crashes ---------------------------

ZERO2 = [0.0, 0.0]
REF = (ZERO2, ZERO2, ZERO2, ZERO2)
BAD_CALLS = {
    "control_law p of 3": lambda c: c.control_law([1, 2, 3], 0.1, 0, ZERO2, ZERO2, 0, *REF),
    "control_law psi text": lambda c: c.control_law(ZERO2, "north", 0, ZERO2, ZERO2, 0, *REF),
    "control_law p None": lambda c: c.control_law(None, 0.1, 0, ZERO2, ZERO2, 0, *REF),
    "control_law too few": lambda c: c.control_law(ZERO2, 0.1, 0, ZERO2, ZERO2, 0, *REF[:3]),
    "control_law batch N mismatch": lambda c: c.control_law(
        np.zeros((3, 2)), np.zeros(4), 0, ZERO2, ZERO2, 0, *REF),
    "control_law batch width 3": lambda c: c.control_law(
        np.zeros((3, 3)), np.zeros(3), 0, ZERO2, ZERO2, 0, *REF),
    "control_law batch v_hat (N, 3)": lambda c: c.control_law(
        np.zeros((4, 2)), np.zeros(4), 0, np.zeros((4, 3)), ZERO2, 0, *REF),
    "step state list": lambda c: c.step([0.0] * 9, ZERO2, 0, 0, *REF),
    "step state None": lambda c: c.step(None, ZERO2, 0, 0, *REF),
    "step state other precision": lambda c: c.step(
        np.zeros(9, np.float32 if c.precision == "double" else np.float64), ZERO2, 0, 0, *REF),
    "step state of 8": lambda c: c.step(np.zeros(8, c.dtype), ZERO2, 0, 0, *REF),
    "step state 0-d": lambda c: c.step(np.zeros((), c.dtype), ZERO2, 0, 0, *REF),
    "step state (2, 3, 3)": lambda c: c.step(np.zeros((2, 3, 3), c.dtype), ZERO2, 0, 0, *REF),
    "step state (3, 8)": lambda c: c.step(np.zeros((3, 8), c.dtype), ZERO2, 0, 0, *REF),
    "step state read-only": lambda c: c.step(
        np.frombuffer(bytes(9 * c.dtype.itemsize), c.dtype), ZERO2, 0, 0, *REF),
    "step state strided": lambda c: c.step(np.zeros((9, 2), c.dtype)[:, 0], ZERO2, 0, 0, *REF),
    "step batch p rows": lambda c: c.step(np.zeros((2, 9), c.dtype), np.zeros((3, 2)), 0, 0,
                                          *REF),
    "step scalar state, batch p": lambda c: c.step(np.zeros(9, c.dtype), np.zeros((3, 2)), 0, 0,
                                                   *REF),
    "step psi text": lambda c: c.step(np.zeros(9, c.dtype), ZERO2, "x", 0, *REF),
    "init p of 3": lambda c: c.init([0, 0, 0], 0.1, 0.2),
    "init batch mismatch": lambda c: c.init(np.zeros((3, 2)), np.zeros(2), 0.2),
    "reference text": lambda c: c.reference("noon"),
    "binding step y of 3": lambda c: c._c.step(np.zeros(9, c.dtype), np.zeros(3, c.dtype),
                                               np.zeros(8, c.dtype)),
    "binding batch status rows": lambda c: c._c.step_batch(
        np.zeros((2, 9), c.dtype), np.zeros((2, 4), c.dtype), np.zeros((2, 8), c.dtype),
        np.zeros((2, 2), c.dtype), np.zeros(3, c.dtype)),
    "binding batch int array": lambda c: c._c.control_law_batch(
        np.zeros((2, 4), int), np.zeros((2, 9), c.dtype), np.zeros((2, 8), c.dtype),
        np.zeros((2, 2), c.dtype)),
    "binding batch ragged": lambda c: c._c.control_law_batch(
        np.zeros(5, c.dtype), np.zeros((2, 9), c.dtype), np.zeros((2, 8), c.dtype),
        np.zeros((2, 2), c.dtype)),
    "binding batch read-only out": lambda c: c._c.reference_batch(
        np.zeros(2, c.dtype), np.frombuffer(bytes(20 * c.dtype.itemsize), c.dtype)),
    "binding argument count": lambda c: c._c.step_batch(np.zeros((2, 9), c.dtype)),
}


@pytest.mark.parametrize("call", BAD_CALLS.values(), ids=BAD_CALLS.keys())
def test_bad_arguments_raise(any_ctrl, call):
    with pytest.raises((ValueError, TypeError)) as info:
        call(any_ctrl)
    assert str(info.value)


def test_reference_refuses_a_non_finite_time():
    from hovercraft_codegen import load_generated

    with pytest.raises(ValueError, match="finite"):
        load_generated().reference(float("nan"))
