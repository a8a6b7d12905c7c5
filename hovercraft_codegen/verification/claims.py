"""Each claim of Theorems 1-3 and Remark 1, checked as the paper states it.

A finding says whether the printed statement holds; where it does not, the detail
gives a concrete counterexample and the statement that does follow.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import sympy as sp

from ..analysis.lyapunov import lyapunov_matrix, lyapunov_numeric
from ..analysis.ultimate import UltimateRadius, observer_matrices, observer_radius
from ..symbolic import paper
from ..symbolic.backstepping import closed_loop_field, control_law, error_coordinates, lyapunov_analysis
from ..symbolic.certificate import EPS, FV_BAR, FW_BAR, LAMBDA_V, LAMBDA_W, NORMS, derived_thetas
from ..symbolic.derived import derived
from ..symbolic.model import U2, is_zero, symbols, time_derivative
from ..symbolic.observer import (
    LAMBDA,
    channel,
    error_dynamics,
    lyapunov_closed_form,
    matches_theorem,
    ramp_equilibrium_norm,
    routh_hurwitz_interval,
    scalar_matrix,
)

__all__ = ["Finding", "paper_findings"]

_CHANNELS = {"v": "z_v", "omega": "z_ω"}
ROUNDING = 1e-9  # relative slack when comparing a closed form with a computed bound


@dataclass(frozen=True)
class Finding:
    claim: str
    holds: bool
    detail: str

    def as_dict(self) -> dict:
        return asdict(self)


def _fmt(value: float) -> str:
    return f"{value:.4g}"


# --- Theorem 1 and Remark 1 -------------------------------------------------

def _theorem1_dynamics() -> Finding:
    ok = all(matches_theorem(n, 1) for n in ("v", "omega"))
    return Finding("Theorem 1: observers (3)-(4) give ż = -σAz + Bḟ for z_v and z_ω", ok,
                   "derived from (1)-(4): equal to A_v, B_v, A_ω, B_ω as printed" if ok else
                   "the derived error dynamics differ from the printed A, B")


def _theorem1_eigenvalues() -> Finding:
    a = symbols().a
    A = scalar_matrix("v", 1)
    claimed = sp.expand(sp.prod(LAMBDA - e for e in paper.eigenvalues_A(a)))
    char = A.charpoly(LAMBDA).as_expr()
    full = error_dynamics("v", 1).drift / -channel("v").sigma
    ok = is_zero(char - claimed) and is_zero(full.charpoly(LAMBDA).as_expr() - char**2)
    return Finding("Theorem 1: eig(A) = {1, (a-1)/2 ± √((a+1)(a-3))/2}", ok,
                   f"det(λI - A) = {sp.factor(char)} = Π(λ - e) over the claimed e (Vieta); "
                   "A_v has each twice" if ok else f"det(λI - A) = {sp.factor(char)}")


def _theorem1_positive() -> Finding:
    t = sp.Symbol("t", nonnegative=True)  # a = 3 + t
    a = symbols().a
    e = [sp.expand(v.subs(a, 3 + t)) for v in paper.eigenvalues_A(a)]
    discriminant = sp.expand((a + 1) * (a - 3)).subs(a, 3 + t)
    ok = bool(sp.expand(discriminant).is_nonnegative and sp.expand(e[1] + e[2]).is_positive
              and sp.simplify(e[1] * e[2]) == 1)
    return Finding("Theorem 1: the eigenvalues of A are positive for a ≥ 3", ok,
                   "with a = 3 + t, t ≥ 0: discriminant t(t+4) ≥ 0, sum a - 1 > 0, product 1")


def _remark1() -> Finding:
    t = sp.Symbol("t", nonnegative=True)
    a = symbols().a
    g = paper.eigenvalues_A(a)[2].subs(a, 3 + t)
    # 1 - g = (√(t(t+4)) - t)/2 ≥ 0  ⇔  t(t+4) - t² = 4t ≥ 0, with equality only at t = 0
    gap = sp.expand(t * (t + 4) - t**2)
    ok = bool(gap.is_nonnegative and sp.simplify(gap / t) == 4 and g.subs(t, 0) == 1)
    return Finding("Remark 1: λ_min(E) ≤ 1 for a ≥ 3, with the maximum 1 only at a = 3", ok,
                   "1 - λ_min = (√(t(t+4)) - t)/2 with a = 3 + t; t(t+4) - t² = 4t ≥ 0, zero "
                   "only at t = 0. It concerns eig(A), which does not bound the error (next findings)")


def _theorem1_lyapunov() -> Finding:
    A = scalar_matrix("v", 1)
    sym = (A + A.T) / 2
    minor = sym[1:, 1:]
    (neg_value, _, (vec,)), = [ev for ev in minor.eigenvects() if ev[0] < 0]
    z = sp.Matrix([0, *vec])
    rate = sp.simplify(-(z.T * A * z)[0] / (z.T * z)[0])  # V̇/(σ‖z‖²) at ḟ = 0
    holds = not rate.is_positive
    return Finding(
        "Theorem 1 (proof): with V_v = ½zᵀz, V̇_v ≤ -σ λ_min(E) ‖z‖² + ‖z‖ f̄", holds,
        f"zᵀAz = zᵀ sym(A) z and sym(A) is indefinite for every a (its minor {minor.tolist()} "
        f"has eigenvalue {neg_value}): at z = {list(z)} (per axis), ḟ = 0, V̇_v = +{rate} σ‖z‖² "
        "> 0. eig(A) > 0 does not make ½zᵀz decrease; a Lyapunov matrix of -A is needed")


def _theorem1_bound() -> Finding:
    a = symbols().a
    A = scalar_matrix("v", 1).subs(a, paper.REMARK_1_GAIN)
    B = paper.matrix_B(1)
    ramp = ramp_equilibrium_norm(-A, B)  # ż = σ(-A)z + Bḟ
    printed = 1 / paper.eigenvalues_A(sp.Integer(paper.REMARK_1_GAIN))[2]
    Q = lyapunov_numeric(-np.array(A, dtype=float))
    lam = np.linalg.eigvalsh(Q)
    corrected = 2 * lam[-1] * np.sqrt(lam[-1] / lam[0])
    radii = {n: observer_radius(n, 1, float(paper.REMARK_1_GAIN)) for n in _CHANNELS}
    exact = [_radius_text(_CHANNELS[n], g, paper.REMARK_1_GAIN, radii[n]) for n, g in zip(_CHANNELS, "ab")]
    worst = ("the ramp is the worst case" if all(ramp >= r.low * (1 - ROUNDING) for r in radii.values())
             else "a time-varying ḟ does worse than the ramp")
    holds = bool(ramp <= printed)
    return Finding(
        "Theorem 1: ‖z_v‖ is ultimately bounded by f̄_v / (σ_v λ_min(E_v))", holds,
        f"a = {paper.REMARK_1_GAIN}: a ramp disturbance (constant ḟ, ‖ḟ‖ = f̄) drives z to "
        f"z* = (σA)⁻¹Bḟ with ‖z*‖ = {ramp} f̄/σ = {_fmt(float(ramp))} f̄/σ > {printed} f̄/σ. "
        f"{'; '.join(exact)}: {worst}. What follows, with "
        f"Q of (-A)ᵀQ + Q(-A) = -I and V = zᵀQz: ‖z‖ ≤ 2 λ_max(Q)^{{3/2}} / λ_min(Q)^{{1/2}} "
        f"f̄/σ = {_fmt(corrected)} f̄/σ (≥ the exact radius, consistent)")


# --- Theorem 2 --------------------------------------------------------------

def _theorem2_dynamics() -> Finding:
    ok = all(matches_theorem(n, 2) for n in ("v", "omega"))
    return Finding("Theorem 2: observers (6)-(7) give ż = σCz + Bḟ for z_v and z_ω", ok,
                   "derived from (1)-(2), (6)-(7): equal to C_v, B_v, C_ω, B_ω as printed"
                   if ok else "the derived error dynamics differ from the printed C, B")


def _theorem2_real_parts() -> Finding:
    zeta = symbols().zeta_w
    char = scalar_matrix("omega", 2).charpoly(LAMBDA).as_expr()
    r = sp.Symbol("r", real=True)  # the real cube root of 1 - ζ
    unity = [sp.Integer(1), sp.Rational(-1, 2) + sp.sqrt(3) * sp.I / 2,
             sp.Rational(-1, 2) - sp.sqrt(3) * sp.I / 2]
    roots = [-1 + r * w for w in unity]
    shifted = sp.expand(char.subs(zeta, 1 - r**3))
    ok = is_zero(sp.expand(sp.prod(LAMBDA - x for x in roots)) - shifted)
    real_parts = sorted({sp.re(x) for x in roots}, key=str)
    claimed = [p.subs(sp.real_root(1 - zeta, 3), r) for p in paper.real_parts_C(zeta)]
    ok = ok and set(real_parts) == set(claimed)
    return Finding("Theorem 2: Re eig(C) = {-1 + (1-ζ)^⅓, -1 - (1-ζ)^⅓/2}", ok,
                   f"det(λI - C) = {sp.factor(char)} = (λ+1)³ - (1-ζ); roots -1 + r·(cube roots "
                   "of unity), r = ∛(1-ζ) real")


def _theorem2_hurwitz() -> Finding:
    zeta = symbols().zeta_w
    poly = sp.Poly(scalar_matrix("omega", 2).charpoly(LAMBDA).as_expr(), LAMBDA)
    routh = routh_hurwitz_interval(poly, zeta)
    r = sp.Symbol("r", real=True)
    in_r = sp.reduce_inequalities([-1 + r < 0, -1 - r / 2 < 0], [r]).as_set()
    # ζ = 1 - r³ is decreasing in r: the r-interval maps onto an open ζ-interval
    from_real_parts = sp.Interval.open(1 - in_r.end**3, 1 - in_r.start**3)
    ok = routh == sp.Interval.open(0, 9) == from_real_parts
    return Finding("Theorem 2: C is Hurwitz exactly for 0 < ζ < 9", ok,
                   f"Routh–Hurwitz on {poly.as_expr()}: ζ ∈ {routh}; from the real parts: "
                   f"∛(1-ζ) ∈ {in_r}, i.e. ζ ∈ {from_real_parts}")


def _theorem2_lyapunov() -> Finding:
    zeta = symbols().zeta_w
    Q = lyapunov_closed_form()
    C = paper.matrix_C(zeta, 1)
    identity = is_zero((C.T * Q + Q * C + sp.eye(3)).applyfunc(sp.cancel))
    Cv = paper.matrix_C(zeta, 2)
    Qv = sp.kronecker_product(Q, sp.eye(2))
    lifted = is_zero((Cv.T * Qv + Qv * Cv + sp.eye(6)).applyfunc(sp.cancel))
    ok = identity and lifted
    return Finding("Theorem 2 (proof): V̇_c ≤ -‖z‖(σ‖z‖ - 2λ_max(Q) f̄) with CᵀQ + QC = -I", ok,
                   "Q(ζ) in closed form solves CᵀQ + QC = -I (and Q⊗I₂ the 6×6 equation), so "
                   "V̇_c = -σ‖z‖² + 2zᵀQBḟ, and ‖QB‖ ≤ λ_max(Q) with ‖B‖ = 1")


def _radius_text(name: str, gain: str, value: float, radius: UltimateRadius) -> str:
    return (f"{name} ({gain} = {value:g}): exact ultimate radius in [{radius.low:.7g}, "
            f"{radius.high:.7g}] f̄/σ")


@derived(versions_of=("numpy", "scipy"))
def _theorem2_bound(zetas: tuple[tuple[str, float], ...]) -> Finding:
    lines, exceeded, undecided = [], [], []
    for name, zeta in zetas:
        lam = lyapunov_matrix(name, zeta)
        printed = 2 * lam.lambda_max
        radius = observer_radius(name, 2, zeta)
        if radius.low > printed:
            exceeded.append(name)
        elif radius.high > printed:
            undecided.append(name)
        M, B = observer_matrices(name, 2, zeta)
        ramp = np.linalg.norm(np.linalg.solve(M, -B[:, 0]))
        held = " (a constant ḟ is worst)" if ramp >= radius.low * (1 - ROUNDING) else ""
        lines.append(f"{_radius_text(_CHANNELS[name], 'ζ', zeta, radius)}{held} vs printed "
                     f"{_fmt(printed)} f̄/σ; the level set gives "
                     f"{_fmt(printed * np.sqrt(lam.lambda_max / lam.lambda_min))} f̄/σ")
    holds = not (exceeded or undecided)
    verdict = ("the exact radius lies inside the printed one for every channel" if holds else
               f"an admissible ḟ leaves the printed ball ({', '.join(exceeded)})" if exceeded else
               f"undecided at this tolerance ({', '.join(undecided)})")
    return Finding(
        "Theorem 2: z converges to the ball of radius 2 λ_max(Q) f̄ / σ", holds,
        f"{verdict}. The proof does not show it: V̇_c < 0 outside the ball, but the ball is not a "
        "level set of zᵀQz, so V_c only confines z to the smallest level set containing it. The "
        "exact radius is sup over unit w of ∫‖Bᵀe^{Cᵀs}w‖ds. "
        + "; ".join(lines))


# --- Section 5 and Theorem 3 -------------------------------------------------

def _lyapunov_forms() -> Finding:
    lyap = lyapunov_analysis()
    return Finding("Section 5: V̇1, V̇2, V̇3 have the forms (9), (10), (13); "
                   "V̇3 = -W3 + z1ᵀRδ + Ω1 + Ω2", lyap.identity,
                   "zero residual along the closed loop (true plant, observers (6)-(7), T, τ); "
                   "Ω1 depends on (z1, z2, p̃, ṽ) and Ω2 on (z3, p̃, ṽ, f̃_ω) only")


def _omega_forms() -> list[Finding]:
    x, e, lyap = symbols(), error_coordinates(), lyapunov_analysis()
    printed1 = paper.omega_1(x, e.z1, e.z2, e.zv1, e.zv2)
    printed2 = paper.omega_2(x, e.z3, e.zv1, e.zv2, e.zw3)
    diff1 = sp.factor(sp.expand(printed1 - lyap.omega1))
    diff2 = sp.factor(sp.expand(printed2 - lyap.omega2))
    return [
        Finding("Theorem 3 (proof): Ω1 = -σ⁻¹z1ᵀz_v2 - z2ᵀRᵀ(3z_v1 + k1σ⁻¹z_v2)", diff1 == 0,
                "equal to the exact Ω1" if diff1 == 0 else f"printed - exact = {diff1}"),
        Finding("Theorem 3 (proof): Ω2 = -(1+k1k2)σ⁻¹z3u2ᵀRᵀz_v2 - (ζσ+3k1+3k2)z3u2ᵀRᵀz_v1 "
                "- z3δ1z_ω3", diff2 == 0,
                "equal to the exact Ω2" if diff2 == 0 else
                f"printed - exact = {diff2}: the f̃_ω term enters as +δ1 z3 f̃_ω (f̃ = f̂ - f). "
                "The bound |Ω2| used next is unaffected"),
    ]


def _torque_form() -> Finding:
    x, law = symbols(), control_law()
    field = closed_loop_field(x)
    p_err = x.p_hat - x.p
    rate = time_derivative(law.h, field).xreplace(dict(zip(x.v, x.v_hat)))
    injection = (x.zeta_v * x.sigma_v**3 * law.dh_dfvhat + 3 * x.sigma_v**2 * law.dh_dvhat) * p_err
    h_hat_dot = (rate + injection).xreplace({x.T: law.T})
    tau = x.J / x.delta[0] * ((U2.T * h_hat_dot)[0] + x.k3 * law.z3 + law.z2[1]) - x.J * x.f_w_hat
    ok = is_zero(tau - law.tau) and is_zero(h_hat_dot - law.h_hat_dot)
    return Finding("(14): τ = Jδ1⁻¹(u2ᵀĥ̇ + k3z3 + u2ᵀz2) - Jf̂_ω with "
                   "ĥ̇ = ḣ + (ζσ³∂h/∂f̂_v + 3σ²∂h/∂v̂)p̃ (v → v̂)", ok,
                   "equal to τ derived by zeroing the certainty-equivalent ż3 + k3z3 + u2ᵀz2"
                   if ok else "differs from the derived τ")


def _thetas() -> list[Finding]:
    x, derived = symbols(), derived_thetas()
    printed = paper.thetas(x, EPS, LAMBDA_V, LAMBDA_W)
    findings = []
    for i, (mine, theirs) in enumerate(zip(derived.theta, printed), start=1):
        diff = sp.simplify(theirs - mine)
        findings.append(Finding(
            f"Theorem 3: ϑ{i} = {theirs}", diff == 0,
            "re-derived from the exact Ω1, Ω2 with Young's inequality: equal" if diff == 0 else
            f"re-derived ϑ{i} = {mine}; printed - derived = {diff} (the ε‖z1‖²/σ_v from Ω1's "
            "z1ᵀz_v2 term is missing)" if i == 1 else f"re-derived ϑ{i} = {mine}"))
    const = paper.theta_constant(x, EPS, LAMBDA_V, LAMBDA_W, FV_BAR, FW_BAR)
    diff = sp.simplify(const - derived.constant)
    findings.append(Finding(f"Theorem 3: ϑ = {const}", diff == 0,
                            "re-derived: equal" if diff == 0 else f"re-derived ϑ = {derived.constant}"))
    return findings


def _theorem3_bound() -> Finding:
    return Finding(
        "Theorem 3: ‖z‖ is ultimately bounded by (ϑ/ϑ_min)^½", False,
        "does not follow: V̇4 < 0 only outside that ball, and V4 = ½(‖z1‖²+‖z2‖²+z3²) + "
        "z_vᵀQ_vz_v + z_ωᵀQ_ωz_ω is not a multiple of ‖z‖². What follows is "
        "‖z‖ ≤ (ϑ/ϑ_min)^½ (w_max/w_min)^½, w = {½, eig Q_v, eig Q_ω} (see conditions)")


def _experiment_gains(report_conditions) -> Finding:
    c = report_conditions
    worst = NORMS[int(np.argmin(c.theta))]
    return Finding(
        "Section 6: the experiment's gains make every ϑ_i positive", c.feasible,
        f"feasible for ε in {c.eps_interval}" if c.feasible else
        f"no ε > 0 makes all ϑ_i > 0: the best ε = {c.best_eps:.4g} leaves min ϑ_i = "
        f"{c.best_min_theta:.4g} (ϑ for ‖{worst}‖); the experiment is not covered by Theorem 3")


@derived(versions_of=("numpy", "scipy"))
def _observer_findings() -> tuple[Finding, ...]:
    """Theorems 1-2 and Remark 1 as far as they concern no design (derived once)."""
    return (_theorem1_dynamics(), _theorem1_eigenvalues(), _theorem1_positive(), _remark1(),
            _theorem1_lyapunov(), _theorem1_bound(), _theorem2_dynamics(),
            _theorem2_real_parts(), _theorem2_hurwitz(), _theorem2_lyapunov())


@derived
def _backstepping_findings() -> tuple[Finding, ...]:
    """Section 5 and Theorem 3's symbolic claims (derived once)."""
    return (_lyapunov_forms(), *_omega_forms(), _torque_form(), *_thetas(), _theorem3_bound())


def paper_findings(zetas: dict[str, float], experiment_conditions) -> list[Finding]:
    """All findings; numbers that need ζ use the paper's experiment (`zetas`: channel → ζ)."""
    return [*_observer_findings(), _theorem2_bound(tuple(zetas.items())), *_backstepping_findings(),
            _experiment_gains(experiment_conditions)]
