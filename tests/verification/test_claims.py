"""The paper's claims as reported, and `hovercraft-codegen verify`."""

import json

import numpy as np
import pytest

from hovercraft_codegen.analysis.lyapunov import lyapunov_matrix
from hovercraft_codegen.analysis.ultimate import observer_radius
from hovercraft_codegen.cli import main


@pytest.fixture(scope="module")
def report(design):
    from hovercraft_codegen.verification.report import verify

    return verify(design)


def finding(report, prefix):
    (match,) = [f for f in report["findings"] if f["claim"].startswith(prefix)]
    return match


EXPECTED = {
    "Theorem 1: observers": True, "Theorem 1: eig(A)": True, "Theorem 1: the eigenvalues": True,
    "Remark 1": True, "Theorem 1 (proof)": False, "Theorem 1: ‖z_v‖": False,
    "Theorem 2: observers": True, "Theorem 2: Re eig": True, "Theorem 2: C is Hurwitz": True,
    "Theorem 2 (proof): V̇_c": True, "Theorem 2: z converges": True,
    "Section 5": True, "Theorem 3 (proof): Ω1": True, "Theorem 3 (proof): Ω2": False,
    "(14)": True, "Theorem 3: ϑ1": False, "Theorem 3: ϑ2": True, "Theorem 3: ϑ5": True,
    "Theorem 3: ϑ =": True, "Theorem 3: ‖z‖": False, "Section 6": False,
}


@pytest.mark.parametrize("prefix, holds", EXPECTED.items())
def test_findings(report, prefix, holds):
    assert finding(report, prefix)["holds"] is holds


def test_the_printed_omega2_differs_only_in_the_disturbance_terms_sign(report):
    """Ω2 as printed has -z3δ1z_ω3 where the exact one has +: the difference and nothing else."""
    detail = finding(report, "Theorem 3 (proof): Ω2")["detail"]
    assert detail.startswith("printed - exact = -2*delta_1*z3*zw3: ")


def test_ramp_counterexample_to_theorem1_bound(report):
    assert "sqrt(19)" in finding(report, "Theorem 1: ‖z_v‖")["detail"]


def test_theorem1_bound_gets_the_exact_radius(report):
    detail = finding(report, "Theorem 1: ‖z_v‖")["detail"]
    assert "exact ultimate radius in [4.358899" in detail and "the ramp is the worst case" in detail


def test_theorem2_radius_is_decided_by_the_certified_interval(report):
    detail = finding(report, "Theorem 2: z converges")["detail"]
    assert detail.startswith("the exact radius lies inside the printed one")
    assert "The proof does not show it" in detail
    for name, zeta in (("v", 0.01), ("omega", 0.002)):
        radius = observer_radius(name, 2, zeta)
        assert radius.high < 2 * lyapunov_matrix(name, zeta).lambda_max   # printed radius
        assert f"[{radius.low:.7g}, {radius.high:.7g}]" in detail


def test_report_ultimate_radii(report):
    observer = report["observer"]
    for name, zeta in (("v", 0.01), ("omega", 0.002)):
        low, high = observer[name]["ultimate_radius"]
        ramp = np.sqrt(19) / zeta   # the constant ḟ is the worst case at these ζ
        assert low <= ramp * (1 + 1e-12) and ramp <= high and (high - low) / low <= 1e-3
    for name, gain in (("v", "a"), ("omega", "b")):
        entry = observer["theorem1"][name]
        low, high = entry["ultimate_radius"]
        assert entry[gain] == 3 and (high - low) / low <= 1e-3
        assert low <= np.sqrt(19) * (1 + 1e-12) and np.sqrt(19) <= high


def test_report_keys(report):
    for key in ("hurwitz", "lambda_max_Q"):
        assert key in report["observer"]["v"] and key in report["observer"]["omega"]
    c = report["conditions"]
    assert len(c["theta"]) == 5 and c["feasible"] is False and c["eps_interval"] is None
    assert c["ultimate_bound"] is None and report["lyapunov_identity"] is True


def test_cli_json_and_exit_code(capsys):
    assert main(["verify", "--json"]) == 1  # the paper's gains fail Theorem 3
    data = json.loads(capsys.readouterr().out)
    assert data["passed"] is False and len(data["findings"]) >= 20


def test_cli_table_and_eps(capsys):
    assert main(["verify", "--eps", "0.01"]) == 1
    out = capsys.readouterr().out
    assert "conditions.theta_at_eps" in out and "DOES NOT HOLD" in out


def test_cli_passes_a_certified_design_that_flies(tmp_path, design_text, capsys):
    text = (design_text.replace("k1 = 2.0", "k1 = 0.388").replace("k2 = 1.0", "k2 = 0.597")
            .replace("k3 = 1.0", "k3 = 2.395").replace("sigma_v = 30.0", "sigma_v = 29.66")
            .replace("sigma_omega = 30.0", "sigma_omega = 5.0")
            .replace("zeta_v = 0.01", "zeta_v = 0.333").replace("zeta_omega = 0.002", "zeta_omega = 0.749"))
    path = tmp_path / "ok.toml"
    path.write_text(text)
    assert main(["verify", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["conditions"]["feasible"] and data["conditions"]["ultimate_bound"] > 0
    assert all(f["verdict"] == "pass" for f in data["flights"].values()) and len(data["flights"]) == 7


def test_cli_fails_a_certified_design_whose_flights_are_lost(tmp_path, design_text, capsys):
    """Theorem 3 holds (no sampling, no saturation), but the thrust saturates in flight."""
    text = (design_text.replace("k2 = 1.0", "k2 = 4.0").replace("k3 = 1.0", "k3 = 50.0")
            .replace("zeta_v = 0.01", "zeta_v = 1.0").replace("zeta_omega = 0.002", "zeta_omega = 1.0"))
    path = tmp_path / "lost.toml"
    path.write_text(text)
    assert main(["verify", str(path), "--json", "--flights", "nominal"]) == 1
    data = json.loads(capsys.readouterr().out)
    checks = {c["name"]: c["passed"] for c in data["checks"]}
    assert checks["conditions.feasible"] and not checks["sampled.stable"]
    assert not checks["flights.nominal"] and data["sampled"]["kind"] == "lost"
