"""Reference kinds: design parsing, the expression grammar, minimum snap, finiteness."""

import tomllib

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from hovercraft_codegen.analysis.minsnap import (
    kkt_system,
    minimum_snap,
    snap_cost,
    waypoint_times,
)
from hovercraft_codegen.analysis.trajectory import reference_trajectory
from hovercraft_codegen.design import DesignError, dump_design, load_design, parse_design
from hovercraft_codegen.symbolic import paper
from hovercraft_codegen.symbolic.expression import T, parse_expression
from hovercraft_codegen.symbolic.reference import (
    PiecewiseTrajectory,
    derivative_coefficients,
    expression_trajectory,
)

# literals, not the module's CONTINUITY and REST (a shrunk tuple would shrink the test): the
# paper needs p_d in C⁴ (spec/paper.md), and a stop or an open end rests with velocity,
# acceleration and jerk zero (the design file's `stop`).
C4 = (1, 2, 3, 4)
AT_REST = (1, 2, 3)


def with_reference(reference: dict, **sections) -> dict:
    return {**paper.EXPERIMENT, "reference": reference, **sections}


def design_of(reference: dict, duration: float = 60.0):
    return parse_design(with_reference(reference, simulation={"duration": duration}), "d.toml")


# --- the design file ---------------------------------------------------------------

GOOD = [
    {"kind": "point", "position": [0.5, -0.2]},
    {"kind": "lissajous", "amplitude": [1.0, 0.5], "frequency": [0.5, 1.0]},
    {"kind": "lissajous", "amplitude": [1.0, 0.5], "frequency": [0.5, 1.0], "phase": [0.0, 1.0],
     "center": [0.1, 0.2]},
    {"kind": "expression", "x": "cos(t)", "y": "0.5*sin(2*t)"},
    {"kind": "waypoints", "points": [[0, 0], [1, 1]], "times": [0, 5]},
    {"kind": "waypoints", "points": [[0, 0], [1, 1], [0, 2]], "speed": 0.5, "closed": True},
]


@pytest.mark.parametrize("reference", GOOD, ids=lambda r: r["kind"])
def test_every_kind_loads(reference):
    design = design_of(reference)
    assert design.reference.kind == reference["kind"]
    assert reference_trajectory(design).evaluate([0.0, 1.0]).shape == (2, 10)


BAD = [
    ({"kind": "waypoints", "points": [[0, 0]], "times": [0]},
     r"points = \[\[0, 0\]\]: must be a list of 2 to 1000 \[x, y\] pairs"),
    ({"kind": "waypoints", "points": [[0, 0], [1, 1], [2, 0]], "times": [0, 2, 2]},
     r"times = \[0, 2, 2\]: must be a list of numbers in \[0, 1e\+06\] s, strictly increasing"),
    ({"kind": "waypoints", "points": [[0, 0], [1, 1]], "times": [0, 3, 4]}, r"must have 2 entries"),
    ({"kind": "waypoints", "points": [[0, 0], [1, 1]], "times": [0, 3], "closed": True},
     r"must have 3 entries for 2 points \(closed"),
    ({"kind": "waypoints", "points": [[0, 0], [1, 1]], "times": [0, 3], "speed": 1.0}, "not both"),
    ({"kind": "waypoints", "points": [[0, 0], [1, 1]]},
     r"needs times \(s, at each point\) or speed \(m/s along the legs\)"),
    ({"kind": "waypoints", "points": [[0, 0], [1, 1]], "speed": 1.0, "closed": "yes"},
     "closed = 'yes': must be true or false"),
    ({"kind": "waypoints", "points": [[0, 0], [0, 0]], "speed": 1.0}, "consecutive points must differ \\(a leg of zero length has no time\\)"),
    ({"kind": "waypoints", "points": [[0, 0], [float("nan"), 1]], "speed": 1.0},
     r"points = \[\[0, 0\], \[nan, 1\]\]"),
    ({"kind": "waypoints", "points": [[0, 0], [1, 1]], "speed": 1.0, "closed": 1},
     "closed = 1: must be true or false"),
    ({"kind": "point", "position": [0.0, float("inf")]}, r"position = \[0.0, inf\]"),
    ({"kind": "point", "position": [0.0, 0.0], "dx": 1.0},
     r'unknown key \[reference\] dx for kind = "point"'),
    ({"kind": "lissajous", "amplitude": [1.0, 1.0]}, r"missing key \[reference\] frequency"),
    ({"kind": "lissajous", "amplitude": [1.0, 1.0], "frequency": [-1.0, 1.0]}, r"frequency = \[-1.0, 1.0\]"),
    ({"kind": "expression", "x": "", "y": "t"}, r"x = '': must be a non-empty string"),
    ({"kind": "expression", "x": 1.0, "y": "t"}, r"x = 1.0: must be a non-empty string"),
    ({"kind": "spiral"}, r"kind = 'spiral': must be one of \"ellipse\", \"point\""),
]


@pytest.mark.parametrize("reference, message", BAD)
def test_bad_references_are_refused_with_one_line(reference, message):
    with pytest.raises(DesignError, match=message) as info:
        design_of(reference)
    assert "\n" not in str(info.value) and str(info.value).startswith("d.toml: ")


def test_example_designs_load_and_round_trip(root):
    paths = sorted((root / "design" / "examples").glob("*.toml"))
    assert {load_design(p).reference.kind for p in paths} == {
        "ellipse", "point", "lissajous", "expression", "waypoints"}
    for path in paths:
        design = load_design(path)
        assert parse_design(tomllib.loads(dump_design(design)), design.source) == design


# --- the expression grammar --------------------------------------------------------

INJECTIONS = [
    ('__import__("os").system("true")', r"unknown name '__import__' at column 1"),
    ("t.__class__", r"'\.' at column 2: attribute access is not allowed"),
    ("lambda: t", r"unknown name 'lambda' at column 1"),
    ("'t'", r"\"'\" at column 1: strings are not allowed"),
    ("sin(t)[0]", r"'\[' at column 7: indexing is not allowed"),
    ("exec(t)", r"unknown name 'exec'"),
    ("foo(t)", r"unknown name 'foo'.*allowed: t, pi, sin, cos"),
    ("2t", r"expected an operator, found 't' at column 2"),
    ("sin(t", r"expected '\)', found the end"),
    ("9^9^9", r"exponent 387420489"),
    ("1/0", "not finite"),
    ("(-1)^0.5", "not real"),
    ("t; t", r"';' at column 2: not part of the grammar"),
    ("", "empty formula"),
    ("   ", "empty formula"),
    ("(" * 60 + "t" + ")" * 60, "nested more than 60 deep"),  # one level beyond the limit
]


@pytest.mark.parametrize("text, message", INJECTIONS)
def test_the_grammar_refuses_everything_but_formulas_in_t(text, message):
    with pytest.raises(DesignError, match=message):
        parse_expression(text)


def test_nesting_up_to_the_limit_is_parsed_and_is_counted_per_branch():
    assert parse_expression("(" * 59 + "t" + ")" * 59) == T  # 60 levels with the outer one
    # a right operand is one level deeper; the levels are given back after each term
    assert parse_expression(" + ".join(["(" * 58 + "t" + ")" * 58] * 3)) == 3 * T


def test_the_grammar_builds_the_expected_sympy_nodes():
    assert parse_expression("-t^2") == -T**2
    assert parse_expression("2^3^2") == 512
    assert parse_expression("t**-2") == T**-2
    assert parse_expression("0.1*t") == sp.Rational(1, 10) * T
    assert parse_expression("1 - 2 - 3") == -4 and parse_expression("8/4/2") == 1
    assert parse_expression("atan(t) + tanh(t) + sqrt(exp(t)) + log(cosh(t))") == (
        sp.atan(T) + sp.tanh(T) + sp.sqrt(sp.exp(T)) + sp.log(sp.cosh(T)))


def test_expression_derivatives_are_sympys():
    design = design_of({"kind": "expression", "x": "0.8*sin(0.5*t) + 0.1*cos(t)^2",
                        "y": "tanh(0.2*t - 1) + exp(-t/10)"})
    trajectory = reference_trajectory(design)
    x = sp.Rational(8, 10) * sp.sin(T / 2) + sp.Rational(1, 10) * sp.cos(T) ** 2
    y = sp.tanh(T / 5 - 1) + sp.exp(-T / 10)
    for k, m in enumerate(trajectory.derivatives):
        assert sp.simplify(m[0] - sp.diff(x, T, k)) == 0 and sp.simplify(m[1] - sp.diff(y, T, k)) == 0
    assert trajectory.phased is None  # t enters outside periodic functions


def test_periodic_expressions_are_given_in_reduced_phases():
    trajectory = expression_trajectory(design_of(
        {"kind": "expression", "x": "cos(t) + 0.5*cos(2*t)", "y": "sin(-t) - 0.5*sin(2*t + 1)"}).reference)
    assert trajectory.frequencies == (1.0, 2.0)
    theta = sp.symbols("theta0 theta1", real=True)
    assert sp.simplify(trajectory.phased[0][1] + sp.sin(theta[0]) + sp.sin(theta[1] + 1) / 2) == 0
    assert sp.simplify(trajectory.phased[0][0] - sp.cos(theta[0]) - sp.cos(theta[1]) / 2) == 0


@pytest.mark.parametrize("x, near", [("log(t - 5)", 0.0), ("1/(t - 30.01)", 30.0), ("tan(0.1*t)", 15.7),
                                     ("sqrt(t)", 0.0), ("sqrt(20 - t)", 20.0)])
def test_a_reference_not_finite_on_the_flight_is_refused(x, near):
    design = design_of({"kind": "expression", "x": x, "y": "0"}, duration=60.0)
    with pytest.raises(DesignError, match=r"not finite|singularity") as info:
        reference_trajectory(design)
    at = float(str(info.value).split("near t = ")[1].split(" s")[0])
    assert abs(at - near) < 0.1


def test_finite_beyond_the_flight_is_accepted():
    design = design_of({"kind": "expression", "x": "log(100 - t)", "y": "0"}, duration=60.0)
    assert np.isfinite(reference_trajectory(design).evaluate([59.9])).all()


# --- minimum snap ------------------------------------------------------------------

POINTS = np.array([[0.0, 0.0], [1.0, 0.2], [1.3, 1.1], [0.2, 1.5], [-0.8, 0.6], [-0.5, -0.4]])
TIMES = np.array([0.0, 2.0, 3.5, 5.5, 7.0, 10.0])


def ends(trajectory: PiecewiseTrajectory, order: int) -> tuple[np.ndarray, np.ndarray]:
    """The order-th derivative of every piece at its start and at its end, (M, 2) each."""
    c = derivative_coefficients(trajectory.coefficients, order)
    h = np.diff(trajectory.knots)
    at_end = sum(c[:, :, i] * h[:, None] ** i for i in range(c.shape[2]))
    return c[:, :, 0], at_end


@pytest.fixture(scope="module", params=[False, True], ids=["open", "closed"])
def path(request):
    times = np.append(TIMES, 12.5) if request.param else TIMES
    return minimum_snap(POINTS, times, closed=request.param)


def test_waypoints_are_met_at_their_times(path):
    points = np.vstack([POINTS, POINTS[:1]]) if path.closed else POINTS
    assert np.abs(path.evaluate(path.knots)[:, :2] - points).max() < 1e-9
    start, end = ends(path, 0)
    assert np.abs(start - points[:-1]).max() < 1e-9 and np.abs(end - points[1:]).max() < 1e-9


def test_derivatives_one_to_four_are_continuous_at_the_knots(path):
    for order in C4:
        start, end = ends(path, order)
        scale = max(np.abs(start).max(), 1.0)
        assert np.abs(end[:-1] - start[1:]).max() < 1e-9 * scale, order
        if path.closed:
            assert np.abs(end[-1] - start[0]).max() < 1e-9 * scale, order


def test_an_open_path_rests_at_both_ends_and_is_held_afterwards(path):
    if path.closed:
        shifted = path.evaluate([-3.0 + 12.5, 100.0 - 12.5 * 8])
        assert np.abs(path.evaluate([-3.0, 100.0]) - shifted).max() < 1e-9
        return
    for order in AT_REST:
        start, end = ends(path, order)
        assert np.abs(start[0]).max() < 1e-12 and np.abs(end[-1]).max() < 1e-12
    after = path.evaluate([10.0, 11.0, 1e5])
    assert np.allclose(after[:, :2], POINTS[-1], atol=1e-12) and np.all(after[1:, 2:] == 0)
    assert np.allclose(path.evaluate([-5.0])[0, :2], POINTS[0]) and np.all(path.evaluate([-5.0])[0, 2:] == 0)


def test_no_perturbation_that_keeps_the_constraints_lowers_the_cost(path):
    times = path.knots
    points = np.vstack([POINTS, POINTS[:1]]) if path.closed else POINTS
    Q, A, b = kkt_system(points, times, path.closed)
    h = np.diff(times)
    # the solution in the normalised coefficients, and the null space of the constraints
    powers = h[:, None, None] ** np.arange(8)[None, :, None]
    normalised = np.transpose(path.coefficients, (0, 2, 1)) * powers
    a = normalised.reshape(-1, 2)
    assert np.abs(A @ a - b).max() < 1e-9
    null = scipy.linalg.null_space(A.toarray())
    assert null.shape[1] > 0
    Qd = Q.toarray()
    cost = np.einsum("ia,ij,ja->", a, Qd, a)
    assert cost == pytest.approx(snap_cost(path), rel=1e-9)
    rng = np.random.default_rng(0)
    for scale in (1e-6, 1e-3, 1.0):
        delta = null @ rng.standard_normal((null.shape[1], 2)) * scale
        assert np.abs(A @ (a + delta) - b).max() < 1e-8
        assert np.einsum("ia,ij,ja->", a + delta, Qd, a + delta) >= cost * (1 - 1e-12)
    gradient = 2 * Qd @ a  # stationarity: the gradient lies in the row space of A
    assert np.abs(null.T @ gradient).max() < 1e-9 * max(1.0, np.abs(gradient).max())


SQUARE = np.array([[0.0, 0.0], [1.5, 0.0], [1.5, 1.5], [0.0, 1.5]])
SQUARE_TIMES = np.array([0.0, 5.0, 10.0, 15.0, 20.0])


def test_stopped_corners_rest_and_keep_the_square():
    """Stops at every corner: velocity, acceleration and jerk zero at each knot from both
    sides, so each leg is the rest-to-rest degree-7 polynomial, a straight segment (its
    midpoint on the edge to 1e-12); without stops the loop cuts the corners (velocity
    at a corner ≈ 0.3 m/s, the midpoints off the edges)."""
    stopped = minimum_snap(SQUARE, SQUARE_TIMES, closed=True, stops=(True,) * 4)
    for order in AT_REST:
        start, end = ends(stopped, order)
        assert np.abs(start).max() < 1e-12 and np.abs(end).max() < 1e-12, order
    middles = stopped.evaluate(SQUARE_TIMES[:-1] + 2.5)[:, :2]
    edges = (SQUARE + np.roll(SQUARE, -1, axis=0)) / 2
    assert np.abs(middles - edges).max() < 1e-12
    round_ = minimum_snap(SQUARE, SQUARE_TIMES, closed=True)
    assert np.hypot(*round_.evaluate([5.0])[0, 2:4]) > 0.2
    assert np.abs(round_.evaluate(SQUARE_TIMES[:-1] + 2.5)[:, :2] - edges).max() > 0.01


def test_one_stop_keeps_the_rest_of_the_path_smooth():
    """A stop at one interior point of an open path: at rest there; at the other interior
    knots every derivative to the fourth is still continuous."""
    stops = (False, False, True, False, False, False)
    path = minimum_snap(POINTS, TIMES, stops=stops)
    for order in AT_REST:
        start, end = ends(path, order)
        assert np.abs(end[1]).max() < 1e-12 and np.abs(start[2]).max() < 1e-12
    for order in C4:
        start, end = ends(path, order)
        scale = max(np.abs(start).max(), 1.0)
        for knot in (0, 2, 3):  # between pieces k and k + 1
            assert np.abs(end[knot] - start[knot + 1]).max() < 1e-9 * scale, (order, knot)
    assert np.abs(path.evaluate(path.knots)[:, :2] - POINTS).max() < 1e-9


@pytest.mark.parametrize("stop, message", [
    ("[true, true]", "must have one entry (true or false) for each of the 4 points"),
    ("[1, 0, 1, 0]", "each true or false"), ("true", "each true or false")])
def test_a_bad_stop_is_refused_in_one_line(tmp_path, design_text, capsys, stop, message):
    from hovercraft_codegen.cli import main

    square = ('[reference]\nkind = "waypoints"\npoints = [[0.0, 0.0], [1.5, 0.0], [1.5, 1.5], '
              f'[0.0, 1.5]]\nspeed = 0.3\nclosed = true\nstop = {stop}\n')
    assert main(["verify", str(reference_file(tmp_path, design_text, square))]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "[reference] stop" in err


def test_one_piece_and_speed_times():
    from hovercraft_codegen.design import WaypointsReference

    single = minimum_snap(POINTS[:2], TIMES[:2])
    assert single.coefficients.shape == (1, 2, 8)
    ref = WaypointsReference("waypoints", ((0.0, 0.0), (3.0, 4.0), (3.0, 0.0)), speed=2.0, closed=True)
    assert np.allclose(waypoint_times(ref), [0.0, 2.5, 4.5, 6.0])


# --- through the command line --------------------------------------------------------

def reference_file(tmp_path, design_text: str, reference: str):
    head, tail = design_text.split("[reference]")
    rest = tail.split("\n[", 1)[1]
    path = tmp_path / "d.toml"
    path.write_text(head + reference + "\n[" + rest)
    return path


@pytest.mark.parametrize("command", ["verify", "generate", "simulate", "tune", "compare"])
def test_every_command_refuses_an_injected_expression_with_exit_2(command, design_text, tmp_path,
                                                                   capsys):
    from hovercraft_codegen.cli import main

    path = reference_file(tmp_path, design_text, '[reference]\nkind = "expression"\n'
                          'x = "__import__(\'os\').system(\'touch pwned\')"\ny = "0"\n')
    out = tmp_path / "out"
    extra = ["--out", str(out)] if command in ("generate", "simulate", "tune") else []
    assert main([command, str(path), *extra]) == 2
    err = capsys.readouterr().err
    assert "unknown name '__import__' at column 1" in err and "Traceback" not in err
    assert err.count("\n") == 1 and not out.exists() and not (tmp_path / "pwned").exists()


def test_verify_flags_a_path_the_limits_cannot_fly(design_text, tmp_path, capsys):
    """A figure-eight at 3 and 6 rad/s needs about 19 m/s², some 10 N of thrust for 0.5 kg:
    verify exits 1 with the thrust check failing."""
    import json

    from hovercraft_codegen.cli import main

    path = reference_file(tmp_path, design_text, '[reference]\nkind = "lissajous"\n'
                          "amplitude = [1.0, 0.5]\nfrequency = [3.0, 6.0]\n")
    assert main(["verify", str(path), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    checks = {c["name"]: c for c in report["checks"]}
    assert not checks["reference.thrust"]["passed"] and not checks["reference.torque"]["passed"]
    assert report["reference"]["peak_acceleration"] > 18.0  # ‖(9 sin 3t, 18 sin 6t)‖
    assert report["reference"]["thrust_range"][1] > 2.0
