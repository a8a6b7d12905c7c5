"""Processor-in-the-loop: the same flight twice, once with the Cortex-M4F firmware on the
emulated core closing the loop, once with the host's double build, then the cost on the
target and a verdict.

The verdict judges the firmware on the host's exact inputs: the measurements of the host's
closed-loop flight replayed through the target, open loop, its commands against the host's
within REPLAY_TOLERANCE of the command limits (absolute: float32 rounding of the step and its
accumulation through the observer, a few thousand units in the last place of the limit).
The two closed loops drift apart (a chaotic or slowly contracting flight amplifies the first
rounding difference); their differences are reported beside it, as information.
It also fails for a soft-double routine reachable from the controller, the worst cycle
estimate (flash bound) beyond the loop period, the stack beyond its reserve, no worst-case
bound (wcet.py) or a bound below a measured call, or a bounded tick beyond the period.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..design import Design, DesignError
from ..layout import COASTING, SAFE
from ..simulation.controller import controller_for, generated_for
from ..simulation.sim import SimulationResult, run
from .cost import TraceCost, Watched, parse_trace
from .firmware import build_firmware
from .image import ENTRY_POINTS, Image
from .link import LinkMismatch, TargetSession
from .target import TargetController
from .wcet import ENTRIES, bound_failures, library_watch, measured_calls
from .wcet import summary as worst_case_summary

__all__ = ["PilResult", "fly", "REPLAY_TOLERANCE", "replay_tolerance", "CLOCK_HZ",
           "TRACE_AGREEMENT"]

FLOAT32_EPS = float(np.finfo(np.float32).eps)
REPLAY_ULPS = 4096  # units in the last place of the limit
REPLAY_TOLERANCE = REPLAY_ULPS * FLOAT32_EPS  # of the command's limit, ≈ 4.9e-4
CLOCK_HZ = 168e6
TRACE_AGREEMENT = 8  # instructions of call overhead allowed between SysTick and the trace


@dataclass(frozen=True)
class PilResult:
    """Both flights, what the target cost, and the verdict."""

    target: SimulationResult
    host: SimulationResult
    replayed: np.ndarray                # (K, 2) the target's commands on the host's measurements
    reference_instructions: np.ndarray  # (K,) per tick, counted by SysTick
    step_instructions: np.ndarray       # (K,)
    trace: TraceCost                    # per call, from the execution trace
    image: Image
    stack_bytes: int
    stack_reserved: int
    soft_double: list[str]
    summary: dict


def _stats(values: np.ndarray) -> dict[str, float] | None:
    if values.size == 0:
        return None
    return {"min": float(values.min()), "mean": float(values.mean()), "max": float(values.max())}


def _by_path(step: np.ndarray, status: np.ndarray) -> dict[str, dict[str, float] | None]:
    """Instructions per step on each of its paths: a measurement taken, coasting without
    one, the safe command (None for a path the flight did not take)."""
    flags = status.astype(int)
    coasting, safe = flags & COASTING != 0, flags & SAFE != 0
    return {"measured": _stats(step[~coasting & ~safe]), "coasting": _stats(step[coasting]),
            "safe": _stats(step[safe])}


NAMES = ("T", "tau")


def replay_tolerance(design: Design, host: SimulationResult) -> tuple[float, float]:
    """The absolute tolerance of T (N) and τ (N m): REPLAY_TOLERANCE of the limit, of the
    host flight's peak command where the limit is infinite (at least 1)."""
    lim = design.limits
    limits = (max(abs(lim.thrust_min), abs(lim.thrust_max)), lim.torque_max)
    peaks = np.abs(host.command).max(axis=0)
    return tuple(REPLAY_TOLERANCE * (limit if math.isfinite(limit) else max(float(peak), 1.0))
                 for limit, peak in zip(limits, peaks))


def _replay(replayed: np.ndarray, host: SimulationResult,
            tolerance: tuple[float, float]) -> dict:
    """The target's commands on the host's measurements against the host's (absolute)."""
    difference = np.abs(replayed - host.command).max(axis=0)
    return {"max_replay_difference": dict(zip(NAMES, map(float, difference))),
            "replay_tolerance": dict(zip(NAMES, tolerance))}


def _drift(target: SimulationResult, host: SimulationResult) -> dict:
    """How far the two closed loops drift apart (information, not the verdict)."""
    scale = np.maximum(np.abs(host.command), 1.0)
    command = np.abs(target.command - host.command) / scale
    position = np.hypot(*(target.state[:, :2] - host.state[:, :2]).T)
    return {
        "max_command_difference": dict(zip(NAMES, map(float, command.max(axis=0)))),
        "rms_command_difference": dict(zip(NAMES, map(float, np.sqrt(np.mean(command**2, axis=0))))),
        "max_position_difference_m": float(position.max()),
        "rms_position_difference_m": float(np.sqrt(np.mean(position**2))),
        "status_mismatches": int(np.sum(target.status != host.status)),
    }


def _cycles(trace: TraceCost, period: float) -> dict:
    reference, step = trace.arrays("hovercraft_f32_reference_at"), trace.arrays("hovercraft_f32_step")
    ticks = min(len(reference[0]), len(step[0]))
    zero_wait = reference[1][:ticks] + step[1][:ticks]
    flash = reference[2][:ticks] + step[2][:ticks]
    budget = CLOCK_HZ * period
    return {"clock_hz": CLOCK_HZ,
            "cycles_per_tick": _stats(zero_wait), "cycles_per_tick_flash_bound": _stats(flash),
            "cycles_per_step": _stats(step[1]), "cycles_per_reference": _stats(reference[1]),
            "microseconds_per_tick_max": float(zero_wait.max() / CLOCK_HZ * 1e6),
            "period_share_max": float(zero_wait.max() / budget),
            "period_share_max_flash_bound": float(flash.max() / budget)}


def _worst_case(image: Image, trace: TraceCost, period: float) -> dict:
    """The worst-case bound of the entry points (wcet.py) and the code bytes of each function
    the controller reaches, largest first."""
    worst = worst_case_summary(image, image.controller_functions(), measured_calls(trace.library),
                               CLOCK_HZ, period)
    sizes = sorted(((image.symbols[n][1], n) for n in image.reachable() if n in image.symbols),
                   reverse=True)
    return {"worst_case": worst, "worst_case_cycles": worst.get("worst_case_cycles"),
            "function_bytes": {name: size for size, name in sizes}}


def _agreement(trace: TraceCost, reference: np.ndarray, step: np.ndarray) -> int:
    """Largest gap between the trace's instructions per call and SysTick's (the call
    sequence in the loop); the cycle model stands on the trace, so a larger gap is an error."""
    traced_ref, traced_step = trace.arrays("hovercraft_f32_reference_at")[0], \
        trace.arrays("hovercraft_f32_step")[0]
    if len(traced_ref) != len(reference) or len(traced_step) != len(step):
        raise LinkMismatch(f"the trace holds {len(traced_step)} steps, the flight {len(step)}")
    gap = int(max(np.abs(traced_ref - reference).max(), np.abs(traced_step - step).max()))
    if gap > TRACE_AGREEMENT:
        raise LinkMismatch(f"the execution trace and SysTick disagree by {gap} instructions")
    return gap


def _verdict(summary: dict, soft_double: list[str]) -> list[str]:
    failures = []
    for name, value in summary["max_replay_difference"].items():
        allowed = summary["replay_tolerance"][name]
        if not value <= allowed:
            failures.append(f"{name} differs from the host's on the host's measurements by "
                            f"{value:.3g} > {allowed:.3g} (absolute)")
    if soft_double:
        failures.append("soft-double routines reachable: " + ", ".join(soft_double))
    if summary["cycles"]["period_share_max_flash_bound"] > 1:
        failures.append("the worst tick does not fit the loop period")
    if summary["stack_bytes"] > summary["stack_reserved_bytes"]:
        failures.append("the stack overflows its reserve")
    if not (summary["target_finite"] and summary["host_finite"]):
        failures.append("a flight is not finite")
    return failures


class _Recorder:
    """A `simulation.sim.BatchController` passing everything to a controller, and keeping
    the first measurement and every measurement after it."""

    def __init__(self, controller):
        self._controller, self.period = controller, controller.period
        self.first: np.ndarray | None = None
        self.measurements: list[np.ndarray] = []

    def reference(self, t):
        return self._controller.reference(t)

    def init(self, p, psi, omega) -> np.ndarray:
        self.first = np.concatenate([np.ravel(p), np.ravel(psi), np.ravel(omega)])
        return self._controller.init(p, psi, omega)

    def step_rows(self, state, y, r, out, status) -> None:
        self.measurements.append(y[0].copy())
        self._controller.step_rows(state, y, r, out, status)


def _fly_target(design: Design, scenario, duration: float, seed: int, image: Image,
                host, inputs: _Recorder, progress) -> tuple[SimulationResult, np.ndarray,
                                                            TargetController,
                                                            tuple[int, int, int], TraceCost]:
    """The target closing the loop (its ticks told to `progress`), then replaying the host's
    measurements, open loop."""
    functions = image.reachable()
    ranges = [image.symbols[name] for name in sorted(functions)]
    entries = {image.symbols[name][0]: name for name in ENTRY_POINTS}
    watched = Watched(*library_watch(image, image.controller_functions(), ENTRY_POINTS))
    with tempfile.TemporaryDirectory() as folder:
        log = Path(folder) / "trace.log"
        with TargetSession(image.elf, log, ranges) as session:
            target = TargetController(session, host)
            result = run(design, scenario, target, duration, 1, seed, progress=progress)
            replayed = target.replay(inputs.first, inputs.measurements)
            stack, ticks = session.end()
            reserved = session.hello.stack_size
        with log.open() as lines:
            trace = parse_trace(lines, entries, watched)
    if ticks != len(target.step_counts):
        raise LinkMismatch(f"the target ran {ticks} ticks, the host sent "
                           f"{len(target.step_counts)}")
    return result, replayed, target, (stack, reserved, ticks), trace


def fly(design: Design, *, scenario: str = "nominal", duration: float = 60.0,
        seed: int | None = None, generated: Path | None = None,
        progress: Any = False) -> PilResult:
    """Fly `scenario` for `duration` s with the target in the loop and with the host build;
    `progress` (an object with update(n), or False) is told of the target's ticks."""
    if not (math.isfinite(duration) and duration > 0):
        raise DesignError(f"duration = {duration!r}: must be a finite number > 0")
    chosen = design.scenario(scenario)
    seed = design.simulation.seed if seed is None else seed
    folder = generated_for(design, generated)
    host = controller_for(design, folder)
    image = Image(build_firmware(folder).elf)
    inputs = _Recorder(host)
    host_result = run(design, chosen, inputs, duration, 1, seed)
    target, replayed, controller, (stack, reserved, _), trace = _fly_target(
        design, chosen, duration, seed, image, host, inputs, progress)
    reference, step = controller.instructions()
    agreement = _agreement(trace, reference, step)
    soft_double = image.soft_double_calls()
    summary = {"scenario": chosen.name, "duration_s": float(target.time[-1]),
               "ticks": int(len(target.command)), "calls": int(len(step)),
               "rate_hz": 1 / host.period,
               **_replay(replayed, host_result, replay_tolerance(design, host_result)),
               **_drift(target, host_result),
               "instructions_per_step": _stats(step),
               "instructions_per_step_by_path": _by_path(step[:len(target.status)], target.status),
               "instructions_per_reference": _stats(reference),
               "trace_agreement_instructions": agreement,
               "cycles": _cycles(trace, host.period),
               "stack_bytes": stack, "stack_reserved_bytes": reserved,
               "text_bytes": image.text_bytes, "data_bytes": image.data_bytes,
               "bss_bytes": image.bss_bytes,
               "controller_code_bytes": image.code_bytes(image.reachable()),
               "controller_functions": sorted(image.reachable()),
               "soft_double_calls": soft_double,
               "target_finite": target.summary.finite,
               "host_finite": host_result.summary.finite}
    summary |= _worst_case(image, trace, host.period)
    failures = _verdict(summary, soft_double) + bound_failures(
        summary["worst_case"], {key: tuple(int(a.max()) for a in trace.arrays(name)[:2])
                                for key, name in ENTRIES.items()})
    summary |= {"verdict": "fail" if failures else "pass", "failures": failures}
    return PilResult(target, host_result, replayed, reference, step, trace, image, stack, reserved,
                     soft_double, summary)
