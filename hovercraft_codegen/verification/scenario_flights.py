"""The design's scenarios flown for the design's duration, each with its verdict: the flights
of `simulate` itself (the generated C against the true plant), so that `verify` and
`simulate` cannot disagree about a flight."""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from ..design import Design, check_argument, one_of
from ..simulation.controller import generated_at_hand
from ..simulation.sim import simulate

__all__ = ["FLIGHTS", "ScenarioFlight", "fly_scenarios", "scenario_names", "start_flights"]

FLIGHTS = ("none", "nominal", "all")  # which scenarios `verify` flies


@dataclass(frozen=True)
class ScenarioFlight:
    """One scenario's flight: its verdict and what it rests on."""

    scenario: str
    verdict: str
    rmse_z1: float
    steady_saturated_fraction: float
    reasons: tuple[str, ...]
    duration_s: float

    @property
    def passed(self) -> bool:
        return self.verdict == "pass"

    def as_dict(self) -> dict:
        return {"verdict": self.verdict, "rmse_z1": self.rmse_z1,
                "steady_saturated_fraction": self.steady_saturated_fraction,
                "reasons": list(self.reasons), "duration_s": self.duration_s}


def scenario_names(design: Design, flights: str) -> list[str]:
    """The scenarios `flights` names: none, the nominal one, or every scenario of the design."""
    check_argument("flights", flights, one_of(*FLIGHTS))
    if flights == "none":
        return []
    return ["nominal"] if flights == "nominal" else [s.name for s in design.scenarios]


def start_flights(design: Design, flights: str = "all",
                  generated: Path | None = None) -> Future | None:
    """The scenarios `flights` names flying in a thread from now, when the design's
    generated controller is at hand (nothing to generate first); else None."""
    folder = generated_at_hand(design, generated)
    if folder is None or not scenario_names(design, flights):
        return None
    pool = ThreadPoolExecutor(1, thread_name_prefix="flights")
    flying = pool.submit(fly_scenarios, design, flights, folder)
    pool.shutdown(wait=False)
    return flying


def fly_scenarios(design: Design, flights: str = "all",
                  generated: Path | None = None) -> list[ScenarioFlight]:
    """Each scenario `flights` names, flown by `simulate` for the design's duration
    (`generated`: the design's generated folder, if it was just written). Numerical
    warnings reach the caller's gathering (`verify`'s numerics check)."""
    out = []
    for name in scenario_names(design, flights):
        s = simulate(design, scenario=name, generated=generated, gather=False).summary
        out.append(ScenarioFlight(name, s.verdict, s.rmse["z1"], s.steady_saturated_fraction,
                                  tuple(s.reasons), s.duration_s))
    return out
