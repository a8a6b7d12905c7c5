"""The outcome of `tune`: the re-checked winner as a design file, a markdown report with the
paper's gains and the tuned gains side by side, and the Pareto front as PNG."""

from __future__ import annotations

import contextlib
import io
from collections.abc import Sequence
from pathlib import Path

from ..analysis.conditions import certify
from ..analysis.discretise import discretise
from ..design import Design, dump_design
from ..emit.codegen import render
from ..errors import VerdictError
from ..outputs import output_files
from ..simulation.sim import simulate
from ..tuning.search import TuneResult, candidate_design, pareto_front
from ..verification.report import verify
from .simulation import DPI, beside, write_png

__all__ = ["write_tuned", "tuned_outputs", "tuned_contents", "side_by_side", "recheck"]

REPORT_DURATION = 200.0  # s of simulated flight per design in the comparison


def recheck(design: Design) -> None:
    """The same checks as `verify` (exit 0) and `generate` (a stable sampled observer)."""
    report = verify(design)
    if not report["passed"]:
        failed = ", ".join(c["name"] for c in report["checks"] if not c["passed"])
        raise VerdictError(f"the tuned design fails re-verification: {failed}")
    render(design)


def _column(design: Design) -> dict[str, str]:
    cert = certify(design)
    bound = cert.conditions.best_ultimate_bound
    nominal = simulate(design, duration=REPORT_DURATION).summary
    disturbed = simulate(design, duration=REPORT_DURATION, scenario="experiment").summary
    c, o = design.controller, design.observer
    return {
        "gains k1, k2, k3": f"{c.k1:.4g}, {c.k2:.4g}, {c.k3:.4g}",
        "σ_v, σ_ω, ζ_v, ζ_ω": f"{o.sigma_v:.4g}, {o.sigma_omega:.4g}, {o.zeta_v:.4g}, "
                             f"{o.zeta_omega:.4g}",
        "certified bound on ‖z‖": "no certificate" if bound is None else f"{bound:.4g}",
        "λ_max(Q_v)": f"{cert.q_v.lambda_max:.4g}",
        "λ_max(Q_ω)": f"{cert.q_w.lambda_max:.4g}",
        "RMSE ‖z1‖ nominal / experiment (m)": f"{nominal['rmse_z1']:.4f} / "
                                             f"{disturbed['rmse_z1']:.4f}",
        "RMSE ‖ṽ‖ nominal / experiment (m/s)": f"{nominal['rmse_vtilde']:.5f} / "
                                              f"{disturbed['rmse_vtilde']:.5f}",
        "peak \\|T\\| (N)": f"{max(nominal['peak_thrust'], disturbed['peak_thrust']):.3f}",
        "peak \\|τ\\| (N m)": f"{max(nominal['peak_torque'], disturbed['peak_torque']):.4f}",
        "discrete spectral radius": f"{discretise(design).spectral_radius:.6f}",
    }


def side_by_side(original: Design, tuned: Design) -> list[str]:
    """Markdown table: the original (paper's) gains against the tuned gains, simulated with
    the generated C of each."""
    left, right = _column(original), _column(tuned)
    lines = ["| | original gains | tuned gains |", "|---|---|---|"]
    return lines + [f"| {key} | {left[key]} | {right[key]} |" for key in left]


def _pareto_plot(result: TuneResult) -> bytes:
    """The plot as PNG; a Figure of its own, so pyplot (and its GUI machinery) is not imported."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

    eligible = [c for c in result.candidates if c.eligible]
    front = pareto_front(result.candidates)
    fig = Figure(figsize=(6, 4.5), dpi=DPI)
    ax = fig.subplots()
    ax.scatter([c.bound for c in eligible], [c.simulated["nominal"]["rmse_z1"] for c in eligible],
               s=12, alpha=0.5, label="certified, stable, flights pass")
    ax.plot([c.bound for c in front], [c.simulated["nominal"]["rmse_z1"] for c in front], "r.-",
            label="Pareto front")
    if result.winner is not None:
        ax.plot(result.winner.bound, result.winner.simulated["nominal"]["rmse_z1"], "k*", ms=12,
                label="chosen (smallest bound)")
    ax.set(xscale="log", xlabel="certified ultimate bound on ‖z‖",
           ylabel="simulated RMSE ‖z1‖, nominal (m)", title="Certificate vs performance")
    ax.legend(fontsize=8)
    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))  # 1, 2, 5 per decade, as
    ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))          # plain numbers
    ax.xaxis.set_minor_formatter(NullFormatter())
    png = io.BytesIO()
    write_png(fig, png)
    return png.getvalue()


def tuned_outputs(out: Path) -> list[Path]:
    """The files `tune --out out` writes: the design, its report, the Pareto plot."""
    return [out, out.with_name(out.stem + "_report.md"), out.with_name(out.stem + "_pareto.png")]


def tuned_contents(design: Design, result: TuneResult, out: Path, seed: int,
                   budget: int) -> list[bytes]:
    """Re-check the winner, then the bytes of each of `tuned_outputs(out)`."""
    if result.winner is None:
        raise VerdictError(f"no candidate of {len(result.candidates)} is certified, stable and "
                           "within the limits; raise the budget or free more gains")
    tuned = candidate_design(design, result.winner.gains)
    drawn = beside(lambda: _pareto_plot(result))  # drawn while the winner is re-checked
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            recheck(tuned)
    except BaseException:
        with contextlib.suppress(Exception):  # the re-check's error is the one to report
            drawn()
        raise
    header = (f"Tuned by hovercraft-codegen tune from {design.source} (seed {seed}, budget "
              f"{budget}, free: {', '.join(result.free)}).\nCertified ultimate bound on ‖z‖: "
              f"{result.winner.bound:.6g}.")
    counts = (sum(c.feasible for c in result.candidates), sum(c.stable for c in result.candidates),
              sum(c.eligible for c in result.candidates))
    plot = tuned_outputs(out)[2]
    lines = [f"# Tuning of `{design.source}`", "",
             f"{len(result.candidates)} candidates evaluated ({result.executor}): {counts[0]} "
             f"certified, {counts[1]} with a stable sampled observer, {counts[2]} whose flights "
             f"also pass the simulation verdict. Winner re-checked with `verify` (exit 0) and "
             f"accepted by `generate`.", "",
             *side_by_side(design, tuned), "",
             f"![Pareto front]({plot.name})", ""]
    return [dump_design(tuned, header).encode(), "\n".join(lines).encode(), drawn()]


def write_tuned(design: Design, result: TuneResult, out: Path, seed: int, budget: int,
                *, into: Sequence[Path] | None = None) -> list[Path]:
    """Re-check the winner, then write tuned.toml, its report and the Pareto plot, all or
    none (atomically), or into the given temporary files `into` (one per output)."""
    targets = tuned_outputs(out)
    with output_files([] if into is not None else targets) as temporaries:
        for path, content in zip(into or temporaries, tuned_contents(design, result, out, seed,
                                                                      budget)):
            path.write_bytes(content)
    return targets
