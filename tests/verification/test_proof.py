"""`verify --prove`: the closed tick in ball arithmetic against CasADi, the hover and a
periodic flight proved (their enclosures against the certificate's floating-point
figures), and the proof refusing where it must: a lost loop, a wrong metric, a box too
large, a quasi-periodic torus it does not enclose, python-flint missing."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("flint")

from hovercraft_codegen.cli import main  # noqa: E402
from hovercraft_codegen.design import load_design  # noqa: E402
from hovercraft_codegen.verification import proof  # noqa: E402
from hovercraft_codegen.verification.analysed_loops import fly  # noqa: E402
from hovercraft_codegen.verification.proof.balls import balls, closed_tick, precision  # noqa: E402
from hovercraft_codegen.verification.proof.hover import FREE, mirrored  # noqa: E402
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
    multiplier = nominal_outcome(design).multipliers[0]
    assert multiplier <= lap["multiplier_bound"] < multiplier + 0.05
    assert "unique periodic flight" in result.steps[-1].statement


def test_the_lost_euler_loop_at_30_hz_is_refused(design):
    slow = design.replace(loop={"rate_hz": 30.0, "discretisation": "euler"})
    result = proof.prove(slow)
    assert not result.proved and result.verdict.startswith("not proved: steady flight: the flight is lost")
    assert "unstable" not in result.verdict


def test_the_quasi_periodic_torus_is_fitted_and_said_not_proved(design):
    """The paper's ellipse at 45 Hz: the torus fits its flight, one lap's tube is proved
    with a rate ρ just above the certificate's exponent, the torus's tube is not built."""
    result = proof.prove(design)
    fit, horizon, torus = result.steps
    assert fit.name == "torus fit" and fit.figures["float_defect"] < 1e-6
    assert fit.figures["ticks_per_lap"] == pytest.approx(282.74, abs=0.01)
    assert horizon.proved and horizon.figures["cells"] == result.cells == 283
    rate = math.log(horizon.figures["rho"]) * design.loop.rate_hz
    assert nominal_outcome(design).exponent < rate < 0.9 * nominal_outcome(design).exponent
    assert horizon.figures["float_norm_max"] < horizon.figures["rho"] < 1
    assert result.verdict.startswith("not proved: torus tube:") and "unstable" not in result.verdict


def test_prove_without_python_flint_is_unusable_input(monkeypatch, capsys):
    monkeypatch.setattr(proof, "available", lambda: False)
    assert main(["verify", str(EXAMPLES / "point.toml"), "--prove", "--flights", "none"]) == 2
    assert "pip install '.[prove]'" in capsys.readouterr().err
