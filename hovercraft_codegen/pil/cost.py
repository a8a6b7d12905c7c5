"""Cycles on a real Cortex-M4F from the instructions the emulator executed.

QEMU logs each translated block (`-d in_asm`) and each block it runs (`-d exec,nochain`),
restricted (`-dfilter`) to the controller's functions; every executed instruction is then
costed with the Cortex-M4 timings of the Technical Reference Manual (ARM DDI 0439, tables 3-1
and 7-1). Assumptions, stated in the report:

- zero wait states: code from RAM or hits in the flash accelerator (ST's ART on an STM32F4 at
  168 MHz), data in SRAM; the flash bound adds 5 wait states per 16-byte line executed;
- a taken branch refills the pipeline in P = 2 cycles (the TRM gives 1-3);
- a single load or store after another one pipelines (1 cycle instead of 2);
- VDIV and VSQRT 14 cycles, fused and chained multiply-adds 3, other FPU data operations 1;
- an IT instruction and a failed conditional instruction take 1 cycle.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

__all__ = ["BRANCH_REFILL", "FLASH_WAIT_STATES", "cycles", "TraceCost", "Watched", "parse_trace"]

BRANCH_REFILL = 2
FLASH_WAIT_STATES = 5
FLASH_LINE_BYTES = 16
_CONDITIONS = "eq|ne|cs|cc|hs|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al"
_CONDITIONAL_BRANCH = re.compile(rf"^(b({_CONDITIONS})|cbn?z)(\.[wn])?$")
_BLOCK = re.compile(r"^(push|pop|ldm\w*|stm\w*|vpush|vpop|vldm\w*|vstm\w*)$")
_SINGLE_MEMORY = re.compile(r"^(v?ldr|v?str)(b|h|sb|sh)?$")
_IN_ASM = re.compile(r"^0x([0-9a-f]+):\s+([0-9a-f]{4}(?: [0-9a-f]{4})?)\s+(\S+)\s*(.*)$")
_EXEC = re.compile(r"^Trace \d+: (0x[0-9a-f]+) \[[0-9a-f]+/([0-9a-f]+)/")


def _base(mnemonic: str) -> str:
    """vmovmi.f32 → vmov, ldr.w → ldr, bne.n → b (condition and width dropped)."""
    stem = mnemonic.split(".")[0]
    if stem.startswith("b") and _CONDITIONAL_BRANCH.match(mnemonic):
        return "b"
    for suffix in _CONDITIONS.split("|"):
        if stem.endswith(suffix) and len(stem) > len(suffix) + 1 and not stem.startswith("it"):
            trimmed = stem[:-len(suffix)]
            if trimmed in {"mov", "add", "sub", "ldr", "str", "vmov", "vldr", "vstr", "vsub",
                           "vadd", "vcvt", "vneg", "orr", "and", "cmp", "ldrd", "rsb"}:
                return trimmed
    return stem


def _registers(operands: str) -> int:
    """Single-precision words moved by a register list: {r4, r5} 2, {d8-d12} 10."""
    inside = operands[operands.find("{") + 1:operands.find("}")]
    words = 0
    for item in inside.split(","):
        item = item.strip()
        low, _, high = item.partition("-")
        count = int(high[1:]) - int(low[1:]) + 1 if high else 1
        words += count * (2 if low.startswith("d") else 1)
    return words


def cycles(mnemonic: str, operands: str, *, taken: bool, after_memory: bool) -> int:
    """Cortex-M4 cycles of one executed instruction (the assumptions above)."""
    base = _base(mnemonic)
    if base in ("vdiv", "vsqrt"):
        return 14
    if base in ("vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"):
        return 3
    if _BLOCK.match(base):
        return 1 + _registers(operands) + (BRANCH_REFILL if "pc" in operands else 0)
    if base in ("ldrd", "strd"):
        return 3
    if _SINGLE_MEMORY.match(base):
        return 1 if after_memory else 2
    if base in ("sdiv", "udiv"):
        return 12
    if base in ("mla", "mls"):
        return 2
    if base in ("b", "bl", "bx", "blx", "cbz", "cbnz"):
        return 1 + (BRANCH_REFILL if taken else 0)
    return 1


@dataclass
class TraceCost:
    """Executed instructions and cycles per call, split at the entry points."""

    instructions: dict[str, list[int]] = field(default_factory=dict)
    cycles: dict[str, list[int]] = field(default_factory=dict)
    flash_cycles: dict[str, list[int]] = field(default_factory=dict)
    library: dict[str, list[list[int]]] = field(default_factory=dict)  # [instructions, cycles]

    def _open(self, name: str) -> None:
        for series in (self.instructions, self.cycles, self.flash_cycles):
            series.setdefault(name, []).append(0)

    def arrays(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return tuple(np.array(s.get(name, []), dtype=np.int64)
                     for s in (self.instructions, self.cycles, self.flash_cycles))


def _blocks(lines) -> tuple[dict[int, list], list[tuple[int, int]]]:
    """Translated blocks (host pointer → instructions) and the executions (pointer, pc)."""
    pending, blocks, runs, current = {}, {}, [], None
    for line in lines:
        if line.startswith("IN:"):
            current = []
        elif current is not None and (row := _IN_ASM.match(line)):
            size = 2 * len(row.group(2).split())
            current.append((int(row.group(1), 16), size, row.group(3), row.group(4)))
        elif (run := _EXEC.match(line)) is not None:
            pointer, pc = int(run.group(1), 16), int(run.group(2), 16)
            if current:
                pending[pc] = current
            current = None
            if pointer not in blocks and pc in pending:
                blocks[pointer] = pending.pop(pc)
            runs.append((pointer, pc))
        elif current:
            pending[current[0][0]] = current
            current = None
    return blocks, runs


@dataclass(frozen=True)
class _BlockCost:
    """One translated block, costed once: the cycles when its last instruction (if a
    conditional branch) falls through to `fallthrough`, and when it does not."""

    instructions: int
    taken: int
    not_taken: int
    fallthrough: int | None
    flash_wait: int

    @classmethod
    def of(cls, block: list) -> "_BlockCost":
        totals = []
        for last_taken in (True, False):
            after_memory, total = False, 0
            for j, (_, _, mnemonic, operands) in enumerate(block):
                taken = last_taken or j < len(block) - 1
                total += cycles(mnemonic, operands, taken=taken, after_memory=after_memory)
                after_memory = bool(_SINGLE_MEMORY.match(_base(mnemonic)))
            totals.append(total)
        address, size, mnemonic, _ = block[-1]
        conditional = _CONDITIONAL_BRANCH.match(mnemonic) is not None
        executed = sum(row[1] for row in block)
        return cls(len(block), totals[0], totals[1], address + size if conditional else None,
                   -(-executed // FLASH_LINE_BYTES) * FLASH_WAIT_STATES)


@dataclass(frozen=True)
class Watched:
    """Library routines whose calls are costed one by one: entry address → name; a call
    lasts until the execution is back in `ours` (the controller's address ranges)."""

    entries: dict[int, str]
    ours: tuple[tuple[int, int], ...]

    def returned(self, pc: int) -> bool:
        return any(start <= pc < start + size for start, size in self.ours)


def parse_trace(lines, entries: dict[int, str], watched: Watched | None = None) -> TraceCost:
    """Cost of every call in a QEMU `in_asm,exec,nochain` log; `entries` maps an entry
    point's address to its name: a block starting there opens a new call. The calls of
    `watched` routines are costed one by one too (`TraceCost.library`)."""
    blocks, runs = _blocks(lines)
    costed = {pointer: _BlockCost.of(block) for pointer, block in blocks.items() if block}
    cost, name, inside = TraceCost(), None, None
    for i, (pointer, pc) in enumerate(runs):
        if pc in entries:
            name = entries[pc]
            cost._open(name)
        inside = _library_call(cost, watched, inside, pc)
        block = costed.get(pointer)
        if name is None or block is None:
            continue
        following = runs[i + 1][1] if i + 1 < len(runs) else None
        total = block.not_taken if following == block.fallthrough else block.taken
        cost.instructions[name][-1] += block.instructions
        cost.cycles[name][-1] += total
        cost.flash_cycles[name][-1] += total + block.flash_wait
        if inside is not None:
            cost.library[inside][-1][0] += block.instructions
            cost.library[inside][-1][1] += total
    return cost


def _library_call(cost: TraceCost, watched: Watched | None, inside: str | None,
                  pc: int) -> str | None:
    """The watched routine whose call the block at `pc` belongs to, opening a call at its
    entry and closing it when the execution is back in the controller."""
    if watched is None:
        return None
    if inside is None and pc in watched.entries:
        inside = watched.entries[pc]
        cost.library.setdefault(inside, []).append([0, 0])
    elif inside is not None and watched.returned(pc):
        inside = None
    return inside
