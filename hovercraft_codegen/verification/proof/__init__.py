"""`verify --prove`: the sampled loop's steady nominal flight proved in ball arithmetic
(python-flint's arb), on the same closed tick the certificate flies and the C runs.

A constant reference (a hover): the fixed point, its neutral pair and the transverse
contraction (`hover`); a lap of whole ticks: the periodic flight's tube and lap map
(`orbit`); otherwise a quasi-periodic flight: its torus fitted and refined with its metric
field (`torus`), the tick composed with it as a function of the phase (`phase`), and the
invariant torus proved by the graph transform over phase cells (`graph`). A claim not
proved says which step failed and why; it is "not proved", never "unstable".
Deterministic: fixed precision, box, radii and cells, stated in the result.
"""

from __future__ import annotations

import importlib.util
import math
import time

import numpy as np

from ...design import Design
from ...errors import HovercraftError
from ...simulation.verdict import divergence_bound
from .result import Progress, Proof, Step, not_proved

__all__ = ["available", "require", "prove", "Proof", "Step", "BITS", "BOX", "INSTALL"]

BITS = 128     # arb's working precision
BOX = 0.1      # the hover's Krawczyk box: ± this about the fixed point, in the mirror's subspace
INSTALL = "pip install '.[prove]'"


def available() -> bool:
    """Whether python-flint (the prover's ball arithmetic) is installed."""
    return importlib.util.find_spec("flint") is not None


def require() -> None:
    """Refuse, as unusable input, a proof asked for without python-flint."""
    if not available():
        raise HovercraftError(f"needs python-flint, which is not installed: {INSTALL}",
                              parameter="prove")


def _lost(flight, design: Design) -> str | None:
    """Why the nominal flight is lost within the design's steady_from (or None)."""
    ticks = max(1, int(round(design.simulation.steady_from / flight.h)))
    out = flight.window(ticks)[0]
    bound = divergence_bound(design)
    if not np.all(np.isfinite(out)):
        return f"the flight is lost: non-finite values by t = {flight.t:.4g} s"
    late = float(out[0, -(ticks // 4 or 1):].max())  # the transient may pass the bound
    if late > bound:
        return (f"the flight is lost: ‖z1‖ reaches {late:.3g} m by t = {flight.t:.4g} s "
                f"(bound {bound:.3g} m)")
    return None


def _hover(design: Design, flight, bits: int, box: float, metric: np.ndarray | None) -> Proof:
    from .balls import closed_tick
    from .hover import fixed_point_steps

    delta = design.controller.delta
    if delta[1] != 0:
        return not_proved("fixed point", "mirror", "δ has a y component: the loop has no mirror "
                          "symmetry to isolate its fixed point in", bits)
    r = np.append(flight.r(np.array([0.0]))[0], 0.0)
    steps = fixed_point_steps(closed_tick(design.simulation.substeps), r, flight.params,
                              float(delta[0]), flight.h, bits=bits, radius=box, metric=metric)
    return Proof("fixed point", tuple(steps), bits, f"ũ ± {box:g} in the mirror's fixed subspace", 1)


def _flight_kind(design: Design, flight) -> str:
    from ..sampled import autonomous

    return "fixed point" if autonomous(design) else "periodic" if flight.period_ticks else "quasi-periodic"


def prove(design: Design, *, bits: int = BITS, box: float = BOX, metric: np.ndarray | None = None,
          progress: Progress | None = None, cover=None) -> Proof:
    """The proof of the design's steady nominal flight (see the module's docstring).
    metric: the hover's transverse metric P instead of the one solved for (a test's);
    cover: the torus's cells, radius and ρ (`graph.Cover`) instead of the default."""
    from ..sampled import nominal_flight, reference_period

    start = time.perf_counter()
    flight = nominal_flight(design)
    kind = _flight_kind(design, flight)
    if flight.size != 15:
        proof = not_proved(kind, "steady flight", "the prover flies no measurement delay (the "
                           "nominal scenario has one)", bits)
    elif (why := _lost(flight, design)) is not None:
        proof = not_proved(kind, "steady flight", why, bits)
    elif kind == "fixed point":
        proof = _hover(design, flight, bits, box, metric)
    else:
        proof = _cyclic(design, flight, kind, bits, reference_period(design), progress, cover)
    return Proof(proof.flight, proof.steps, proof.precision_bits, proof.box, proof.cells,
                 time.perf_counter() - start)


def _cyclic(design: Design, flight, kind: str, bits: int, lap_s: float | None,
            progress: Progress | None, cover=None) -> Proof:
    from .balls import closed_tick
    from .graph import torus_steps
    from .orbit import RADII, periodic_steps

    tick = closed_tick(design.simulation.substeps)
    if kind == "periodic":
        steps, cells = periodic_steps(tick, flight, flight.period_ticks, bits=bits, settle_s=0.0,
                                      progress=progress)
        radius = next((s.figures.get("tube_radius") for s in steps if s.name == "tube"), None)
        return Proof(kind, tuple(steps), bits, f"the tube ‖x − X_k‖_(P_k) ≤ r, r tried in "
                     f"{list(RADII)}" + (f", proved at {radius:g}" if radius else ""), cells)
    if lap_s is None or not math.isfinite(lap_s):
        return not_proved(kind, "steady flight", "the reference has no period", bits)
    steps, cells = torus_steps(design, tick, flight, bits=bits, progress=progress, settings=cover)
    radius = next((s.figures.get("tube_radius") for s in steps if s.name == "invariant torus"), None)
    return Proof(kind, tuple(steps), bits, "the tube ‖X(φ) − X̃(φ)‖_M(φ) ≤ r over the phase"
                 + (f", r = {radius:g}" if radius else ""), cells)
