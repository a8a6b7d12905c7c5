"""The sampled loop's certificate as the report shows it: the `sampled` and `limits`
sections of the JSON report (rounded, JSON-ready) and their lines in the text report."""

from __future__ import annotations

import math

from ..design import Design
from .sampled import MAX_DELAY, RATE_RESOLUTION_HZ, RATIO_SPAN, SampledCertificate
from .steady import CLASS_TEXT, STABLE, TOLERANCE

__all__ = ["sampled_entry", "limits_entry", "render_sampled"]


def _rounded(value: float | None, digits: int = 4) -> float | None:
    return None if value is None or not math.isfinite(value) else float(f"{value:.{digits}g}")


def sampled_entry(cert: SampledCertificate) -> dict:
    """The report's `sampled` section (JSON-ready)."""
    n, c = cert.nominal, cert.continuous
    pair = lambda m: None if m is None else [_rounded(v) for v in m]  # noqa: E731
    return {
        "stable": n.stable, "kind": n.kind, "steady_flight": n.steady, "reason": n.reason,
        "rate_hz": cert.rate_hz, "measure": n.measure, "neutral_directions": n.neutral_directions,
        "period_laps": n.laps or None, "multipliers": [_rounded(v, 6) for v in n.multipliers],
        "peak_z1": _rounded(n.peak_z1), "saturated_fraction": _rounded(n.saturated_fraction),
        "discretisation": cert.discretisation,
        "exponent_per_s": _rounded(n.exponent), "exponents_per_s": [_rounded(v) for v in n.exponents],
        "converged": n.converged, "tolerance_per_s": TOLERANCE, "horizon_s": _rounded(n.horizon_s),
        "window_s": _rounded(cert.window_s), "reference_periodic": cert.periodic,
        "continuous_exponent_per_s": _rounded(c.exponent), "continuous_reason": c.reason,
        "min_rate_hz": _rounded(cert.min_rate_hz), "max_rate_tried_hz": cert.max_rate_tried_hz,
        "delay_margin_samples": cert.delay_margin_samples,
        "mass_margin": pair(cert.mass_margin), "inertia_margin": pair(cert.inertia_margin),
        "ratio_span": [1 / RATIO_SPAN, RATIO_SPAN], "max_delay_tried": MAX_DELAY,
        "scenario_delays": {name: {"samples": d, "within_margin": cert.delay_margin_samples
                                   is not None and d <= cert.delay_margin_samples}
                            for name, d in cert.scenario_delays.items()},
    }


def limits_entry(design: Design, cert: SampledCertificate) -> dict:
    """The report's `limits` section: the steady nominal flight's commands against [limits]."""
    n, lim = cert.nominal, design.limits
    thrust_margin = min(lim.thrust_max - n.thrust_range[1], n.thrust_range[0] - lim.thrust_min)
    torque_margin = lim.torque_max - n.peak_torque
    known = n.stable and math.isfinite(n.peak_thrust)
    return {
        "peak_thrust": _rounded(n.peak_thrust), "peak_torque": _rounded(n.peak_torque),
        "thrust_range": [_rounded(v) for v in n.thrust_range],
        "thrust_limits": [_limit(lim.thrust_min), _limit(lim.thrust_max)],
        "torque_limit": _limit(lim.torque_max),
        "thrust_margin": _rounded(thrust_margin) if known else None,
        "torque_margin": _rounded(torque_margin) if known else None,
        "within": bool(known and thrust_margin >= 0 and torque_margin >= 0),
    }


def _limit(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _span(margin: list[float]) -> str:
    """[low, high], an end of the search marked as a bound (≤ low, ≥ high)."""
    low, high = margin
    return (f"[{'≤ ' if low <= 1 / RATIO_SPAN else ''}{low:g}, "
            f"{'≥ ' if high >= RATIO_SPAN else ''}{high:g}]")


def render_sampled(sampled: dict, limits: dict) -> list[str]:
    """The report's lines for the loop that flies."""
    s, lim = sampled, limits
    head = (f"the loop that flies ({s['rate_hz']:g} Hz, {s['discretisation']} observer, RK4 plant "
            f"with the command held, saturation), along its steady nominal flight:")
    window = (f"over whole reference periods of {s['window_s']:g} s" if s["reference_periodic"]
              else f"the reference is not periodic: over windows of {s['window_s']:g} s")
    lines = [head, f"  {CLASS_TEXT[s['kind']]}: {s['reason']}"]
    if s["exponent_per_s"] is not None:
        kind = ("leading exponents transverse to the orbit (orbital stability)"
                if s["measure"] == "orbital" else "leading exponents from the Floquet "
                f"multipliers {s['multipliers']}" if s["measure"] == "floquet"
                else "leading Lyapunov exponents")
        lines += [f"  {kind} {s['exponents_per_s']} /s ({window}); "
                  f"continuous-time loop {s['continuous_exponent_per_s']} /s"]
    rate = ("none up to " + f"{s['max_rate_tried_hz']:g} Hz" if s["min_rate_hz"] is None else
            f"{s['min_rate_hz']:g} Hz (bisection to {RATE_RESOLUTION_HZ:g} Hz, "
            f"{s['discretisation']} observer)")
    kept = "stable" if s["kind"] == STABLE else "bounded"
    lines += [f"  lowest rate kept {kept}: {rate}"]
    if s["delay_margin_samples"] is not None:
        delays = "; ".join(f"scenario {k}: {v['samples']}, "
                           f"{'within' if v['within_margin'] else 'BEYOND'}"
                           for k, v in s["scenario_delays"].items())
        lines += [f"  measurement delay margin (kept {kept}): {s['delay_margin_samples']} samples "
                  f"({s['delay_margin_samples'] / s['rate_hz'] * 1e3:.0f} ms)"
                  + (f"; {delays}" if delays else ""),
                  f"  plant/design ratios kept {kept}, controller unchanged (searched in "
                  f"[{1 / RATIO_SPAN:g}, {RATIO_SPAN:g}]): mass {_span(s['mass_margin'])}, "
                  f"inertia {_span(s['inertia_margin'])}"]
    if lim["thrust_margin"] is not None:
        lines += [f"limits: steady T in {lim['thrust_range']} N against {lim['thrust_limits']} "
                  f"(margin {lim['thrust_margin']:g} N), peak |τ| {lim['peak_torque']:g} N m "
                  f"against {lim['torque_limit']} (margin {lim['torque_margin']:g} N m): "
                  f"{'within' if lim['within'] else 'OUTSIDE'}"]
    else:
        lines += ["limits: unknown, the nominal flight is lost"]
    return lines
