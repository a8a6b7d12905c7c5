"""The outcome of `tune`: the winner as a design file, a markdown report (the design's gains
and the winner's side by side, the candidates passed over and why, the count each
constraint ruled out), every candidate as CSV, the Pareto front as JSON, the Pareto plot
and the hypervolume against evaluations as PNG."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path

from ..analysis.conditions import certify
from ..analysis.discretise import discretise
from ..design import Design, dump_design
from ..errors import VerdictError
from ..outputs import output_files, strict_json
from ..simulation.sim import simulate
from ..tuning.front import HV_REFERENCE, hypervolume, hypervolume_history, pareto_front
from ..tuning.search import SEARCHED, Candidate, TuneResult, candidate_design, fly_candidates
from ..tuning.select import CONSTRAINTS, Selection, ruled_out
from .drawing import DPI, beside, write_png

__all__ = ["write_tuned", "tuned_outputs", "tuned_contents", "side_by_side", "no_winner",
           "candidate_rows"]

REPORT_DURATION = 200.0  # s of simulated flight per design in the comparison
HV_STEP = 10  # candidates between the hypervolume figure's points


def _column(design: Design, names: Sequence[str]) -> dict[str, str]:
    cert = certify(design)
    bound = cert.conditions.best_ultimate_bound
    flights = [simulate(design, duration=REPORT_DURATION, scenario=n).summary for n in names]
    c, o, each = design.controller, design.observer, " / ".join(names)
    joined = lambda key, form: " / ".join(format(f.as_json()[key], form) for f in flights)  # noqa: E731
    return {
        "gains k1, k2, k3": f"{c.k1:.4g}, {c.k2:.4g}, {c.k3:.4g}",
        "σ_v, σ_ω, ζ_v, ζ_ω": f"{o.sigma_v:.4g}, {o.sigma_omega:.4g}, {o.zeta_v:.4g}, "
                             f"{o.zeta_omega:.4g}",
        "certified bound on ‖z‖": "no certificate" if bound is None else f"{bound:.4g}",
        "λ_max(Q_v)": f"{cert.q_v.lambda_max:.4g}",
        "λ_max(Q_ω)": f"{cert.q_w.lambda_max:.4g}",
        f"RMSE ‖z1‖ {each} (m)": joined("rmse_z1", ".4f"),
        f"RMSE ‖ṽ‖ {each} (m/s)": joined("rmse_vtilde", ".5f"),
        "peak \\|T\\| (N)": f"{max(f['peak_thrust'] for f in flights):.3f}",
        "peak \\|τ\\| (N m)": f"{max(f['peak_torque'] for f in flights):.4f}",
        "discrete spectral radius": f"{discretise(design).spectral_radius:.6f}",
    }


def side_by_side(original: Design, tuned: Design) -> list[str]:
    """Markdown table: the original gains against the tuned gains, simulated for
    REPORT_DURATION with the generated C of each in the design's tuning scenarios."""
    names = original.tuning.scenarios
    left, right = _column(original, names), _column(tuned, names)
    lines = [f"| {REPORT_DURATION:g} s flights | original gains | tuned gains |", "|---|---|---|"]
    return lines + [f"| {key} | {left[key]} | {right[key]} |" for key in left]


def _original_rmse(design: Design) -> float:
    """The design's own gains flown as the candidates are (they may have no certificate)."""
    flights = fly_candidates(design, [design], [discretise(design)])[0]
    return max(f.rmse_z1 for f in flights.values())


def _gains_text(c: Candidate) -> str:
    return "\n".join(f"{name} = {c.gains[name]:.4g}" for name in SEARCHED)


def _pareto_plot(result: TuneResult, winner: Candidate, original: tuple[float, float | None],
                 objective: str) -> bytes:
    """The plot as PNG; a Figure of its own, so pyplot (and its GUI machinery) is not imported."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

    screened = [c for c in result.candidates if c.screened]
    front = pareto_front(result.candidates)
    fig = Figure(figsize=(7, 5), dpi=DPI)
    ax = fig.subplots()
    ax.scatter([c.bound for c in screened], [c.rmse for c in screened], s=10, alpha=0.4,
               label="certified, stable observer, flights pass")
    ax.plot([c.bound for c in front], [c.rmse for c in front], "r.-", label="Pareto front")
    ax.plot(winner.bound, winner.rmse, "k*", ms=14, label=f"winner ({objective})")
    ax.annotate(_gains_text(winner), (winner.bound, winner.rmse), xytext=(0.98, 0.97),
                textcoords="axes fraction", ha="right", va="top", fontsize=8, family="monospace",
                bbox={"boxstyle": "round", "fc": "white", "ec": "0.5"},
                arrowprops={"arrowstyle": "->", "color": "0.4"})
    rmse, bound = original
    if bound is not None:
        ax.plot(bound, rmse, "gD", ms=8, label="the design's own gains")
    else:
        ax.axhline(rmse, color="g", ls="--", lw=1,
                   label=f"the design's own gains (no certificate): {rmse:.4f} m")
    ax.set(xscale="log", xlabel="certified ultimate bound on ‖z‖",
           ylabel="worst-scenario steady RMSE ‖z1‖ (m)",
           title=f"{len(result.candidates)} candidates: certificate against tracking")
    ax.legend(fontsize=8, loc="upper center", framealpha=0.85)
    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))  # 1, 2, 5 per decade, as
    ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))          # plain numbers
    ax.xaxis.set_minor_formatter(NullFormatter())
    return _png(fig)


def _hypervolume_plot(result: TuneResult, strategy: str) -> bytes:
    from matplotlib.figure import Figure

    history = hypervolume_history(result.candidates, HV_STEP)
    fig = Figure(figsize=(6, 4), dpi=DPI)
    ax = fig.subplots()
    ax.plot([n for n, _ in history], [v for _, v in history], "o-", ms=4)
    ax.set(xlabel="candidates evaluated", ylabel="hypervolume (m × decades of the bound)",
           title=f"Front's hypervolume ({strategy}; reference RMSE {HV_REFERENCE[0]:g} m, "
                 f"bound 1e{HV_REFERENCE[1]:g})")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    return _png(fig)


def _png(fig) -> bytes:
    png = io.BytesIO()
    write_png(fig, png)
    return png.getvalue()


def tuned_outputs(out: Path) -> list[Path]:
    """The files `tune --out out` writes: the design, its report, the candidates, the front,
    the Pareto plot and the hypervolume figure."""
    return [out, *(out.with_name(out.stem + suffix) for suffix in (
        "_report.md", "_candidates.csv", "_pareto.json", "_pareto.png", "_hypervolume.png"))]


def _number(value: float | None) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.6g}"


def candidate_rows(design: Design, candidates: Sequence[Candidate]) -> list[dict[str, str]]:
    """One row per candidate: gains, objectives, constraint values, eligible yes/no (empty:
    not measured, e.g. the flights of an uncertified candidate)."""
    return [{"candidate": str(i), **{g: f"{c.gains[g]:.6g}" for g in SEARCHED},
             **_objective_cells(design, c), **_constraint_cells(c)}
            for i, c in enumerate(candidates)]


def _objective_cells(design: Design, c: Candidate) -> dict[str, str]:
    flown = {f"rmse_z1_{n}": _number(c.simulated[n].rmse_z1 if c.simulated else None)
             for n in design.tuning.scenarios}
    return {"rmse_z1_worst": _number(c.rmse), **flown, "bound": _number(c.bound),
            "steady_peak_thrust": _number(c.peaks[0]), "steady_peak_torque": _number(c.peaks[1])}


def _constraint_cells(c: Candidate) -> dict[str, str]:
    s = c.sampled
    checked = lambda value: "" if s is None else value  # noqa: E731
    return {"min_theta": _number(c.min_theta), "theorem3": _yes(c.feasible),
            "spectral_radius": _number(c.spectral_radius), "observer": _yes(c.stable),
            "flights": _yes(c.flies) if c.simulated else "",
            "failed_other_scenarios": " ".join(n for n, v in c.guards.items() if v != "pass"),
            "sampled": checked(s and _yes(s.stable)), "limits": checked(s and _yes(s.limits_within)),
            "delay_margin_samples": checked(s and _number(s.delay_margin)),
            "min_rate_hz": checked(s and _number(s.min_rate_hz)),
            "recheck": checked(s and (s.recheck or "")),
            "eligible": _yes(c.eligible) if s is not None or not c.screened else "not checked"}


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _csv(design: Design, candidates: Sequence[Candidate]) -> bytes:
    rows = candidate_rows(design, candidates)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return text.getvalue().encode()


def _front_json(result: TuneResult, selection: Selection) -> bytes:
    index = {id(c): i for i, c in enumerate(selection.candidates)}
    front = pareto_front(selection.candidates)
    entries = [{"candidate": index[id(c)], "gains": c.gains, "rmse_z1": c.rmse, "bound": c.bound,
                "steady_peak_thrust": c.peaks[0], "steady_peak_torque": c.peaks[1],
                "eligible": None if c.sampled is None else c.eligible,
                "winner": c is selection.winner} for c in front]
    data = {"objectives": ["worst-scenario steady RMSE ‖z1‖ (m)", "certified bound on ‖z‖"],
            "hypervolume": hypervolume(front), "hypervolume_reference": list(HV_REFERENCE),
            "front": entries}
    return (strict_json(json.loads(json.dumps(data))) + "\n").encode()


def no_winner(design: Design, selection: Selection) -> str:
    """Why no candidate won: the count each constraint ruled out, on one line."""
    counts = ruled_out(selection)
    checked = sum(c.sampled is not None for c in selection.candidates)
    unchecked = sum(c.screened for c in selection.candidates) - checked
    cap = (f"; {unchecked} more passed the screens but only the best {checked} are checked "
           "([tuning] checks)" if unchecked and checked == design.tuning.checks else "")
    return (f"no eligible candidate of {len(selection.candidates)} ({checked} given the sampled "
            "certificate); ruled out by " + ", ".join(f"{n} {k}" for n, k in counts.items())
            + cap)


def _report(design: Design, result: TuneResult, selection: Selection, tuned: Design,
            header: dict[str, str], paths: list[Path]) -> bytes:
    counts = ruled_out(selection)
    w = selection.winner
    lines = [f"# Tuning of `{design.source}`", "",
             f"{len(result.candidates)} candidates ({header['strategy']}, seed {header['seed']}, "
             f"{result.executor}; free: {', '.join(result.free)}). Objective "
             f"`{header['objective']}`. The winner, candidate "
             f"{selection.candidates.index(w)}, passed `verify` and every tuning flight over "
             f"{design.simulation.duration:g} s ({', '.join(design.tuning.scenarios)}).", "",
             *([f"Where the candidates ran: {result.note}.", ""] if result.note else []),
             "| constraint | candidates ruled out |", "|---|---|",
             *(f"| {n}: {CONSTRAINTS[n]} | {k} |" for n, k in counts.items()), ""]
    if selection.passed_over:
        lines += ["Passed over (ranked above the winner):", ""]
        lines += [f"- candidate {selection.candidates.index(c)} (RMSE {c.rmse:.4f} m, bound "
                  f"{c.bound:.4g}): {why}" for c, why in selection.passed_over] + [""]
    lines += [f"Winner: worst-scenario RMSE ‖z1‖ {w.rmse:.4f} m (40 s flights), certified bound "
              f"{w.bound:.4g}, delay margin {w.sampled.delay_margin} samples, lowest stable rate "
              f"{w.sampled.min_rate_hz:.3g} Hz.", "", *side_by_side(design, tuned), "",
              f"![Pareto front]({paths[4].name})", "", f"![Hypervolume]({paths[5].name})", ""]
    return "\n".join(lines).encode()


def tuned_contents(design: Design, result: TuneResult, selection: Selection, out: Path,
                   header: dict[str, str]) -> list[bytes]:
    """The bytes of each of `tuned_outputs(out)`; VerdictError when nothing won."""
    if selection.winner is None:
        raise VerdictError(no_winner(design, selection))
    w = selection.winner
    tuned = candidate_design(design, w.gains)
    cert = certify(design).conditions.best_ultimate_bound
    original = (_original_rmse(design), cert)
    pareto = beside(lambda: _pareto_plot(result, w, original, header["objective"]))
    paths = tuned_outputs(out)
    comment = (f"Tuned by hovercraft-codegen tune from {design.source} ({header['strategy']}, "
               f"seed {header['seed']}, budget {header['budget']}, objective "
               f"{header['objective']}, free: {', '.join(result.free)}).\nCertified ultimate "
               f"bound on ‖z‖: {w.bound:.6g}; worst-scenario RMSE ‖z1‖ {w.rmse:.4f} m.")
    report = _report(design, result, selection, tuned, header, paths)
    return [dump_design(tuned, comment).encode(), report, _csv(design, selection.candidates),
            _front_json(result, selection), pareto(),
            _hypervolume_plot(result, header["strategy"])]


def write_tuned(design: Design, result: TuneResult, selection: Selection, out: Path,
                header: dict[str, str], *, into: Sequence[Path] | None = None) -> list[Path]:
    """Write the outputs of `tune`, all or none (atomically), or into the given temporary
    files `into` (one per output)."""
    targets = tuned_outputs(out)
    with output_files([] if into is not None else targets) as temporaries:
        for path, content in zip(into or temporaries, tuned_contents(design, result, selection,
                                                                      out, header)):
            path.write_bytes(content)
    return targets
