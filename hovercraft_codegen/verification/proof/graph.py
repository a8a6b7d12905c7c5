"""The invariant torus of the quasi-periodic flight, proved by the graph transform over
phase cells in ball arithmetic.

The loop is a skew product over a rotation: x⁺ = F(x, φ), φ⁺ = φ + νh (mod 2π), the phase
entering F only through the reference (F depends on each heading modulo 2π: the loop is
invariant under whole turns). X̃ is the fitted torus, d(φ) = F(X̃(φ), φ) − X̃(φ + νh) its
defect (headings mod 2π), M(φ) a positive definite metric, here affine on each of N equal
phase cells (M(φ) = M_j + (φ − φ_j) M′_j on Φ_j = [φ_j − w, φ_j + w), w = π / N). If for
every φ

  (a) ‖d(φ)‖_M(φ+νh) ≤ (1 − ρ) r, and
  (b) ‖∂F/∂x (x, φ)‖_M(φ)→M(φ+νh) ≤ ρ < 1 for every x with ‖x − X̃(φ)‖_M(φ) ≤ r,

then for X in the tube 𝒯 = {X continuous: ‖X(φ) − X̃(φ)‖_M(φ) ≤ r for all φ} the graph
transform (𝒢X)(φ + νh) = F(X(φ), φ) lies in 𝒯 (mean-value inequality on the convex ball,
then (a)) and ‖𝒢X − 𝒢Y‖ ≤ ρ ‖X − Y‖ in the sup over φ of the M(φ)-norms, a norm
equivalent to the uniform one (M is bounded and uniformly positive), in which 𝒯 is closed.
By Banach's theorem there is exactly one continuous invariant graph X(φ + νh) = F(X(φ), φ)
in 𝒯; every orbit starting in the tube stays in it and approaches the torus by a factor ρ
per tick in these norms, so every fibre exponent is ≤ ln ρ / h.

(a) and (b) are checked on cells Φ (a metric cell, or half of one where a check fails, to
SPLITS halvings): (a) by the Taylor form in φ, d(Φ) ⊂ d(φ_c) + d′(φ_c)(Φ − φ_c)
+ ½ d″(Φ)(Φ − φ_c)², d and d′ at the centre, d″ enclosed over the cell (`phase`; that
evaluation decides every branch of F along X̃(Φ)); (b) with J the Jacobian enclosed over the
box holding the tube about X̃(Φ), J₀ its midpoint and N(s) the image cell's affine metric:
ρ²M(φ) − J₀ᵀN J₀ is affine in φ, so it suffices that ρ²M − J₀ᵀN J₀ − R ≻ 0 at both ends
of the cell (Cholesky in balls), R ∋ JᵀNJ − J₀ᵀNJ₀ enclosed over the cell; by convexity it
then holds on the whole cell, for every J of the enclosure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from flint import arb, arb_mat

from ...analysis.trajectory import reference_trajectory
from ...design import Design
from ..analysed_loops import CORE
from ..steady import AnalysedFlight, headings
from .balls import Tick, Undecided, ball_matrix, balls, positive_definite, precision, to_float, upper
from .orbit import cell_widths, norm_bound
from .phase import HARMONICS, PhaseTick, phase_tick
from .result import Progress, Step
from .torus import METRIC_HARMONICS, MetricField, Torus, fit_torus, metric_field, refine

__all__ = ["Cover", "cover", "torus_steps", "SPLITS", "Cell", "CELLS", "RADIUS", "RHO", "RHO_METRIC"]

SPLITS = 3  # halvings of a cell where a check fails


@dataclass(frozen=True)
class Cover:
    """The check's settings: N metric cells, the tube radius r and rate ρ."""

    cells: int
    radius: float
    rho: float


@dataclass(frozen=True)
class Cell:
    """An outcome: the check cells used and the largest figures, or why one failed."""

    checked: int
    defect: float       # the largest bound of ‖d‖_M found
    why: str = ""


PAD = 1e-9  # relative widening of each cell and of each image's search window


class _Pieces:
    """The affine metric on the N cells Φ_k = [kW, (k+1)W), W = 2π/N, centres φ_k exact balls."""

    def __init__(self, field: MetricField, cells: int):
        self.n, self.width, self.field = cells, 2 * math.pi / cells, field
        self._made: dict[int, tuple[arb, arb_mat, arb_mat]] = {}

    def _piece(self, k: int) -> tuple[arb, arb_mat, arb_mat]:
        """(φ_k, M_k, M′_k), made when first asked for (the last few kept)."""
        if k not in self._made:
            if len(self._made) > 64:
                self._made.pop(next(iter(self._made)))
            centre = (arb(k) + arb(0.5)) * 2 * arb.pi() / self.n
            at = float(centre.mid())
            self._made[k] = centre, ball_matrix(self.field.at(at)), ball_matrix(self.field.at(at, 1))
        return self._made[k]

    def centre(self, k: int) -> arb:
        return self._piece(k)[0]

    def over(self, k: int, offset: arb) -> arb_mat:
        """M_k + s M′_k for s in the ball `offset` (from the cell's centre)."""
        _, value, slope = self._piece(k)
        return value + offset * slope

    def images(self, low: float, high: float) -> list[tuple[int, arb]]:
        """The cells the phases [low, high] (not reduced) may meet, with each one's centre in
        the turn of those phases."""
        pad = PAD * self.width
        first, last = math.floor((low - pad) / self.width), math.floor((high + pad) / self.width)
        return [(k % self.n, self.centre(k % self.n) + 2 * arb.pi() * (k // self.n))
                for k in range(first, last + 1)]


class _Checker:
    """(a) and (b) on one cell of a given tube."""

    def __init__(self, phase: PhaseTick, tick: Tick, torus: Torus, params: np.ndarray,
                 pieces: _Pieces, cover: Cover):
        self.phase, self.tick, self.pieces, self.cover = phase, tick, pieces, cover
        self.coefficients = balls(torus.vector())
        self.params = balls(params)
        self.step = arb(torus.omega) * arb(torus.h)
        self.rest = [*self.params, arb(torus.omega), self.step]
        self.float_step = torus.step

    def check(self, piece: int, offset: float, half: float) -> tuple[float, str]:
        """(‖d‖_M's bound, "") when (a) and (b) hold on φ_piece + offset ± half, else
        (the bound or nan, why not)."""
        centre = self.pieces.centre(piece) + arb(offset)
        where = f"phase {float(centre.mid()):.6f} ± {half:.2g}"
        try:
            at = self.phase.at(centre, self.coefficients, self.rest)
            over = self.phase.along(centre + arb(0, half), self.coefficients, self.rest)
        except Undecided as why:
            return math.nan, f"{where}: {why}"
        defect = self._defect(at[2], at[3], over[4], half)
        images = self._images(centre, half)
        worst = max(norm_bound(defect, self.pieces.over(k, shift + arb(0, half))) for k, shift in images)
        if not arb(worst) <= (1 - arb(self.cover.rho)) * arb(self.cover.radius):
            return worst, (f"{where}: the defect {worst:.3g} exceeds (1 − ρ) r = "
                           f"{(1 - self.cover.rho) * self.cover.radius:.3g}")
        why = self._contraction(over[0], over[1], piece, offset, half, images)
        return worst, "" if why is None else f"{where}: {why}"

    def _images(self, centre: arb, half: float) -> list[tuple[int, arb]]:
        """The image cells k of the cell and the offset of its centre's image from φ_k."""
        mid = float(centre.mid()) + self.float_step
        return [(k, centre + self.step - image) for k, image in
                self.pieces.images(mid - half, mid + half)]

    def _defect(self, d: Sequence[arb], d1: Sequence[arb], d2: Sequence[arb], half: float) -> list[arb]:
        """d(Φ) by the Taylor form, the headings less their whole turns (decided at the centre)."""
        spread, square = arb(0, half), arb(half) * arb(half) * arb(0.5, 0.5)  # s, s² ∈ [0, half²]
        out = []
        for i, (v, v1, v2) in enumerate(zip(d, d1, d2)):
            if i in headings(CORE):
                v = v - 2 * arb.pi() * round(float(v.mid()) / (2 * math.pi))
            out.append(v + v1 * spread + v2 * square / 2)
        return out

    def _contraction(self, x: Sequence[arb], row: Sequence[arb], piece: int, offset: float,
                     half: float, images: list[tuple[int, arb]]) -> str | None:
        """(b) on the cell, or why not."""
        pieces, rho = self.pieces, arb(self.cover.rho)
        own = pieces.over(piece, arb(offset) + arb(0, half))
        box = [v + arb(0, w) for v, w in zip(x, cell_widths(own, self.cover.radius))]
        try:
            jacobian = self.tick.balls(box, row, self.params)[1]
        except Undecided as why:
            return f"the tube's Jacobian: {why}"
        mid = ball_matrix(to_float(jacobian))
        spread = jacobian - mid
        for k, shift in images:
            target = pieces.over(k, shift + arb(0, half))
            rest = spread.transpose() * target * mid + mid.transpose() * target * spread + \
                spread.transpose() * target * spread
            for end in (-half, half):
                test = rho * rho * pieces.over(piece, arb(offset) + arb(end)) - \
                    mid.transpose() * pieces.over(k, shift + arb(end)) * mid - rest
                pivot = positive_definite(test)
                if pivot is not None:
                    return (f"ρ²M − JᵀMJ ≻ 0 fails (Cholesky pivot {pivot}) towards cell {k}; "
                            f"the Jacobian's widest radius {_widest(jacobian):.2g}")
        return None


def _widest(m: arb_mat) -> float:
    return max(float(v.rad()) for row in m.tolist() for v in row)


def cover(phase: PhaseTick, tick: Tick, torus: Torus, params: np.ndarray, field: MetricField,
          settings: Cover, progress: Progress | None = None, only: Sequence[int] | None = None) -> Cell:
    """(a) and (b) over the N cells, or `only` those (a test's), each split up to SPLITS times
    where a check fails."""
    pieces = _Pieces(field, settings.cells)
    checker = _Checker(phase, tick, torus, params, pieces, settings)
    checked, worst = 0, 0.0
    for j in range(settings.cells) if only is None else only:
        pending = [(0.0, pieces.width / 2 * (1 + PAD), 0)]
        if positive_definite(pieces.over(j, arb(0, pending[0][1]))) is not None:
            return Cell(checked, worst, f"the metric is not positive definite on cell {j}")
        while pending:
            offset, half, depth = pending.pop()
            bound, why = checker.check(j, offset, half)
            checked += 1
            if why and depth < SPLITS:
                pending += [(offset + side * half / 2, half / 2 * (1 + PAD), depth + 1) for side in (-1, 1)]
            elif why:
                return Cell(checked, worst, why)
            else:
                worst = max(worst, bound)
        if progress is not None:
            progress(1, settings.cells, f"{checked} checks")
    return Cell(checked, worst)


CELLS = 100_000   # metric cells: W = 2π/N
RADIUS = 3e-6     # the tube's radius r in the metric's norm
RHO = 0.99995     # the proved rate per tick
RHO_METRIC = 0.9999  # the metric's weight ρ_M (ρ − ρ_M the margin (b) works in)


def _whole_laps(design: Design, omega: float) -> str | None:
    """Why the reference is not 2π-periodic in φ = ωt exactly (or None)."""
    frequencies = getattr(reference_trajectory(design), "frequencies", ())
    if not frequencies:
        return "the reference is not a formula of periodic functions of t"
    if any(f / omega != round(f / omega) for f in frequencies):
        return f"the reference's frequencies {list(frequencies)} are not whole multiples of ω = {omega:g}"
    return None


def torus_steps(design: Design, tick: Tick, flight: AnalysedFlight, lap_s: float, *, bits: int,
                progress: Progress | None = None, settings: Cover | None = None
                ) -> tuple[list[Step], int]:
    """The torus fitted and refined, then its invariance proved over phase cells (see the
    module's docstring); the cells used."""
    settings = settings or Cover(CELLS, RADIUS, RHO)
    phase, fitted = phase_tick(design), fit_torus(flight, lap_s)
    why = "the reference is not a formula in t" if phase is None else _whole_laps(design, fitted.omega)
    if why is not None:
        return [Step("torus fit", False, why)], 0
    torus, residual = refine(tick, flight, fitted)
    fit = Step("torus fit", True, f"an invariant torus X̃(φ) of {HARMONICS} harmonics fitted to "
               f"the steady flight and refined by collocation: one-tick defect {residual:.2g} "
               "(floating point, not an enclosure)",
               {"harmonics": HARMONICS, "float_defect": residual, "ticks_per_lap": lap_s / flight.h})
    field = metric_field(tick, flight, torus, RHO_METRIC)
    with precision(bits):
        found = cover(phase, tick, torus, flight.params, field, settings, progress)
    figures = {"rho": settings.rho, "tube_radius": settings.radius, "metric_cells": settings.cells,
               "cell_width": 2 * math.pi / settings.cells, "checks": found.checked,
               "defect_bound": found.defect, "metric_rho": RHO_METRIC,
               "metric_harmonics": METRIC_HARMONICS}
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
