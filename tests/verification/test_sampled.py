"""The certificate of the loop that flies, checked against nonlinear flights: the lowest
stable rate and the delay margin it reports separate flights that are kept from flights
that are lost."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hovercraft_codegen.design import Scenario, load_design, parse_design
from hovercraft_codegen.emit.kernels import tuning_parameters
from hovercraft_codegen.simulation.sim import run
from hovercraft_codegen.tuning.search import CandidateBatch
from hovercraft_codegen.verification import sampled
from hovercraft_codegen.verification.sampled import certify_sampled, reference_period, reference_start

WIDE = {"thrust_min": -math.inf, "thrust_max": math.inf, "torque_max": math.inf}
DURATION = 200.0  # s; the verdict judges t ≥ 100 s


@pytest.fixture(scope="module")
def paper():
    return load_design("design/hovercraft.toml")


class _FromTheReference(CandidateBatch):
    """The design's step graph (with its saturation), its estimate started exact, as the
    certificate's nominal flight starts."""

    def __init__(self, design, velocity: np.ndarray):
        super().__init__(design, tuning_parameters(design)[None, :])
        self.velocity = velocity

    def init(self, p, psi, omega) -> np.ndarray:
        state = super().init(p, psi, omega)
        state[:, 2:4] = self.velocity
        return state


def _fly(design, *, delay: int = 0) -> dict:
    """The nominal flight from the reference's start, the simulator's RK4 plant."""
    x = reference_start(design)
    scenario = Scenario(name="on_reference", v0=tuple(x[2:4]), psi0=float(x[4]),
                        omega0=float(x[5]), delay=delay)
    ctrl = _FromTheReference(design, x[2:4])
    return run(design, scenario, ctrl, DURATION, 1, 0, randomize=False).summary


@pytest.fixture(scope="module")
def paper_cert(paper):
    return certify_sampled(paper)


@pytest.fixture(scope="module", params=["exact", "euler"])
def wide(request, paper):
    design = paper.replace(limits=WIDE, loop={"discretisation": request.param})
    return design, certify_sampled(design)


def test_the_lowest_stable_rate_separates_lost_from_kept_flights(wide):
    design, cert = wide
    assert cert.stable and cert.min_rate_hz is not None and cert.min_rate_hz < design.loop.rate_hz
    slow = _fly(design.replace(loop={"rate_hz": 0.8 * cert.min_rate_hz}))
    fast = _fly(design.replace(loop={"rate_hz": 1.25 * cert.min_rate_hz}))
    assert slow["verdict"] == "fail" and slow["reasons"]
    assert fast["verdict"] == "pass", fast["reasons"]


def test_the_delay_margin_separates_lost_from_kept_flights(paper, paper_cert):
    d = paper_cert.delay_margin_samples
    assert d is not None and d >= 1
    assert _fly(paper, delay=d)["verdict"] == "pass"
    assert _fly(paper, delay=d + 3)["verdict"] == "fail"


def test_paper_design_is_locally_stable_and_the_exponent_matches_continuous_time(paper, paper_cert):
    cert = paper_cert
    assert cert.stable and cert.nominal.converged
    # the slowest mode is the f̂_ω observer's: σ_ω(-1 + (1-ζ_ω)^⅓) per second
    slow = paper.observer.sigma_omega * (-1 + (1 - paper.observer.zeta_omega) ** (1 / 3))
    assert cert.nominal.exponent == pytest.approx(slow, abs=1e-3)
    assert cert.continuous.exponent == pytest.approx(slow, abs=1e-3)
    low, high = cert.mass_margin
    assert low < 1 < high
    assert 0 < cert.nominal.peak_thrust < paper.limits.thrust_max


def test_an_unstable_rate_is_reported_unstable(paper):
    cert = certify_sampled(paper.replace(loop={"rate_hz": 3.0}))
    assert not cert.stable and not cert.nominal.exponents
    assert "lost" in cert.nominal.reason or "steady" in cert.nominal.reason


def test_reference_period():
    design = load_design("design/hovercraft.toml")
    assert reference_period(design) == pytest.approx(2 * np.pi)
    assert reference_period(design.replace(reference={"ry": 2.0})) == pytest.approx(2 * np.pi)
    assert reference_period(design.replace(reference={"ry": np.sqrt(2)})) is None


def test_verify_reports_the_loop_that_flies(capsys):
    import json

    from hovercraft_codegen.cli import main

    assert main(["verify", "--json"]) == 1  # Theorem 3 fails; the loop that flies holds
    data = json.loads(capsys.readouterr().out)
    s, lim = data["sampled"], data["limits"]
    assert s["stable"] is True and s["exponent_per_s"] < 0 and s["continuous_exponent_per_s"] < 0
    assert 0 < s["min_rate_hz"] < 45 and s["delay_margin_samples"] >= 1
    assert len(s["mass_margin"]) == 2 and len(s["inertia_margin"]) == 2
    assert lim["within"] is True and 0 < lim["peak_thrust"] <= 2 and 0 < lim["peak_torque"] <= 0.2
    checks = {c["name"]: c["passed"] for c in data["checks"]}
    assert checks["sampled.stable"] and checks["limits.within"]
    assert "no sampling, no saturation" in data["conditions"]["assumes"]


def test_verify_fails_a_loop_that_is_lost_or_outside_its_limits(tmp_path, design_text, capsys):
    import json

    from hovercraft_codegen.cli import main

    slow = tmp_path / "slow.toml"
    slow.write_text(design_text.replace("rate_hz = 45.0", "rate_hz = 3.0"))
    assert main(["verify", str(slow), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["sampled"]["stable"] is False and data["sampled"]["min_rate_hz"] > 3
    assert data["limits"]["within"] is False
    tight = tmp_path / "tight.toml"
    tight.write_text(design_text.replace("thrust_max = 2.0", "thrust_max = 0.6"))
    assert main(["verify", str(tight), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["limits"]["within"] is False  # the steady flight needs 0.62 N
    assert data["limits"]["thrust_margin"] is None or data["limits"]["thrust_margin"] < 0


def test_simulate_fails_a_lost_flight_and_says_why(tmp_path, design_text, capsys):
    import json

    from hovercraft_codegen.cli import main

    slow = tmp_path / "slow.toml"
    slow.write_text(design_text.replace("rate_hz = 45.0", "rate_hz = 3.0"))
    out = tmp_path / "sim"
    assert main(["simulate", str(slow), "--duration", "60", "--out", str(out)]) == 1
    assert "FAIL" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["verdict"] == "fail" and summary["reasons"]
    assert main(["simulate", str(slow), "--duration", "20", "--runs", "3",
                 "--out", str(tmp_path / "mc")]) == 1
    line = capsys.readouterr().out
    assert "100.0 % of 3 runs" in line and "saturated" in line


@pytest.fixture(scope="module")
def hover():
    return load_design("design/examples/point.toml")


def test_a_hover_is_judged_by_its_orbital_stability(hover, paper_cert):
    """A constant reference makes the loop time-invariant: its steady flight (at rest 0.05 m
    from the point) can be turned about the point and spun, two directions whose exponents
    are zero whatever the stability. They are left out, and the exponents transverse to
    them decide; a periodic reference keeps the plain Lyapunov exponents."""
    cert = certify_sampled(hover)
    n = cert.nominal
    assert n.measure == "orbital" and n.neutral_directions == 2
    assert cert.stable and n.converged and n.exponent < -0.01
    assert all(abs(v) > 1e-3 for v in n.exponents)  # no neutral exponent left among them
    assert cert.continuous.measure == "orbital" and cert.continuous.exponent < 0
    assert paper_cert.nominal.measure == "lyapunov" and paper_cert.nominal.neutral_directions == 0


def test_an_unstable_hover_is_still_reported_unstable(hover):
    cert = certify_sampled(hover.replace(loop={"rate_hz": 1.0}))  # below its min rate (1.58 Hz)
    assert not cert.stable


def test_a_hover_creeping_to_rest_is_not_taken_for_an_orbit(hover):
    """With the true mass off the design's, the flight comes to rest more slowly: still
    creeping, it would be taken for an orbit (one neutral direction, its decay), leaving the
    spin's zero exponent to decide, and every ratio but 1 unstable. The margin must hold the
    ratios whose displaced flights pass in `simulate` (0.6 and 8 pass; 12 is lost)."""
    from hovercraft_codegen.simulation.sim import simulate

    low, high = certify_sampled(hover).mass_margin
    assert low <= 0.6 and 8.0 <= high < 12.0
    text = Path(hover.source).read_text() + "".join(
        f"\n[scenario.ratio{r}]\np_offset = [0.3, -0.2]\npsi0 = 1.0\nmass = {r * 0.5}\n"
        for r in (8, 12))
    assert "mass = 0.5 " in text  # the design's mass, which the ratios multiply
    displaced = parse_design(tomllib.loads(text), "point_ratios.toml")
    verdicts = {r: simulate(displaced, scenario=f"ratio{r}", duration=1500.0).summary["verdict"]
                for r in (8, 12)}
    assert verdicts == {8: "pass", 12: "fail"}


def test_verify_passes_the_hover_with_the_orbital_measure(capsys):
    import json

    from hovercraft_codegen.cli import main

    main(["verify", "--json", "design/examples/point.toml"])
    report = json.loads(capsys.readouterr().out)
    assert report["sampled"]["stable"] and report["sampled"]["measure"] == "orbital"
    assert report["sampled"]["exponent_per_s"] < 0 and report["limits"]["within"]


def test_an_open_path_ending_at_rest_is_judged_as_the_hover_it_ends_in():
    """Held at its last point from 22 s on, the loop is time-invariant there: the family
    directions of that hover are left out (the plain Lyapunov exponent read +0.0097 /s and
    no rate up to 1 kHz was called stable)."""
    design = load_design("design/examples/waypoints.toml")
    times = [0.0, 6.0, 11.0, 17.0, 22.0]
    open_path = design.replace(reference={"closed": False, "times": times})
    cert = certify_sampled(open_path)
    assert cert.nominal.measure == "orbital" and cert.nominal.neutral_directions >= 1
    assert cert.stable and cert.nominal.exponent < 0 and cert.min_rate_hz < open_path.loop.rate_hz


# --- the certificate's small rules, at their edges (literals) ---------------------------

def _changed(paper, **sections):
    return paper.replace(**sections)


@pytest.mark.parametrize("sigma, step", [(30.0, 1 / 52.5), (10.0, 0.02), (1 / (1.75 * 0.02), 0.02)])
def test_the_continuous_loops_step_is_one_over_the_fastest_observer_pole_at_most_20_ms(
        paper, sigma, step):
    design = _changed(paper, observer={"sigma_v": sigma, "sigma_omega": sigma / 2})
    assert sampled.continuous_step(design) == pytest.approx(step, rel=1e-12)
    other = _changed(paper, observer={"sigma_v": sigma / 2, "sigma_omega": sigma})
    assert sampled.continuous_step(other) == pytest.approx(step, rel=1e-12)


def test_the_settling_windows_of_the_ellipse(paper):
    """No constant tail: at least 3 windows; at most steady_from (100 s) in windows of 2π s,
    rounded up (16), plus 3."""
    assert sampled._settle_windows(paper, 2 * math.pi) == (3, 19)
    assert sampled._settle_windows(paper, 10.0) == (3, 13)
    assert sampled._settle_windows(paper, 100.0) == (3, 6)  # the least (3), plus 3
    short = _changed(paper, simulation={"steady_from": 0.0})
    assert sampled._settle_windows(short, 2 * math.pi) == (3, 6)


def test_a_lap_is_counted_in_ticks_only_when_the_period_is_a_whole_number_of_them(paper):
    period = 2 * math.pi
    assert sampled._lap(paper, period, period / 1000) == 1000
    assert sampled._lap(paper, period, period / 1000 * (1 + 1e-6)) is None
    assert sampled._lap(paper, period, 0.01) is None
    assert sampled._window(paper) == (pytest.approx(period), True)


def test_a_measured_heading_is_wrapped_to_plus_minus_pi():
    x = np.zeros(sampled.PLANT.size)
    x[sampled.PLANT.offset("psi")] = 1.5 * math.pi
    x[sampled.PLANT.offset("omega")] = 0.25
    x[sampled.PLANT.slice("p")] = (1.0, -2.0)
    y = sampled._measured(x)
    assert y[sampled.MEASUREMENT.offset("psi")] == pytest.approx(-0.5 * math.pi)
    assert y[sampled.MEASUREMENT.slice("p")].tolist() == [1.0, -2.0]
    assert y[sampled.MEASUREMENT.offset("omega")] == 0.25
