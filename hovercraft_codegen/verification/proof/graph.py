"""The invariant torus of the quasi-periodic flight, proved by the graph transform over
phase cells in ball arithmetic.

The loop is a skew product over a rotation: x⁺ = F(x, φ), φ⁺ = φ + νh (mod 2π), the phase
entering F only through the reference (F depends on each heading modulo 2π: the loop is
invariant under whole turns). X̃ is the fitted torus, d(φ) = F(X̃(φ), φ) − X̃(φ + νh) its
defect (headings mod 2π), M(φ) the metric field: a trigonometric polynomial of the phase
(`torus.metric_field`, its float coefficients taken exact), smooth and 2π-periodic. If for
every φ

  (a) ‖d(φ)‖_M(φ+νh) ≤ (1 − ρ) r, and
  (b) ‖∂F/∂x (x, φ)‖_M(φ)→M(φ+νh) ≤ ρ < 1 for every x with ‖x − X̃(φ)‖_M(φ) ≤ r,

then for X in the tube 𝒯 = {X continuous: ‖X(φ) − X̃(φ)‖_M(φ) ≤ r for all φ} the graph
transform (𝒢X)(φ + νh) = F(X(φ), φ) lies in 𝒯 (mean-value inequality on the convex ball,
then (a)) and ‖𝒢X − 𝒢Y‖ ≤ ρ ‖X − Y‖ in the sup over φ of the M(φ)-norms, a norm
equivalent to the uniform one (M is continuous and positive definite on the circle), in
which 𝒯 is closed. By Banach's theorem there is exactly one continuous invariant graph
X(φ + νh) = F(X(φ), φ) in 𝒯; every orbit starting in the tube stays in it and approaches
the torus by a factor ρ per tick in these norms, so every fibre exponent is ≤ ln ρ / h.

(a) and (b) are checked on N equal cells Φ = φ_c ± w covering the circle (or halves of one
where a check fails, to SPLITS halvings), with Taylor forms in s = φ − φ_c (`taylor`):
coefficients at the centre, the last one enclosed over the cell (the phase function walked
over Taylor series, `phase`, which decides every branch of F over the cell's box):

  - the metric to order METRIC_ORDER, at φ and at φ + νh; M(φ) ⪰ μ I on the cell (μ half
    its least eigenvalue at the centre, proved by `taylor.positive_on`), so the tube's ball
    lies in the box |δ_i| ≤ r / √μ;
  - (a) the defect to order DEFECT_ORDER at δ = 0, its values over the cell bounded in the
    image's metric (each heading less the whole turns of its centre value);
  - (b) the Jacobian to order JACOBIAN_ORDER, every coefficient enclosed over the tube's
    offsets δ, and ρ²M(φ) − JᵀM(φ + νh)J ≻ 0 proved for every |s| ≤ w and every J of the
    form by `taylor.positive_on`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from flint import arb, arb_mat

from ...design import Design
from ..analysed_loops import CORE
from ..steady import AnalysedFlight, headings
from . import taylor
from .balls import Tick, Undecided, ball_matrix, balls, precision, to_float, upper
from .orbit import norm_bound
from .phase import HARMONICS, PhaseTick, phase_tick
from .result import Progress, Step
from .torus import METRIC_HARMONICS, MetricField, Torus, fit_torus, metric_field, refine

__all__ = ["Cover", "cover", "torus_steps", "SPLITS", "Cell", "CELLS", "RADIUS", "RHO", "RHO_METRIC",
           "DEFECT_ORDER", "JACOBIAN_ORDER", "METRIC_ORDER"]

SPLITS = 3          # halvings of a cell where a check fails
DEFECT_ORDER = 8    # the Taylor forms' orders in the phase (their remainder's power)
JACOBIAN_ORDER = 3
METRIC_ORDER = 3
PAD = 1e-9          # relative widening of each cell


@dataclass(frozen=True)
class Cover:
    """The check's settings: N phase cells, the tube radius r and rate ρ."""

    cells: int
    radius: float
    rho: float


@dataclass(frozen=True)
class Cell:
    """An outcome: the check cells used and the largest figures, or why one failed."""

    checked: int
    defect: float       # the largest bound of ‖d‖_M found
    why: str = ""


class _Metric:
    """M(φ): the field's trigonometric polynomial, its coefficients exact balls."""

    def __init__(self, field: MetricField):
        self.coefficients = ball_matrix(field.coefficients)
        self.upper = list(zip(*np.triu_indices(CORE)))

    def _taylor(self, phi: arb, orders: range) -> list[arb_mat]:
        """M⁽ᵏ⁾/k! over the ball φ for each k of `orders`: d^k/dφ^k cos mφ = m^k cos(mφ + kπ/2),
        sin likewise (each cosine and sine evaluated once)."""
        waves = [((m * phi).cos(), (m * phi).sin()) for m in range(1, METRIC_HARMONICS + 1)]
        return [self._matrix(k, waves) for k in orders]

    def _matrix(self, k: int, waves: list[tuple[arb, arb]]) -> arb_mat:
        """M⁽ᵏ⁾/k! from the harmonics' cosines and sines."""
        cosines, sines = [], []
        for m, (c, s) in enumerate(waves, start=1):
            scale = arb(m) ** k / math.factorial(k)
            cosines.append(scale * (c, -s, -c, s)[k % 4])
            sines.append(scale * (s, c, -s, -c)[k % 4])
        values = (arb_mat([[arb(1 if k == 0 else 0), *cosines, *sines]]) * self.coefficients).tolist()[0]
        out = [[arb(0)] * CORE for _ in range(CORE)]
        for (i, j), v in zip(self.upper, values):
            out[i][j] = out[j][i] = v
        return arb_mat(out)

    def form(self, centre: arb, half: float) -> taylor.Form:
        """M(centre + s) to order METRIC_ORDER, the last coefficient over |s| ≤ half."""
        return [*self._taylor(centre, range(METRIC_ORDER)),
                *self._taylor(centre + arb(0, half), range(METRIC_ORDER, METRIC_ORDER + 1))]


def _identity(scale: arb) -> arb_mat:
    return arb_mat([[scale if i == j else arb(0) for j in range(CORE)] for i in range(CORE)])


class _Checker:
    """(a) and (b) on one cell of a given tube."""

    def __init__(self, phase: PhaseTick, torus: Torus, params: np.ndarray, metric: _Metric,
                 cover: Cover):
        self.phase, self.metric, self.cover = phase, metric, cover
        self.torus = balls(torus.vector())
        self.step = phase.step(torus.h)
        self.rest = [*balls(params), self.step]

    def check(self, centre: arb, half: float) -> tuple[float, str]:
        """(‖d‖_M's bound, "") when (a) and (b) hold on centre ± half, else (the bound or
        nan, why not)."""
        where = f"phase {float(centre.mid()):.6f} ± {half:.2g}"
        own, image = self.metric.form(centre, half), self.metric.form(centre + self.step, half)
        offset = self.tube_box(own, half)
        if offset is None:
            return math.nan, (f"{where}: the metric is not proved ⪰ μI on the cell (μ: half its "
                              "least eigenvalue at the centre)")
        try:
            defect, jacobian = self._forms(centre, half, offset)
        except Undecided as why:
            return math.nan, f"{where}: {why}"
        worst = norm_bound([taylor.over(d, half) for d in defect], taylor.at(image, arb(0, half)))
        why = self._invariance(worst) or self._contraction(own, image, jacobian, half)
        return worst, f"{where}: {why}" if why else ""

    def _invariance(self, defect: float) -> str | None:
        """(a), given the defect's bound over the cell, or why not."""
        if arb(defect) <= (1 - arb(self.cover.rho)) * arb(self.cover.radius):
            return None
        return f"the defect {defect:.3g} exceeds (1 − ρ) r = {(1 - self.cover.rho) * self.cover.radius:.3g}"

    def _contraction(self, own: taylor.Form, image: taylor.Form, jacobian: taylor.Form,
                     half: float) -> str | None:
        """(b): ρ²M(φ) − JᵀM(φ + νh)J ≻ 0 over the cell, or why not."""
        rho = arb(self.cover.rho)
        pulled = taylor.product(taylor.product([m.transpose() for m in jacobian], image), jacobian)
        pivot = taylor.positive_on(taylor.combine(rho * rho, own, arb(-1), pulled), half)
        if pivot is None:
            return None
        return (f"ρ²M − JᵀMJ ≻ 0 fails (Cholesky pivot {pivot}); the Jacobian's Taylor remainder "
                f"coefficient reaches {_largest(jacobian[-1]):.2g}")

    def tube_box(self, own: taylor.Form, half: float) -> list[arb] | None:
        """Offsets |δ_i| ≤ r/√μ holding the tube's ball ‖δ‖_M(φ) ≤ r over the cell, μ > 0 with
        M ⪰ μ I there (half the least eigenvalue at the centre); None when that fails."""
        least = float(np.linalg.eigvalsh(to_float(own[0])).min())
        if not least > 0:
            return None
        floor = least / 2
        if taylor.positive_on([own[0] - _identity(arb(floor)), *own[1:]], half) is not None:
            return None
        return [arb(0, upper(arb(self.cover.radius) / arb(floor).sqrt()))] * CORE

    def _forms(self, centre: arb, half: float, offset: list[arb]) -> tuple[list[list[arb]], list[arb_mat]]:
        """The defect's form per component (at δ = 0) and the Jacobian's (over the offsets)."""
        n, m = DEFECT_ORDER + 1, JACOBIAN_ORDER + 1
        zero = [arb(0)] * CORE
        at_centre = self.phase.taylor(centre, self.torus, self.rest, zero, n - 1)[0]
        jacobian = self.phase.taylor(centre, self.torus, self.rest, offset, m - 1)[1]
        rest_d, rest_j = self.phase.taylor(centre + arb(0, half), self.torus, self.rest, offset, max(n, m))
        defect = []
        for i, (terms, last) in enumerate(zip(at_centre, rest_d)):
            if i in headings(CORE):
                terms[0] -= 2 * arb.pi() * round(float(terms[0].mid()) / (2 * math.pi))
            defect.append([*terms, last[n - 1]])
        columns = [[*terms, last[m - 1]] for terms, last in zip(jacobian, rest_j)]
        return defect, [arb_mat([[columns[i + CORE * j][k] for j in range(CORE)] for i in range(CORE)])
                        for k in range(m)]


def _largest(m: arb_mat) -> float:
    """The largest |entry| of a ball matrix (upper, as a float)."""
    return max(float(v.rad()) + abs(float(v.mid())) for row in m.tolist() for v in row)


def cover(phase: PhaseTick, torus: Torus, params: np.ndarray, field: MetricField, settings: Cover,
          progress: Progress | None = None, only: Sequence[int] | None = None) -> Cell:
    """(a) and (b) over the N cells, or `only` those (a test's), each split up to SPLITS times
    where a check fails."""
    checker = _Checker(phase, torus, params, _Metric(field), settings)
    checked, worst = 0, 0.0
    for j in range(settings.cells) if only is None else only:
        centre = (arb(j) + arb(0.5)) * 2 * arb.pi() / settings.cells
        pending = [(centre, math.pi / settings.cells * (1 + PAD), 0)]
        while pending:
            middle, half, depth = pending.pop()
            bound, why = checker.check(middle, half)
            checked += 1
            if why and depth < SPLITS:
                pending += [(middle + arb(side * half / 2), half / 2 * (1 + PAD), depth + 1)
                            for side in (-1, 1)]
            elif why:
                return Cell(checked, worst, why)
            else:
                worst = max(worst, bound)
        if progress is not None:
            progress(1, settings.cells, f"{checked} checks")
    return Cell(checked, worst)


CELLS = 256       # phase cells: each 2π/N wide
RADIUS = 3e-6     # the tube's radius r in the metric's norm
RHO = 0.99966     # the proved rate per tick
RHO_METRIC = 0.99962  # the metric's weight ρ_M (ρ − ρ_M the margin (b) works in)


def torus_steps(design: Design, tick: Tick, flight: AnalysedFlight, *, bits: int,
                progress: Progress | None = None, settings: Cover | None = None
                ) -> tuple[list[Step], int]:
    """The torus fitted and refined, then its invariance proved over phase cells (see the
    module's docstring); the cells used. `tick` gives the fit and the metric field their
    floating-point tick; the cells walk the phase function."""
    settings = settings or Cover(CELLS, RADIUS, RHO)
    phase = phase_tick(design)
    if isinstance(phase, str):
        return [Step("torus fit", False, phase)], 0
    lap_s = 2 * math.pi / phase.omega
    torus, residual = refine(tick, flight, fit_torus(flight, lap_s))
    if not residual <= (1 - settings.rho) * settings.radius:
        return [Step("torus fit", False, (
            f"collocation leaves a one-tick defect {residual:.2g} (floating point), above the "
            f"(1 − ρ) r = {(1 - settings.rho) * settings.radius:.2g} the tube must absorb: no torus "
            f"of {HARMONICS} harmonics fits the steady flight that closely: it is not a smooth "
            "invariant circle of the reference's phase to that precision (a command saturating "
            "along it, for one, leaves it only piecewise smooth)"), {"float_defect": residual})], 0
    fit = Step("torus fit", True, f"an invariant torus X̃(φ) of {HARMONICS} harmonics fitted to "
               f"the steady flight and refined by collocation: one-tick defect {residual:.2g} "
               "(floating point, not an enclosure)",
               {"harmonics": HARMONICS, "float_defect": residual, "ticks_per_lap": lap_s / flight.h})
    field = metric_field(tick, flight, torus, RHO_METRIC)
    with precision(bits):
        found = cover(phase, torus, flight.params, field, settings, progress)
    figures = {"rho": settings.rho, "tube_radius": settings.radius, "phase_cells": settings.cells,
               "cell_width": 2 * math.pi / settings.cells, "checks": found.checked,
               "defect_bound": found.defect, "metric_rho": RHO_METRIC,
               "metric_harmonics": METRIC_HARMONICS,
               "taylor_orders": {"defect": DEFECT_ORDER, "jacobian": JACOBIAN_ORDER, "metric": METRIC_ORDER}}
    if found.why:
        return [fit, Step("invariant torus", False, found.why, figures)], found.checked
    exponent = upper(arb(settings.rho).log() / arb(flight.h))
    figures["exponent_upper_per_s"] = exponent
    return [fit, Step(
        "invariant torus", True,
        f"over {settings.cells} phase cells ({found.checked} checks) the graph transform maps "
        f"the tube ‖X(φ) − X̃(φ)‖_M(φ) ≤ {settings.radius:g} into itself, contracting by "
        f"ρ = {settings.rho:.7g} per tick (‖d‖_M ≤ {found.defect:.3g}): a unique invariant "
        f"torus in the tube, attracting it; every fibre exponent ≤ {exponent:.6g} /s",
        figures)], found.checked
