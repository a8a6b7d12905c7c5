"""`verify --prove`: the closed tick in ball arithmetic against CasADi, the hover and a
periodic flight proved (their enclosures against the certificate's floating-point
figures), cells of the quasi-periodic torus proved, and the proof refusing where it must:
a lost loop, a wrong metric, a box or tube too large or too small, an undecided wrap,
python-flint missing; the Taylor forms the torus's cells stand on against CasADi's
derivatives and literal forms."""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp

pytest.importorskip("flint")
from flint import arb, arb_mat, arb_series  # noqa: E402

from hovercraft_codegen.analysis.trajectory import reference_trajectory  # noqa: E402
from hovercraft_codegen.cli import main  # noqa: E402
from hovercraft_codegen.design import load_design  # noqa: E402
from hovercraft_codegen.verification import proof  # noqa: E402
from hovercraft_codegen.verification.analysed_loops import fly  # noqa: E402
from hovercraft_codegen.verification.proof import graph, taylor, torus  # noqa: E402
from hovercraft_codegen.verification.proof import phase as phase_module  # noqa: E402
from hovercraft_codegen.verification.proof.balls import (  # noqa: E402
    Undecided,
    balls,
    closed_tick,
    compile_balls,
    precision,
    terms,
)
from hovercraft_codegen.verification.proof.hover import FREE, mirrored  # noqa: E402
from hovercraft_codegen.verification.proof.phase import phase_tick  # noqa: E402
from hovercraft_codegen.verification.sampled import nominal_flight, nominal_outcome  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "design" / "examples"


@pytest.fixture(scope="module")
def point():
    return load_design(EXAMPLES / "point.toml")


@pytest.fixture(scope="module")
def hover(point):
    return proof.prove(point)


def _state(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = np.array([0.6, -0.2, 0.1, -0.05, 0.3, 0.2, 0.62, -0.25, 0.1, 0.0, 0.02, -0.01, 0.31, 0.2, 0.1])
    return x + 0.05 * rng.standard_normal(15)


def test_the_ball_tick_is_the_certificates_tick(point):
    """At a point, the ball tick's midpoint is CasADi's double tick (the same SX walked),
    and the compiled loop `verify` flies gives the same state."""
    flight = nominal_flight(point)
    tick, x = closed_tick(point.simulation.substeps), _state(1)
    r = np.append(flight.r(np.array([0.0]))[0], 0.0)
    with precision(128):
        ball = tick.value(balls(x), balls(r), balls(flight.params))[0]
    mid = np.array([float(v.mid()) for v in ball])
    assert max(float(v.rad()) for v in ball) < 1e-30
    assert np.allclose(mid, tick.floats(x, r, flight.params)[0], rtol=0, atol=1e-14)
    assert np.allclose(mid, fly(point.simulation.substeps, "sampled", x, r[None, :8], flight.params)[0],
                       rtol=0, atol=1e-13)


def test_the_hover_loop_is_mirror_symmetric(point):
    """The hover's argument: the tick commutes with the mirror about the point's x line."""
    flight = nominal_flight(point)
    tick, x = closed_tick(point.simulation.substeps), _state(2)
    r = np.append(flight.r(np.array([0.0]))[0], 0.0)
    image = tick.floats(mirrored(x, r[1]), r, flight.params)[0]
    assert np.allclose(image, mirrored(tick.floats(x, r, flight.params)[0], r[1]), atol=1e-13)


def test_the_hover_is_proved(hover, point):
    """Fixed point, neutral pair, transverse ρ: the bound on the exponent lies just above
    the exponent of the compiled loop's own Jacobian at the fixed point (independent)."""
    assert hover.proved and hover.verdict == "proved"
    assert [s.name for s in hover.steps] == ["fixed point", "neutral pair", "transverse contraction"]
    fixed, neutral, transverse = (s.figures for s in hover.steps)
    assert fixed["enclosure_radius"] < 1e-30 and neutral["distance_to_one"] < 1e-12
    x = np.zeros(15)
    x[1] = x[7] = point.reference.position[1]
    x[list(FREE)] = list(fixed["midpoint"].values())
    flight = nominal_flight(point)
    r = flight.r(np.array([0.0]))
    jacobian = fly(point.simulation.substeps, "sampled", x, r, flight.params, "product", np.eye(15))[2]
    moduli = np.sort(np.abs(np.linalg.eigvals(jacobian)))[::-1]
    assert moduli[1] == pytest.approx(1.0, abs=1e-6)  # the neutral pair
    exponent = math.log(moduli[2]) / flight.h
    assert exponent <= transverse["exponent_upper_per_s"] < exponent + 1e-4
    assert transverse["exponent_upper_per_s"] == pytest.approx(-0.019993, abs=1e-5)  # the issue's


def test_the_proof_is_deterministic(hover, point):
    again = proof.prove(point).as_dict()
    assert {k: v for k, v in again.items() if k != "seconds"} == \
        {k: v for k, v in hover.as_dict().items() if k != "seconds"}


def test_a_wrong_metric_or_a_box_too_large_is_not_proved(point):
    wrong = proof.prove(point, metric=np.eye(13))
    assert not wrong.proved and wrong.verdict.startswith("not proved: transverse contraction: ρ²P")
    large = proof.prove(point, box=1.0)
    assert large.verdict.startswith("not proved: fixed point: branch") and "thrust" in large.verdict


def test_a_periodic_flight_is_proved():
    """The waypoint lap (28 s = 1260 ticks): tube and lap map proved; the certificate's
    own multiplier (shooting, floating point) lies below the proved bound ρᴺ."""
    design = load_design(EXAMPLES / "waypoints.toml")
    result = proof.prove(design)
    assert result.proved, result.verdict
    lap = result.steps[-1].figures
    assert result.cells == 1260 and lap["cells"] == 1260
    assert result.box.endswith(", proved at 1e-10")  # the first radius tried
    multiplier = nominal_outcome(design).multipliers[0]
    assert multiplier <= lap["multiplier_bound"] < multiplier + 0.05
    assert "unique periodic flight" in result.steps[-1].statement


def test_the_lost_euler_loop_at_30_hz_is_refused(design):
    slow = design.replace(loop={"rate_hz": 30.0, "discretisation": "euler"})
    result = proof.prove(slow)
    assert not result.proved and result.verdict.startswith("not proved: steady flight: the flight is lost")
    assert "unstable" not in result.verdict


WRAP_CELL = 0  # of 256: the headings ψ, ψ̂ cross ±π at φ ≈ 0.01929 on the paper's ellipse


@pytest.fixture(scope="module")
def ellipse_torus(design):
    """The paper's ellipse: its steady flight, torus refined and metric field (floats)."""
    flight = nominal_flight(design)
    flight.window(int(round(design.simulation.steady_from / flight.h)))
    tick = closed_tick(design.simulation.substeps)
    fitted, residual = torus.refine(tick, flight, torus.fit_torus(flight, 2 * math.pi))
    return flight, tick, fitted, residual, torus.metric_field(tick, flight, fitted, graph.RHO_METRIC)


def _cells(design, parts, cells, settings=None, phase=None, field=None):
    flight, _, fitted, _, metric = parts
    settings = settings or graph.Cover(graph.CELLS, graph.RADIUS, graph.RHO)
    with precision(128):
        return graph.cover(phase or phase_tick(design), fitted, flight.params, field or metric,
                           settings, only=cells)


def test_the_torus_is_refined_below_double_precisions_fit(ellipse_torus, design):
    """Collocation brings the one-tick defect from the flight's fit (5e-9) to 1e-11 or below,
    measured by the compiled loop (independent of the ball code) at phases off the grid."""
    flight, _, fitted, residual, _ = ellipse_torus
    assert residual < 1e-11
    for phase in (0.1234, 2.5, 5.9):
        x = fitted.at(np.array([phase]))
        row = flight.r(np.array([phase]))  # ω = 1 rad/s: t = φ
        nxt = fly(design.simulation.substeps, "sampled", x[0], row, flight.params)[0]
        gap = nxt - fitted.at(np.array([phase + flight.h]))[0]
        gap[[4, 12]] = np.remainder(gap[[4, 12]] + math.pi, 2 * math.pi) - math.pi
        assert np.abs(gap).max() < 1e-10


def test_the_phase_functions_taylor_coefficients_are_casadis_derivatives(ellipse_torus, design):
    """The series walk's coefficients of d and ∂F/∂x at a phase are CasADi's forward
    derivatives of the same function in floating point (f′ and f″/2), off the torus too."""
    flight, _, fitted, _, _ = ellipse_torus
    phase, phi = phase_tick(design), ca.SX.sym("phi")
    offset = np.linspace(-1e-3, 1e-3, 15)
    rest = np.concatenate([flight.params, [fitted.step], offset])
    outputs = phase.floats(phi, fitted.vector(), rest)
    values = ca.vertcat(outputs[2], outputs[3])
    first = ca.jacobian(values, phi)
    function = ca.Function("f", [phi], [values, first, ca.jacobian(first, phi) / 2])
    expected = [np.array(v).ravel() for v in function(0.7)]
    with precision(128):
        d, j = phase.taylor(arb(0.7), balls(fitted.vector()), balls(rest[:-15]), balls(offset), 3)
    found = np.array([[float(c.mid()) for c in entry] for entry in d + j])
    for k in range(3):
        assert np.allclose(found[:, k], expected[k], rtol=1e-9, atol=1e-12), k


def test_the_metrics_taylor_form_is_the_fields_value_and_slope(ellipse_torus):
    """The metric's form about a phase: its first two coefficients are the floating field's
    M(φ) and dM/dφ, its remainder over φ ± 0.01 encloses ½ M″ there (central differences)."""
    field = ellipse_torus[4]
    with precision(128):
        form = graph._Metric(field).form(arb(0.7), 0.01)
    values = [np.array([[float(v.mid()) for v in row] for row in m.tolist()]) for m in form]
    assert np.allclose(values[0], field.at(0.7), rtol=1e-12, atol=1e-9)
    assert np.allclose(values[1], field.at(0.7, 1), rtol=1e-12, atol=1e-9)
    step = 1e-3
    second = (field.at(0.7 + step, 1) - field.at(0.7 - step, 1)) / (4 * step)
    assert np.allclose(values[2], second, rtol=1e-4, atol=1e-3)
    third = form[3]
    inside = (field.at(0.705, 1) - 2 * field.at(0.7, 1) + field.at(0.695, 1)) / (6 * 0.005**2)
    assert all(third[i, j].contains(arb(float(inside[i, j]))) for i in range(15) for j in range(15))


def _scalar(*coefficients):
    return [arb_mat([[arb(v)]]) for v in coefficients]


@pytest.mark.parametrize("form, half, proved", [
    ((1, 0, -1.98), 0.5, True),    # 1 − c s² on |s| ≤ ½: proved iff 1 − c h² − c h² > 0, c < 2
    ((1, 0, -2.02), 0.5, False),
    ((1, 0, 0, 3.9), 0.5, True),   # 1 + a s³: slack ⌊3/2⌋ a h, proved iff 2 a h³ < 1, a < 4
    ((1, 0, 0, 4.1), 0.5, False),  # (its worse end is s = −h)
    ((-0.1, 0, 1.1), 1.0, False),  # positive at both ends, not between
])
def test_a_matrix_form_is_positive_on_its_interval_just_inside_its_bound(form, half, proved):
    """positive_on's bound, Q(±h) − h² Σ ⌊k/2⌋ h^(k−2) ‖Q_k‖ ≻ 0, at literal thresholds."""
    assert (taylor.positive_on(_scalar(*form), half) is None) == proved


def test_a_badly_scaled_definite_form_is_proved_after_its_congruence():
    """diag(1e4, 1) − s² diag(1e3, 0.1) on |s| ≤ 1 is definite (9000 and 0.9 at the ends).
    Unscaled, the s² term's norm (1000) would swamp the small entry; relative to Q_0 it is
    0.1 and the form is proved. At |s| ≤ 3.3 (1e4 − 1.089e4 < 0) it is refused."""
    diagonal = lambda a, b: arb_mat([[arb(a), arb(0)], [arb(0), arb(b)]])  # noqa: E731
    scaled = [diagonal(1e4, 1), diagonal(0, 0), diagonal(-1e3, -0.1)]
    assert taylor.positive_on(scaled, 1.0) is None
    assert taylor.positive_on(scaled, 3.3) is not None


def test_the_tube_box_holds_the_tubes_ball(ellipse_torus, design):
    """Over a cell, the box |δ_i| ≤ w holds every δ with ‖δ‖_M ≤ r: w ≥ r √(M⁻¹)_ii at the
    cell's centre and ends, M the floating field (the extreme δ along e_i reaches it)."""
    flight, _, fitted, _, field = ellipse_torus
    settings = graph.Cover(graph.CELLS, graph.RADIUS, graph.RHO)
    with precision(128):
        metric = graph._Metric(field)
        checker = graph._Checker(phase_tick(design), fitted, flight.params, metric, settings)
        half = math.pi / graph.CELLS
        box = checker.tube_box(metric.form(arb(1.0), half), half)
        small = torus.MetricField(np.zeros_like(field.coefficients))  # M = I/4: reach 2r
        small.coefficients[0, [i for i, (a, b) in enumerate(zip(*np.triu_indices(15))) if a == b]] = 0.25
        quarter = graph._Metric(small)
        small_box = checker.tube_box(quarter.form(arb(1.0), half), half)
    width = float(box[0].rad())
    for phase in (1.0 - half, 1.0, 1.0 + half):
        reach = graph.RADIUS * np.sqrt(np.diag(np.linalg.inv(field.at(phase))))
        assert np.all(width >= reach) and width < 2 * reach.max()
    assert 2 * graph.RADIUS <= float(small_box[0].rad()) < 3 * graph.RADIUS


def test_the_scalar_forms_arithmetic_on_literals():
    """Products, combinations, Horner's rule, a form's range (even powers in [0, h^k]) and
    the Frobenius bound, against values worked by hand."""
    mid = lambda values: [float(v.mid()) for v in values]  # noqa: E731
    assert mid(taylor.product([arb(1), arb(2)], [arb(3), arb(4)])) == [3, 10, 8]
    assert mid(taylor.combine(arb(2), [arb(1), arb(1)], arb(3), [arb(1)])) == [5, 2]
    assert float(taylor.at([arb(1), arb(2), arb(3)], arb(2)).mid()) == 17
    span = taylor.over([arb(1), arb(1), arb(1)], 0.5)  # 1 + s + s², |s| ≤ ½: [0.5, 1.75]
    assert span.contains(arb(0.5)) and span.contains(arb(1.75))
    low, high = float(span.mid() - span.rad()), float(span.mid() + span.rad())  # arb's radius: 30 bits
    assert 0.5 - 1e-8 <= low and high <= 1.75 + 1e-8
    norm = taylor.frobenius(arb_mat([[arb(3), arb(4)], [arb(0), arb(0, 1e-20)]]))
    assert 5 <= float(norm.mid()) < 5 + 1e-12
    assert phase_module.coefficients(arb(2), 3) == [arb(2), arb(0), arb(0)]


@pytest.mark.parametrize("frequencies, base", [
    ((sp.Rational(2, 5), sp.Rational(6, 5)), sp.Rational(2, 5)),
    ((sp.Rational(2, 3), sp.Rational(3, 4)), sp.Rational(1, 12)),
    ((sp.pi / 5, 2 * sp.pi / 5), sp.pi / 5),
    ((sp.Float(0.5), sp.Float(1.0)), sp.Rational(1, 2)),  # floats that are the rationals
    ((sp.Integer(1), sp.Rational(65, 64)), sp.Rational(1, 64)),  # the largest denominator
])
def test_the_base_frequency_is_exact(frequencies, base):
    """ω₀ of which every frequency is a whole multiple, exactly, floats taken as the
    rationals they are."""
    trajectory = type("T", (), {"exact_frequencies": frequencies})()
    assert phase_module.base_frequency(trajectory) == base


@pytest.mark.parametrize("frequencies, said", [
    ((sp.Float(0.4), sp.Float(1.2)), "(0.40000000000000002, 1.2, as the numbers the loop flies)"),
    ((sp.sqrt(2), sp.Integer(1)), "are in no whole ratio of denominator ≤ 64"),
    ((sp.Integer(1), sp.Rational(129, 128)), "are in no whole ratio of denominator ≤ 64"),
    ((), "not a formula of periodic functions of t"),
])
def test_frequencies_in_no_whole_ratio_are_refused(frequencies, said):
    """The doubles 0.4 and 1.2 are not in the ratio 3 (1.2 / 0.4 = 2.9999999999999996 in
    doubles); √2 : 1 is in none; 129/128 is past the denominator limit (65/64 is within)."""
    trajectory = type("T", (), {"exact_frequencies": frequencies})()
    assert said in phase_module.base_frequency(trajectory)


def test_the_expressions_reference_is_exactly_periodic_in_the_phase():
    """`design/examples/expression.toml` (0.4 and 1.2 rad/s): ω₀ = 2/5, every sine's and
    cosine's argument a whole multiple of φ, and the reference at φ + 2π is the reference at
    φ, exactly (SymPy)."""
    trajectory = reference_trajectory(load_design(EXAMPLES / "expression.toml"))
    base = phase_module.base_frequency(trajectory)
    assert base == sp.Rational(2, 5)
    expressions = phase_module.in_phase(trajectory.components[:8], base)
    phi = phase_module.PHI
    for e in expressions:
        for node in e.atoms(sp.sin, sp.cos):
            assert (node.args[0] / phi).is_Integer, node
        assert sp.simplify(e.subs(phi, phi + 2 * sp.pi) - e) == 0


def test_the_ball_compiler_decides_fmin_fmax_and_comparisons_over_series():
    """A literal SX function, fmin(x, 1) + fmax(x, 0) + (x < 0.5): on balls, on a Taylor
    series (the branch taken over the whole ball, its derivative the branch's), and
    undecided where the ball straddles a switch."""
    x, y, z = ca.SX.sym("x"), ca.SX.sym("y"), ca.SX.sym("z")
    f = ca.Function("f", [x, y, z], [ca.fmin(x, 1) + ca.fmax(x, 0) + (x < 0.5)])
    walk = compile_balls(f)
    value = lambda v: float(walk([v], [arb(0)], [arb(0)])[0][0].mid())  # noqa: E731
    assert value(arb(2.0)) == 1 + 2 + 0 and value(arb(0.25)) == 0.25 + 0.25 + 1
    assert value(arb(-1.0)) == -1 + 0 + 1
    with terms(2):
        series = walk([arb_series([arb(2.0, 0.1), 1])], [arb(0)], [arb(0)])[0][0]
    assert [float(c.mid()) for c in series.coeffs()] == [3.0, 1.0]  # 1 + x: slope 1
    for straddling in (arb(1.0, 0.1), arb(0.0, 0.1), arb(0.5, 0.1)):
        with pytest.raises(Undecided):
            walk([straddling], [arb(0)], [arb(0)])


def test_the_forms_remainders_enclose_the_derivatives_over_the_cell(ellipse_torus, design):
    """A cell's defect form's last coefficient holds d⁽⁸⁾/8! at the cell's centre and ends,
    and its Jacobian form's last coefficient J⁽³⁾/3! there (thin walks at those points)."""
    flight, _, fitted, _, field = ellipse_torus
    phase, half = phase_tick(design), math.pi / graph.CELLS
    settings = graph.Cover(graph.CELLS, graph.RADIUS, graph.RHO)
    with precision(128):
        checker = graph._Checker(phase, fitted, flight.params, graph._Metric(field), settings)
        zero = [arb(0)] * 15
        defect, jacobian = checker._forms(arb(2.0), half, zero)
        for at in (2.0 - half, 2.0, 2.0 + half):
            d, j = phase.taylor(arb(at), checker.torus, checker.rest, zero, graph.DEFECT_ORDER + 1)
            assert all(form[-1].contains(thin[graph.DEFECT_ORDER]) for form, thin in zip(defect, d))
            last = jacobian[-1]
            assert all(last[i, k].contains(j[i + 15 * k][graph.JACOBIAN_ORDER])
                       for i in range(15) for k in range(15))
        assert max(float(v[-1].rad()) for v in defect) > 0


def test_the_paper_ellipse_is_proved(design):
    """The whole torus of the paper's ellipse: every cell holds at its first check, the
    defect's bound below (1 − ρ) r, and the fibre exponent's bound is ln ρ / h."""
    result = proof.prove(design)
    assert result.proved, result.verdict
    fit, step = result.steps
    assert fit.figures["ticks_per_lap"] == pytest.approx(282.74, abs=0.01)
    figures = step.figures
    assert result.cells == figures["checks"] == figures["phase_cells"] == graph.CELLS
    assert 0 < figures["defect_bound"] <= (1 - graph.RHO) * graph.RADIUS
    assert figures["exponent_upper_per_s"] == pytest.approx(45 * math.log(graph.RHO), rel=1e-9)
    assert "a unique invariant torus in the tube" in step.statement


def test_the_torus_cells_need_the_wraps_taken_modulo_a_turn(ellipse_torus, design):
    """The cell where the headings wrap holds with the wraps taken modulo 2π and is
    undecided, and said so, when they are not."""
    assert _cells(design, ellipse_torus, [WRAP_CELL]).why == ""
    strict = _cells(design, ellipse_torus, [WRAP_CELL], phase=phase_tick(design, turns=False))
    assert "undecided" in strict.why and "floor" in strict.why


def test_a_wrong_metric_or_tube_fails_the_cells(ellipse_torus, design):
    """The identity metric, a tube too large for (b) and one too small for (a) (r = 1e-9:
    (1 − ρ) r = 3.4e-13 against a defect of 3e-12, below r itself) each fail on a cell,
    after its halvings, saying which check and where."""
    upper = np.zeros((2 * torus.METRIC_HARMONICS + 1, 120))
    upper[0, [i for i, (a, b) in enumerate(zip(*np.triu_indices(15))) if a == b]] = 1000.0
    wrong = _cells(design, ellipse_torus, [10], field=torus.MetricField(upper))
    assert "ρ²M − JᵀMJ ≻ 0 fails" in wrong.why and wrong.checked == graph.SPLITS + 1
    large = _cells(design, ellipse_torus, [10], graph.Cover(graph.CELLS, 1e-3, graph.RHO))
    assert "ρ²M − JᵀMJ ≻ 0 fails" in large.why
    small = _cells(design, ellipse_torus, [10], graph.Cover(graph.CELLS, 1e-9, graph.RHO))
    assert "the defect" in small.why and "exceeds (1 − ρ) r" in small.why


def test_a_cover_too_coarse_is_not_proved_and_says_where(ellipse_torus, design):
    """Eight cells: over the first, even halved three times, the torque's saturation is not
    decided; it says so, with the phase and the instruction."""
    coarse = _cells(design, ellipse_torus, [0], graph.Cover(8, graph.RADIUS, graph.RHO))
    assert coarse.why.startswith("phase ") and coarse.checked == graph.SPLITS + 1
    assert "undecided" in coarse.why and "torque_max" in coarse.why


def test_prove_without_python_flint_is_unusable_input(monkeypatch, capsys):
    monkeypatch.setattr(proof, "available", lambda: False)
    assert main(["verify", str(EXAMPLES / "point.toml"), "--prove", "--flights", "none"]) == 2
    assert "pip install '.[prove]'" in capsys.readouterr().err
