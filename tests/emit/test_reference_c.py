"""The generated C reference of every kind: against the double trajectory, the waypoints'
knots and continuity, SymPy's derivatives of an expression, and the float32 precision on
flights of 1 h, 10 h and 24 h."""

import re
import subprocess

import numpy as np
import pytest
import sympy as sp

from hovercraft_codegen.analysis.trajectory import reference_trajectory
from hovercraft_codegen.design import load_design, parse_design
from hovercraft_codegen.runtime.wrapper import load_generated
from hovercraft_codegen.simulation.controller import generated_for
from hovercraft_codegen.symbolic import paper
from hovercraft_codegen.toolchain import BuildConfig

OPEN_WAYPOINTS = {"kind": "waypoints", "points": [[0.0, 0.0], [1.0, 0.5], [0.2, 1.2], [-0.5, 0.4]],
                  "times": [2.0, 7.0, 11.5, 18.0]}
SPEED_LOOP = {"kind": "waypoints", "points": [[0.0, 0.0], [1.2, 0.3], [0.4, 1.0]], "speed": 0.35,
              "closed": True}
APERIODIC = {"kind": "expression", "x": "tanh(0.1*t - 2) + 0.3*sin(0.5*t)", "y": "exp(-t/50)"}
MARKS = (3600.0, 36000.0, 86400.0)


def extra_design(reference: dict):
    return parse_design({**paper.EXPERIMENT, "reference": reference,
                         "simulation": {"duration": 60.0}}, f"{reference['kind']}.toml")


@pytest.fixture(scope="module")
def designs(root):
    examples = {p.stem: load_design(p) for p in sorted((root / "design" / "examples").glob("*.toml"))}
    return examples | {"open waypoints": extra_design(OPEN_WAYPOINTS),
                       "speed loop": extra_design(SPEED_LOOP), "aperiodic": extra_design(APERIODIC)}


@pytest.fixture(scope="module")
def controllers(designs):
    """(double, single) controllers of every design, generated once per design."""
    out = {}
    for name, design in designs.items():
        folder = generated_for(design)
        out[name] = (load_generated(folder), load_generated(folder, precision="single"))
    return out


def c_values(ctrl, t: np.ndarray) -> np.ndarray:
    return np.concatenate([np.asarray(a, float) for a in ctrl.reference(t)], axis=1)


def scaled_error(got: np.ndarray, expected: np.ndarray) -> float:
    return float((np.abs(got - expected) / np.maximum(np.abs(expected), 1.0)).max())


def test_the_double_c_reference_is_the_trajectory(designs, controllers):
    t = np.concatenate([np.linspace(-5.0, 100.0, 4001), [1234.567, 3600.0, 86400.25]])
    for name, design in designs.items():
        expected = reference_trajectory(design).evaluate(t)
        assert scaled_error(c_values(controllers[name][0], t), expected) < 1e-9, name


@pytest.mark.parametrize("name", ["waypoints", "open waypoints", "speed loop"])
def test_the_c_waypoints_are_met_and_smooth_at_the_knots(name, designs, controllers):
    design, double = designs[name], controllers[name][0]
    trajectory = reference_trajectory(design)
    knots = trajectory.knots
    points = np.array(design.reference.points)
    if design.reference.closed:
        points = np.vstack([points, points[:1]])
    assert np.abs(np.asarray(double.reference(knots).pd) - points).max() < 1e-9
    inner = knots if design.reference.closed else knots[1:-1]
    before, after = c_values(double, inner - 1e-7), c_values(double, inner + 1e-7)
    # derivatives 1..3 continuous to O(1e-7 s × the next derivative); p'''' too (C⁴)
    assert np.abs(before[:, 2:] - after[:, 2:]).max() < 1e-4


def test_the_c_open_waypoints_rest_at_the_ends_and_hold(designs, controllers):
    double = controllers["open waypoints"][0]
    values = c_values(double, np.array([0.0, 2.0, 18.0, 30.0, 86400.0]))
    assert np.allclose(values[:2, :2], [0.0, 0.0], atol=1e-12)
    assert np.allclose(values[2:, :2], [-0.5, 0.4], atol=1e-9)
    assert np.abs(values[:, 2:8]).max() < 1e-9  # velocity, acceleration, jerk at rest


def test_the_c_expression_is_sympys_derivatives(designs, controllers):
    """The expression example, its derivatives from SymPy's own differentiation of the
    formula typed here (not through the project's grammar)."""
    t = sp.Symbol("t", real=True)
    petal = 1 + sp.Rational(3, 10) * sp.cos(sp.Rational(6, 5) * t)
    x, y = sp.cos(sp.Rational(2, 5) * t) * petal, sp.sin(sp.Rational(2, 5) * t) * petal
    assert designs["expression"].reference.x == "cos(0.4*t) * (1 + 0.3*cos(1.2*t))"
    exprs = [e for k in range(5) for e in (sp.diff(x, t, k), sp.diff(y, t, k))]
    times = np.linspace(0.0, 200.0, 2001)
    expected = np.column_stack(sp.lambdify(t, exprs, "numpy")(times))
    for ctrl, tolerance in zip(controllers["expression"], (1e-12, 1e-5)):
        assert scaled_error(c_values(ctrl, times), expected) < tolerance


@pytest.mark.parametrize("name", ["ellipse", "point", "lissajous", "expression", "waypoints",
                                  "open waypoints", "speed loop"])
def test_float32_stays_within_1e5_m_for_a_day(name, designs, controllers):
    design, single = designs[name], controllers[name][1]
    trajectory = reference_trajectory(design)
    rng = np.random.default_rng(1)
    for mark in MARKS:
        ticks = (round(mark * 45.0) + np.arange(0, 45 * 20)) / 45.0
        t = np.concatenate([ticks, mark + rng.uniform(0.0, 60.0, 500)])
        error = np.hypot(*(np.asarray(single.reference(t).pd, float) - trajectory.evaluate(t)[:, :2]).T)
        assert error.max() < 1e-5, (mark, error.max())


def test_an_aperiodic_expression_is_evaluated_at_t(designs, controllers):
    """t outside sin/cos of ω t: no exact reduction, the float32 variant evaluates at the
    float t (as precise as the derivatives allow there; docs/simulate.md says so)."""
    assert reference_trajectory(designs["aperiodic"]).phased is None
    t = np.linspace(0.0, 60.0, 601)
    expected = reference_trajectory(designs["aperiodic"]).evaluate(t)
    assert scaled_error(c_values(controllers["aperiodic"][1], t), expected) < 1e-5


def test_negative_and_fractional_times(designs, controllers):
    t = np.array([-1000.3, -0.01, 1e-9, 12.345678, 86399.99])
    for name in ("ellipse", "lissajous", "waypoints", "speed loop"):
        expected = reference_trajectory(designs[name]).evaluate(t)
        assert scaled_error(c_values(controllers[name][0], t), expected) < 1e-9, name


def test_reference_at_a_real_t_still_works(designs, controllers):
    """hovercraft_reference_at(t) for existing callers: the same values at small t."""
    double = controllers["waypoints"][0]
    t = np.linspace(0.0, 30.0, 301)
    out = np.empty((t.size, 10))
    double._c.reference_batch(t, out)
    assert np.abs(out - c_values(double, t)).max() < 1e-12


def _compile(compiler: str, flags: tuple[str, ...], source, out) -> str:
    result = subprocess.run([compiler, *flags, "-c", str(source), "-o", str(out)],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    return str(out)


def test_every_kind_builds_strict(designs, tmp_path):
    build = BuildConfig()
    for design in designs.values():
        folder = generated_for(design)
        for source in ("hovercraft.c", "hovercraft_f32.c"):
            extra = ("-Wdouble-promotion",) if "f32" in source else ()
            _compile(build.compiler, build.flags("strict") + extra, folder / source, tmp_path / "o.o")


@pytest.mark.toolchain
def test_every_kind_builds_single_precision_for_the_cortex_m4(designs, tmp_path):
    """Phases in 64-bit integers and float tables: no double arithmetic on the FPv4-SP."""
    build = BuildConfig()
    for name, design in designs.items():
        obj = _compile(build.cross_compiler, build.flags("embedded"),
                       generated_for(design) / "hovercraft_f32.c", tmp_path / f"{name}.o")
        undefined = subprocess.run(["arm-none-eabi-nm", "-u", obj], capture_output=True,
                                   text=True, check=True).stdout.split()
        doubles = [s for s in undefined if re.match(r"__aeabi_(d|[fil]2d|d2)", s)]
        assert not doubles, (name, doubles)


def test_tuning_flies_the_reference_of_the_generated_c(designs, controllers):
    from hovercraft_codegen.emit.kernels import tuning_parameters
    from hovercraft_codegen.tuning.search import CandidateBatch

    t = np.arange(0, 45 * 40) / 45.0
    for name in ("waypoints", "expression"):
        design = designs[name]
        batch = CandidateBatch(design, np.array([tuning_parameters(design)]))
        tuned = np.concatenate(batch.reference(t), axis=1)
        assert np.abs(tuned - c_values(controllers[name][0], t)).max() < 1e-9, name
