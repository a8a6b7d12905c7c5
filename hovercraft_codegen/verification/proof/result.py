"""What a proof says: its steps, each proved or not with the reason, the numbers it proved
(enclosures, as their ball text and outward-rounded bounds), its precision, box and cells."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field

__all__ = ["Step", "Proof", "not_proved", "render_proof", "proof_check_value", "Progress"]

Progress = Callable[[int, int, str], None]  # (cells just done, cells in all, note)


@dataclass(frozen=True)
class Step:
    """One claim: proved, or not proved and why (`statement` says which)."""

    name: str
    proved: bool
    statement: str
    figures: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Proof:
    """A proof of the steady nominal flight of the loop that flies, or where it stops."""

    flight: str            # "fixed point", "periodic", "quasi-periodic"
    steps: tuple[Step, ...]
    precision_bits: int
    box: str               # the set the claims are proved in
    cells: int             # boxes (ticks or phase cells) the flight was covered with
    seconds: float = 0.0

    @property
    def proved(self) -> bool:
        return bool(self.steps) and all(s.proved for s in self.steps)

    @property
    def verdict(self) -> str:
        """"proved", or "not proved: <step>: <why>" for the first step that failed."""
        failed = next((s for s in self.steps if not s.proved), None)
        return "proved" if failed is None else f"not proved: {failed.name}: {failed.statement}"

    def as_dict(self) -> dict:
        return asdict(self) | {"proved": self.proved, "verdict": self.verdict}


def not_proved(flight: str, step: str, why: str, bits: int, box: str = "", cells: int = 0) -> Proof:
    """A proof stopped at its first step."""
    return Proof(flight, (Step(step, False, why),), bits, box, cells)


def proof_check_value(proof: dict) -> str:
    """The check's value: the verdict, with the flight it is about."""
    return f"{proof['flight']}: {proof['verdict']}"


def render_proof(proof: dict) -> list[str]:
    """The report's lines for the proof."""
    head = (f"the proof, in ball arithmetic at {proof['precision_bits']} bits"
            + (f", in {proof['box']}" if proof["box"] else "")
            + (f", over {proof['cells']} cells" if proof["cells"] > 1 else "")
            + f" ({proof['seconds']:.1f} s), of the {proof['flight']} flight: {proof['verdict']}")
    return [head] + [f"  [{'proved' if s['proved'] else 'NOT PROVED'}] {s['name']}: {s['statement']}"
                     for s in proof["steps"]]
