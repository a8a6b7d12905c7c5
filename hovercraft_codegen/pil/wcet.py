"""A worst-case bound of the controller's calls from the Cortex-M4F disassembly.

Each function's control-flow graph is read from `arm-none-eabi-objdump -d` (instruction by
instruction: conditional branches and conditional returns under IT have two successors), and
its longest path found, in instructions and in cycles of `cost.cycles` made pessimistic:

- every load and store pays 2 cycles (no pipelining with the one before it);
- a taken branch pays the refill P = 2 (`cost.BRANCH_REFILL`), a fall-through none;
- VDIV and VSQRT 14 cycles, the multiply-accumulates 3, other FPU data operations 1;
- a call costs its `bl` and the callee's own bound; a tail call (`b` out of the function)
  the callee's bound.

A path through a loop has no bound here: the controller's own code must be loop-free (its
templates unroll every loop over the layout), and the analysis fails naming the loop. A
library routine with a loop on some path (libm's `sinf` and `cosf` reach `__kernel_rem_pio2f`,
whose loops run for |x| ≥ 2^7 π/2 only) is costed as a measured call instead: its largest
cost per call in the flights' execution traces (`cost.parse_trace(..., watched=...)`),
reported as measured, not bounded.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from .cost import _CONDITIONAL_BRANCH, BRANCH_REFILL, _base, cycles
from .image import Image

__all__ = ["Bound", "Unbounded", "WorstCase", "worst_case", "function_bound"]

class Unbounded(ValueError):
    """A path with no bound: a loop in the controller's code, an indirect call, or a library
    call with a loop that no flight measured."""


@dataclass(frozen=True)
class Bound:
    """The longest path of one function, callees included."""

    instructions: int
    cycles: int


@dataclass
class WorstCase:
    """The bounds of the entry points, and the library calls costed by measurement."""

    bounds: dict[str, Bound]
    measured: dict[str, Bound] = field(default_factory=dict)


def _target(operands: str) -> int | None:
    head = operands.split(", ")[-1].split()[0] if operands else ""
    try:
        return int(head, 16)
    except ValueError:
        return None


def _is_return(mnemonic: str, operands: str) -> bool:
    """bx lr, pop {..., pc}, ldm ... {..., pc} or ldr pc, [sp], #4."""
    base = _base(mnemonic)
    if base == "bx":
        return operands.strip() == "lr"
    if base == "pop" or base.startswith("ldm"):
        return "pc" in operands
    return base == "ldr" and operands.split(",")[0].strip() == "pc"


def _writes_pc(mnemonic: str, operands: str) -> bool:
    """An instruction other than a branch or a return that sets the pc (a jump table)."""
    base = _base(mnemonic)
    return base in ("tbb", "tbh") or (base in ("mov", "add", "ldr")
                                      and operands.split(",")[0].strip() == "pc")


def _conditional(mnemonic: str) -> bool:
    """A conditional instruction under IT (popeq, bxne, ...), not a conditional branch."""
    stem = mnemonic.split(".")[0]
    return _base(mnemonic) != stem and not stem.startswith("it")


@dataclass(frozen=True)
class _Step:
    """One way out of an instruction: the next index (None: the function returns), and its
    cycles and instructions (callees included)."""

    to: int | None
    cycles: int
    instructions: int


class _Function:
    """The graph of one function and the longest path through it."""

    def __init__(self, analysis: "_Analysis", name: str):
        self.analysis, self.name = analysis, name
        self.code = [row for row in analysis.image.disassembly[name] if not row[1].startswith(".")]
        self.index = {address: i for i, (address, _, _) in enumerate(self.code)}

    def _call(self, address: int) -> Bound:
        callee = self.analysis.image.function_at(address)
        if callee is None:
            raise Unbounded(f"{self.name}: a call to 0x{address:x}, in no known function")
        return self.analysis.bound(callee)

    def steps(self, i: int) -> list[_Step]:
        """The ways out of instruction i."""
        _, mnemonic, operands = self.code[i]
        base, following = _base(mnemonic), i + 1 if i + 1 < len(self.code) else None
        cost = lambda taken: cycles(mnemonic, operands, taken=taken, after_memory=False)  # noqa: E731
        if base == "blx" or (base == "bx" and operands.strip() != "lr"):
            raise Unbounded(f"{self.name}: an indirect branch at 0x{self.code[i][0]:x}")
        if _is_return(mnemonic, operands):
            refill = BRANCH_REFILL if base == "ldr" else 0  # cost.cycles counts it a load
            out = [_Step(None, cost(True) + refill, 1)]
            return out + ([_Step(following, cost(False), 1)] if _conditional(mnemonic) else [])
        if _writes_pc(mnemonic, operands):
            raise Unbounded(f"{self.name}: a computed branch at 0x{self.code[i][0]:x}")
        target = _target(operands)
        if base == "bl":
            callee = self._call(target)
            return [_Step(following, cost(True) + callee.cycles, 1 + callee.instructions)]
        branch = base == "b" or _CONDITIONAL_BRANCH.match(mnemonic) is not None
        if not branch:
            return [_Step(following, cost(True), 1)]
        conditional = _CONDITIONAL_BRANCH.match(mnemonic) is not None or _conditional(mnemonic)
        if target in self.index:
            taken = _Step(self.index[target], cost(True), 1)
        else:  # a tail call
            callee = self._call(target)
            taken = _Step(None, cost(True) + callee.cycles, 1 + callee.instructions)
        return [taken] + ([_Step(following, cost(False), 1)] if conditional else [])

    def longest(self) -> Bound:
        """The longest path from the entry (iterative depth-first search; a back edge is a loop)."""
        best: dict[int, Bound] = {}
        state: dict[int, str] = {}
        stack = [(0, False)]
        while stack:
            i, done = stack.pop()
            if done:
                best[i] = self._best(i, best)
                state[i] = "done"
                continue
            if state.get(i) == "done":
                continue
            state[i] = "open"
            stack.append((i, True))
            for step in self.steps(i):
                if step.to is None or state.get(step.to) == "done":
                    continue
                if state.get(step.to) == "open":
                    raise Unbounded(f"{self.name}: a loop at 0x{self.code[step.to][0]:x}")
                stack.append((step.to, False))
        return best[0]

    def _best(self, i: int, best: dict[int, Bound]) -> Bound:
        options = []
        for step in self.steps(i):
            rest = best[step.to] if step.to is not None else Bound(0, 0)
            options.append(Bound(step.instructions + rest.instructions, step.cycles + rest.cycles))
        if not options:
            raise Unbounded(f"{self.name}: falls off its end at 0x{self.code[i][0]:x}")
        return Bound(max(o.instructions for o in options), max(o.cycles for o in options))


class _Analysis:
    """Bounds of functions, memoised, over the call graph."""

    def __init__(self, image: Image, ours: set[str], measured: Mapping[str, Bound]):
        self.image, self.ours, self.measured = image, ours, measured
        self.done: dict[str, Bound] = {}
        self.open: set[str] = set()
        self.used: dict[str, Bound] = {}

    def bound(self, name: str) -> Bound:
        if name in self.done:
            return self.done[name]
        if name in self.open:
            raise Unbounded(f"{name}: recursion")
        self.open.add(name)
        try:
            found = _Function(self, name).longest()
        except Unbounded:
            if name in self.ours or name not in self.measured:
                raise
            found = self.used[name] = self.measured[name]
        finally:
            self.open.discard(name)
        self.done[name] = found
        return found


def function_bound(image: Image, name: str, *, ours: set[str] | None = None,
                   measured: Mapping[str, Bound] | None = None) -> Bound:
    """The bound of one function (Unbounded when it has none)."""
    return _Analysis(image, ours or {name}, measured or {}).bound(name)


def worst_case(image: Image, entries: tuple[str, ...], ours: set[str],
               measured: Mapping[str, Bound]) -> WorstCase:
    """The bounds of `entries`; `ours`, the controller's functions (which must be loop-free);
    `measured`, the largest measured cost of library calls, used where a callee has a loop."""
    analysis = _Analysis(image, ours, measured)
    bounds = {name: analysis.bound(name) for name in entries}
    return WorstCase(bounds, dict(analysis.used))


def library_watch(image: Image, ours: set[str], roots: tuple[str, ...]) -> tuple[dict[int, str],
                                                                                  tuple]:
    """The library routines the controller calls directly (entry address → name), and the
    controller's address ranges: what `cost.Watched` needs."""
    called = {callee for name in image.reachable(roots) & ours for callee in image.calls[name]}
    entries = {image.symbols[n][0]: n for n in sorted(called - ours) if n in image.symbols}
    return entries, tuple(image.symbols[n] for n in sorted(ours))


def measured_calls(library: Mapping[str, list[list[int]]]) -> dict[str, Bound]:
    """The largest measured cost per call of each watched routine."""
    return {name: Bound(max(c[0] for c in calls), max(c[1] for c in calls))
            for name, calls in library.items() if calls}


ENTRIES = {"step": "hovercraft_f32_step", "reference": "hovercraft_f32_reference_at"}


def summary(image: Image, ours: set[str], measured: Mapping[str, Bound], clock_hz: float,
            period: float) -> dict:
    """pil.json's worst case: bounds per entry point (instructions and cycles), their share
    of the loop period at `clock_hz`, and the library calls costed by measurement; or the
    reason there is no bound."""
    try:
        worst = worst_case(image, tuple(ENTRIES.values()), ours, measured)
    except Unbounded as error:
        return {"unbounded": str(error)}
    bounds = {key: worst.bounds[name] for key, name in ENTRIES.items()}
    total = sum(b.cycles for b in bounds.values())
    return {"worst_case_cycles": {k: b.cycles for k, b in bounds.items()},
            "worst_case_instructions": {k: b.instructions for k, b in bounds.items()},
            "worst_case_microseconds_per_tick": total / clock_hz * 1e6,
            "worst_case_period_share": total / (clock_hz * period),
            "measured_library_calls": {n: {"instructions": b.instructions, "cycles": b.cycles}
                                       for n, b in sorted(worst.measured.items())}}


def bound_failures(worst: dict, measured: Mapping[str, tuple[int, int]]) -> list[str]:
    """Where the bound does not hold: no bound, or below a measured call (instructions,
    cycles of the largest call of each entry in the execution trace)."""
    if "unbounded" in worst:
        return [f"no worst-case bound: {worst['unbounded']}"]
    failures = []
    for key, (instructions, cycles_) in measured.items():
        bound = (worst["worst_case_instructions"][key], worst["worst_case_cycles"][key])
        if bound[0] < instructions or bound[1] < cycles_:
            failures.append(f"the worst-case bound of {key} ({bound[0]} instructions, {bound[1]} "
                            f"cycles) is below a measured call ({instructions}, {cycles_})")
    if worst["worst_case_period_share"] > 1:
        failures.append("the worst-case tick does not fit the loop period")
    return failures
