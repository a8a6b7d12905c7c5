"""One truth across the verdicts: the steady flight found by shooting and classified, the
scenarios flown by `verify` as `simulate` flies them, and `generate` saying what `verify`
found."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hovercraft_codegen.cli import main
from hovercraft_codegen.design import parse_design
from hovercraft_codegen.simulation.sim import simulate
from hovercraft_codegen.verification import sampled, steady
from hovercraft_codegen.verification.sampled import certify_sampled, nominal_outcome
from hovercraft_codegen.verification.shooting import periodic_flight
from hovercraft_codegen.verification.steady import LOST, STABLE, Outcome

# a closed lap of six waypoints, 32 s = 1440 ticks at 45 Hz, with slow gains: its steady
# flight of one lap is unstable (a flip), and it flies the periodic flight of two laps
SIX_WAYPOINTS = """
[controller]
k1 = 0.388
k2 = 0.597
k3 = 2.395
delta = [-0.15, 0.0]

[observer]
sigma_v = 29.66
sigma_omega = 5.0
zeta_v = 0.333
zeta_omega = 0.749

[reference]
kind = "waypoints"
points = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [-0.5, 0.5]]
times = [0.0, 5.0, 11.0, 16.0, 21.0, 26.0, 32.0]
closed = true
"""


def _design(base: Path, extra: str, name: str, drop: tuple[str, ...] = ()):
    data = tomllib.loads(base.read_text()) | tomllib.loads(extra)
    for section in drop:
        data.pop(section)
    return parse_design(data, name)


@pytest.fixture(scope="module")
def six(design_path):
    return _design(design_path, SIX_WAYPOINTS, "six_waypoints.toml")


# --- shooting, against a map whose fixed point and multipliers are known ------------------

def test_shooting_finds_the_fixed_point_and_multipliers_of_an_affine_lap():
    """x ↦ A x + b, the second component a heading that gains 2π per lap: the fixed point is
    (I − A)⁻¹ b up to that turn, the multipliers eig(A)."""
    A = np.array([[0.5, 0.2, 0.0], [0.0, -0.9, 0.1], [0.1, 0.0, 0.3]])
    b = np.array([1.0, 0.5, -2.0])
    turn = np.array([0.0, 2 * math.pi, 0.0])

    def lap(x):
        return A @ x + b + turn, np.zeros((3, 1)), A

    orbit = periodic_flight(lap, np.zeros(3), headings=[1])
    expected = np.linalg.solve(np.eye(3) - A, b)
    assert orbit is not None and np.allclose(orbit.state, expected, atol=1e-12)
    assert np.allclose(sorted(np.abs(orbit.multipliers)), sorted(np.abs(np.linalg.eigvals(A))))
    assert orbit.radius == pytest.approx(np.abs(np.linalg.eigvals(A)).max()) and orbit.stable


def test_stability_of_a_periodic_flight_is_decided_at_a_multiplier_of_one():
    for radius, stable in ((1 - 1e-9, True), (1 + 1e-9, False)):
        A = np.diag([radius, 0.5])
        orbit = periodic_flight(lambda x, A=A: (A @ x, np.zeros((3, 1)), A), np.full(2, 0.1), [])
        assert orbit is not None and orbit.radius == pytest.approx(radius, abs=1e-15)
        assert orbit.stable is stable


def test_shooting_gives_up_on_a_map_without_a_fixed_point():
    assert periodic_flight(lambda x: (x + 1.0, np.zeros((3, 1)), np.eye(2)), np.zeros(2), []) is None


# --- the six-waypoint lap: a flip, and the flight of two laps ----------------------------

def test_the_six_waypoint_lap_flies_a_periodic_flight_of_two_laps(six):
    """`verify` read 'the flight never reaches a steady state' and called it unstable; the
    lap RMS of `simulate`'s own long flight alternates, two values repeating exactly, and
    shooting finds that flight: two laps, stable, beside the unstable one-lap flight."""
    outcome = nominal_outcome(six)
    assert outcome.kind == STABLE and outcome.stable and outcome.steady == "periodic"
    assert outcome.laps == 2 and outcome.measure == "floquet"
    assert "one reference period is unstable" in outcome.reason and "flip" in outcome.reason
    assert 0 < outcome.multipliers[0] < 0.5
    flight = simulate(six, duration=1600.0)
    assert flight.summary["verdict"] == "pass"
    z1, lap = flight.errors["z1"], 1440
    rms = np.array([np.sqrt(np.mean(z1[i:i + lap] ** 2)) for i in range(0, len(z1) - lap, lap)])
    steady = rms[-20:]
    assert np.abs(steady[2:] - steady[:-2]).max() < 1e-6     # period two laps
    assert np.abs(steady[1:] - steady[:-1]).min() > 1e-3     # not one
    # the Floquet exponent of two laps is the rate at which the flight comes to it
    assert outcome.exponent == pytest.approx(math.log(outcome.multipliers[0]) / 64.0)


@pytest.mark.parametrize("delay, kind, verdict", [(7, "bounded", "pass"), (12, LOST, "fail")])
def test_a_bounded_flight_is_kept_and_a_lost_one_is_not(design_path, delay, kind, verdict):
    """The six-waypoint lap with a measurement delay in its nominal scenario: at 7 samples
    neither the one-lap nor the two-lap flight attracts, and the flight stays bounded
    (kept: `simulate` passes it); at 12 it is lost in both."""
    late = _design(design_path, SIX_WAYPOINTS + f"[scenario.nominal]\ndelay = {delay}\n",
                   "six_late.toml")
    outcome = nominal_outcome(late)
    assert outcome.kind == kind and outcome.stable is (kind != LOST)
    if kind == "bounded":
        assert not outcome.locally_stable and outcome.exponent >= 0
        assert "bounded flight that does not settle" in outcome.reason
        assert 0 < outcome.peak_z1 < sampled.divergence_bound(late)
    assert simulate(late, duration=800.0).summary["verdict"] == verdict


def test_floquet_and_lyapunov_exponents_agree_on_a_stable_one_lap_flight(design_path):
    """The waypoint example's lap (28 s = 1260 ticks): the multipliers' exponent equals the
    leading Lyapunov exponent measured window by window along the flight."""
    design = _design(design_path.parent / "examples" / "waypoints.toml", "", "waypoints.toml")
    by_shooting = nominal_outcome(design)
    assert by_shooting.measure == "floquet" and by_shooting.laps == 1
    window = sampled.reference_period(design)
    flight = sampled._nominal_flight(design, "sampled", design.loop.period,
                                     sampled.parameters(design, design.loop.period,
                                                        sampled.sampled_observer(design, 45.0)))
    by_exponents = steady.classify_flight(flight, window, sampled.divergence_bound(design),
                                settle=sampled._settle_windows(design, window))
    assert by_exponents.measure == "lyapunov"
    assert by_shooting.exponent == pytest.approx(by_exponents.exponent, abs=1e-3)


# --- the classes and the saturation rule ----------------------------------------------

def test_a_flight_saturating_beyond_simulates_allowance_is_lost():
    flight = steady.AnalysedFlight("sampled", 8, np.zeros(1), 0.1, lambda t: t, np.zeros(3), 0.0,
                             (-1.0, 1.0, 0.1), 0.01)
    out = np.zeros((3, 1000))
    out[1, :10] = 1.001                      # 1.0 % clipped: allowed
    assert steady._steady_problem(flight, out, bound=1.0) is None
    out[2, 10] = -0.1001                     # 1.1 %: beyond
    assert "saturates without end" in steady._steady_problem(flight, out, bound=1.0)


def test_the_euler_observer_at_30_hz_stays_lost(design):
    """Lost in flight (the forward-Euler observer at 30 Hz, below its 31.3 Hz): still lost,
    never taken for a bounded flight."""
    slow = design.replace(loop={"rate_hz": 30.0, "discretisation": "euler"})
    outcome = nominal_outcome(slow)
    assert outcome.kind == LOST and not outcome.stable and "lost" in outcome.reason
    assert simulate(slow, duration=200.0).summary["verdict"] == "fail"


def test_only_a_lost_flight_fails_the_sampled_check():
    assert Outcome(STABLE, "").stable and Outcome("bounded", "").stable
    assert not Outcome(LOST, "").stable and not Outcome("unstable", "").stable
    assert not Outcome("bounded", "").locally_stable


def test_a_certified_design_whose_flights_are_lost_is_lost_in_the_certificate(design_path):
    """Gains that carry Theorem 3's certificate but saturate the thrust: the steady flight
    the certificate judges is the one `simulate` flies, so both say lost."""
    gains = "[controller]\nk1 = 2.0\nk2 = 4.0\nk3 = 50.0\ndelta = [-0.15, 0.0]\n" \
            "[observer]\nsigma_v = 30.0\nsigma_omega = 30.0\nzeta_v = 1.0\nzeta_omega = 1.0\n"
    design = _design(design_path, gains, "saturating.toml")
    assert nominal_outcome(design).kind == LOST
    assert simulate(design, duration=200.0).summary["verdict"] == "fail"


# --- verify flies the scenarios ----------------------------------------------------------

NOISY = "[controller]\nk1 = 2.0\nk2 = 2.0\nk3 = 10.0\ndelta = [-0.15, 0.0]\n" \
        "[observer]\nsigma_v = 100.0\nsigma_omega = 30.0\nzeta_v = 0.3\nzeta_omega = 1.0\n"


def test_verify_fails_the_noise_saturated_example_through_its_flight(tmp_path, design_path, capsys):
    """The example whose nominal flight is within limits but whose experiment flight
    saturates (the measurement noise through σ_v = 100): verify exit 1 on that flight."""
    path = tmp_path / "noisy.toml"
    path.write_text(design_path.read_text().replace("k2 = 1.0", "k2 = 2.0")
                    .replace("k3 = 1.0", "k3 = 10.0").replace("sigma_v = 30.0", "sigma_v = 100.0")
                    .replace("zeta_v = 0.01", "zeta_v = 0.3")
                    .replace("zeta_omega = 0.002", "zeta_omega = 1.0"))
    assert main(["verify", str(path), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    experiment = report["flights"]["experiment"]
    assert experiment["verdict"] == "fail" and experiment["steady_saturated_fraction"] > 0.5
    assert any("saturated" in r for r in experiment["reasons"])
    checks = {c["name"]: c["passed"] for c in report["checks"]}
    assert checks["sampled.stable"] and checks["limits.within"] and not checks["flights.experiment"]
    assert checks["flights.nominal"]
    summary = simulate(path, scenario="experiment").summary
    assert summary["verdict"] == experiment["verdict"]
    assert summary["rmse_z1"] == experiment["rmse_z1"]


def test_verify_flies_only_what_it_is_asked(capsys):
    assert main(["verify", "--json", "--flights", "nominal"]) == 1  # Theorem 3 fails
    assert list(json.loads(capsys.readouterr().out)["flights"]) == ["nominal"]
    assert main(["verify", "--json", "--flights", "none"]) == 1
    assert json.loads(capsys.readouterr().out)["flights"] == {}
    with pytest.raises(SystemExit) as refused:
        main(["verify", "--flights", "some"])
    assert refused.value.code == 2 and "--flights" in capsys.readouterr().err


# --- generate and fmu say what verify found ----------------------------------------------

def test_generate_warns_of_a_lost_design_and_strict_refuses_it(tmp_path, design_path, capsys):
    tight = tmp_path / "tight.toml"
    tight.write_text(design_path.read_text().replace("thrust_max = 2.0", "thrust_max = 0.3"))
    out = tmp_path / "gen"
    assert main(["generate", str(tight), "--out", str(out), "--flights", "nominal"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hovercraft-codegen: warning: the design fails")
    for name in ("reference.thrust", "sampled.stable", "limits.within", "flights.nominal"):
        assert name in err[0]
    record = json.loads((out / "manifest.json").read_text())["verification"]
    assert record["verified"] is False and "flights.nominal" in record["failed_flying_checks"]
    assert "conditions.feasible" in record["failed_checks"]
    assert "conditions.feasible" not in record["failed_flying_checks"]  # a certificate, not a flight
    strict = tmp_path / "strict"
    assert main(["generate", str(tight), "--out", str(strict), "--flights", "nominal",
                 "--strict"]) == 1
    assert "nothing written" in capsys.readouterr().err and not strict.exists()
    assert main(["fmu", str(tight), "--out", str(tmp_path / "c.fmu"), "--flights", "nominal",
                 "--strict"]) == 1
    assert not (tmp_path / "c.fmu").exists()


def test_generate_of_a_design_that_flies_says_nothing(tmp_path, capsys, design_path):
    waypoints = design_path.parent / "examples" / "waypoints.toml"
    assert main(["generate", str(waypoints), "--out", str(tmp_path / "gen"),
                 "--flights", "nominal", "--strict"]) == 0
    assert capsys.readouterr().err == ""


# --- agreement: the certificate against long flights -------------------------------------

EXAMPLES = ("hovercraft.toml", "examples/ellipse.toml", "examples/expression.toml",
            "examples/lissajous.toml", "examples/point.toml", "examples/waypoints.toml")


@pytest.mark.slow
@pytest.mark.parametrize("name", EXAMPLES)
def test_the_certificate_agrees_with_a_long_flight_of_every_example(design_path, name):
    """Lost in the certificate ⇔ a long noise-free `simulate` fails, for every example
    design, as it is and at a loop rate that loses it (3 Hz)."""
    design = _design(design_path.parent / name, "", name)
    for variant in (design, design.replace(loop={"rate_hz": 3.0})):
        outcome = nominal_outcome(variant)
        flight = simulate(variant, duration=max(600.0, variant.simulation.duration))
        assert (outcome.kind == LOST) == (flight.summary["verdict"] == "fail"), \
            (name, variant.loop.rate_hz, outcome.reason, flight.summary["reasons"])


@pytest.mark.slow
def test_the_certificate_agrees_with_long_flights_of_30_eligible_tuned_designs(design):
    """A seeded sample of the tuner's candidates that pass its screen (certified, a stable
    sampled observer, their tuning flights pass; the sampled certificate is the one judged
    here): lost in the certificate ⇔ their long noise-free flight (every candidate in one
    batch, 600 s) fails."""
    from hovercraft_codegen.emit.kernels import tuning_parameters
    from hovercraft_codegen.simulation.sim import run
    from hovercraft_codegen.simulation.tracking import error_gains
    from hovercraft_codegen.tuning.search import CandidateBatch, candidate_design, evaluate, screened

    free = ["k1", "k2", "k3", "sigma_v", "sigma_omega", "zeta_v", "zeta_omega"]
    eligible = [c for c in evaluate(design, screened(design, free, 600, seed=21)) if c.screened][:30]
    assert len(eligible) == 30
    rows = [candidate_design(design, c.gains) for c in eligible]
    batch = CandidateBatch(design, np.array([tuning_parameters(d) for d in rows]))
    flights = run(design, design.scenario("nominal"), batch, 600.0, len(rows), 0, randomize=False,
                  gains=np.array([error_gains(d) for d in rows]), loop=batch.loop).summary
    for row, verdict in zip(rows, flights["verdict_runs"]):
        outcome = nominal_outcome(row)
        assert (outcome.kind == LOST) == (verdict == "fail"), (row.controller, outcome.reason)


def test_margins_of_the_certificate_hold_in_simulate(six):
    """The six-waypoint lap's delay margin (local stability kept: 5 samples), as `simulate`
    flies its nominal flight: at the margin it passes; at 12 samples it is lost (between,
    the flight stays bounded without being the same steady flight)."""
    from hovercraft_codegen.design import Scenario

    d = certify_sampled(six).delay_margin_samples
    assert d is not None and 1 <= d < 12
    for delay, verdict in ((d, "pass"), (12, "fail")):
        late = six.replace(scenarios=(*six.scenarios, Scenario(name="late", delay=delay)))
        assert simulate(late, scenario="late").summary["verdict"] == verdict, delay


# --- the verdict's threshold, exponent < 0, against a linear flight of known exponents ----
# (the compiled loops' flights sit far from it; a real one near it, the plant mass ratio
# 0.12 of issue 27, has +0.0149 /s). The flight x ↦ A x, A = diag(e^{λ h}), flies with its
# ‖z1‖ held at 0.1 m (settled at once); its exponents are the λ, its window product's
# multipliers e^{λ window}: a literal, not the module's.

class _LinearFlight:
    """The part of AnalysedFlight that classify_flight uses, for x ↦ A x."""

    def __init__(self, rates: list[float], h: float = 0.05):
        self.h, self.t, self.allowed_saturation = h, 0.0, 1.0
        self.A = np.diag(np.exp(np.array(rates) * h))
        self.s = np.full(len(rates), 0.01)

    @property
    def size(self) -> int:
        return len(self.s)

    def _outputs(self, ticks: int) -> np.ndarray:
        return np.vstack([np.full(ticks, 0.1), np.zeros(ticks), np.zeros(ticks)])

    def window(self, ticks: int, kind: str = "tick", frame=None):
        logs = []
        for _ in range(ticks):
            self.s = self.A @ self.s
            if kind == "product":
                frame = self.A @ frame
            elif kind == "tangent":
                frame, r = np.linalg.qr(self.A @ frame)
                logs.append(np.log(np.abs(np.diag(r))))
        self.t += ticks * self.h
        return self._outputs(ticks), frame, np.array(logs).T if kind == "tangent" else None

    def lap_map(self, ticks: int):
        power = np.linalg.matrix_power(self.A, ticks)
        return lambda x: (power @ x, self._outputs(ticks), power)

    def saturated(self, out: np.ndarray) -> float:
        return 0.0

    def neutral(self):
        return None


def _linear_outcome(lead: float, **options) -> Outcome:
    flight = _LinearFlight([lead, *np.linspace(-1.0, -2.0, 14)])
    return steady.classify_flight(flight, 1.0, 10.0, settle=(3, 6), **options)


@pytest.mark.parametrize("lead, kind", [(-0.01, STABLE), (0.01, "unstable")])
def test_the_quick_test_of_the_margin_searches_decides_at_an_exponent_of_zero(lead, kind):
    outcome = _linear_outcome(lead, quick=True)
    assert outcome.kind == kind
    assert outcome.exponents[0] == pytest.approx(lead, abs=1e-9)


@pytest.mark.parametrize("lead, kind", [(-0.01, STABLE), (0.01, "unstable")])
def test_the_quick_test_of_a_periodic_flight_decides_at_a_multiplier_of_one(lead, kind):
    """A lap of 20 ticks (1 s): the lap map's spectral radius e^{λ}, just below or above 1."""
    assert _linear_outcome(lead, quick=True, lap=20).kind == kind


@pytest.mark.parametrize("lead, kind", [(-0.01, STABLE), (0.01, steady.BOUNDED)])
def test_the_verdict_of_a_flight_decides_at_an_exponent_of_zero(lead, kind):
    """Not negative: not locally stable; it stays within the bound, so bounded (kept)."""
    outcome = _linear_outcome(lead)
    assert outcome.kind == kind and outcome.locally_stable is (lead < 0)
    assert outcome.exponents[0] == pytest.approx(lead, abs=1e-6) and outcome.converged


@pytest.mark.parametrize("lead, kind", [(-0.01, STABLE), (0.01, steady.BOUNDED)])
def test_the_verdict_of_a_periodic_flight_decides_at_a_multiplier_of_one(lead, kind):
    outcome = _linear_outcome(lead, lap=20)
    assert outcome.kind == kind
    assert outcome.exponents[0] == pytest.approx(lead, abs=1e-6)


@pytest.mark.parametrize("h, window, count, ticks", [
    (0.3, 1.0, 4, [3, 4, 3, 3]),     # ends at round(j window / h): 3, 7, 10, 13
    (2.0, 1.0, 3, [1, 1, 1]),        # at least one tick a window
    (0.1, 1.0, 2, [10, 10])])
def test_windows_end_at_whole_ticks_of_the_reference(h, window, count, ticks):
    assert steady._boundaries(h, window, count).tolist() == ticks


def test_the_steady_commands_and_saturation_of_a_flight():
    flight = _LinearFlight([-1.0])
    flight.allowed_saturation, flight.saturated = 0.25, lambda out: float(np.mean(out[1] > 1.0))
    out = np.array([[0.1, 0.3, 0.2, 0.1], [-0.5, 1.0, 0.2, 0.7], [0.1, -0.4, 0.3, 0.0]])
    assert steady._commands(flight, out) == dict(
        peak_thrust=1.0, peak_torque=0.4, thrust_range=(-0.5, 1.0), peak_z1=0.3,
        saturated_fraction=0.0)
    assert steady._steady_problem(flight, out, 0.3) is None
    assert steady._steady_problem(flight, out, 0.3 - 1e-9).startswith("‖z1‖ reaches")
    out[1, :1] = 1.5  # one tick of four clipped: the allowance, not beyond it
    assert steady._steady_problem(flight, out, 1.0) is None
    out[1, :2] = 1.5
    assert steady._steady_problem(flight, out, 1.0) == (
        "it saturates without end: 50.0% of the steady ticks clipped (allowed 25.0%)")
