"""What the linked image holds: section sizes, the functions and their sizes, the static call
graph read from the disassembly, and the soft-float double routines reachable from the
controller's entry points (each one a failure on a single-precision FPU)."""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from ..errors import BuildError

__all__ = ["Image", "ENTRY_POINTS", "is_soft_double"]

ENTRY_POINTS = ("hovercraft_f32_init", "hovercraft_f32_step", "hovercraft_f32_reference_at")
TEXT_SECTIONS = (".isr_vector", ".text", ".ARM.exidx")
_FUNCTION = re.compile(r"^([0-9a-f]{8}) <([^>]+)>:$")
_INSTRUCTION = re.compile(r"^\s*([0-9a-f]+):\t(\S+)\s*(.*)$")
_TARGET = re.compile(r"^([0-9a-f]+) <")
_BRANCH = re.compile(r"^(bl|blx|b|cbz|cbnz)(eq|ne|cs|cc|hs|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?"
                     r"(\.w|\.n)?$")
# libgcc's soft-float double routines: the AEABI names and the GNU ones (__adddf3, ...)
_SOFT_DOUBLE = re.compile(r"^__aeabi_(d\w+|[a-z0-9]+2d)$|^__\w*df\d?$|^__\w+2df$")


def is_soft_double(name: str) -> bool:
    """Whether a symbol is a software double-precision routine (__aeabi_dmul, __aeabi_f2d, ...)."""
    return bool(_SOFT_DOUBLE.match(name))


def _tool(name: str, *args: str) -> str:
    if shutil.which(name) is None:
        raise BuildError(f"{name} not found; run `make toolchain` (installs gcc-arm-none-eabi)")
    return subprocess.run([name, *args], capture_output=True, text=True, check=True).stdout


@dataclass(frozen=True)
class Image:
    """A linked ELF for the Cortex-M4F."""

    elf: Path

    @cached_property
    def sections(self) -> dict[str, int]:
        """Section → size in bytes."""
        rows = (line.split() for line in _tool("arm-none-eabi-size", "-A", str(self.elf)).splitlines())
        return {r[0]: int(r[1]) for r in rows if len(r) == 3 and r[0].startswith(".")}

    @property
    def text_bytes(self) -> int:
        return sum(self.sections.get(name, 0) for name in TEXT_SECTIONS)

    @property
    def data_bytes(self) -> int:
        return self.sections.get(".data", 0)

    @property
    def bss_bytes(self) -> int:
        return self.sections.get(".bss", 0)

    @cached_property
    def symbols(self) -> dict[str, tuple[int, int]]:
        """Function → (address, size); the Thumb bit cleared."""
        out = {}
        for line in _tool("arm-none-eabi-nm", "-S", str(self.elf)).splitlines():
            parts = line.split()
            if len(parts) == 4 and parts[2] in "tTwW":
                out[parts[3]] = (int(parts[0], 16) & ~1, int(parts[1], 16))
        return out

    @cached_property
    def disassembly(self) -> dict[str, list[tuple[int, str, str]]]:
        """Function → its instructions (address, mnemonic, operands)."""
        functions: dict[str, list[tuple[int, str, str]]] = {}
        current: list | None = None
        for line in _tool("arm-none-eabi-objdump", "-d", "--no-show-raw-insn", str(self.elf)
                          ).splitlines():
            if head := _FUNCTION.match(line):
                current = functions.setdefault(head.group(2), [])
            elif current is not None and (row := _INSTRUCTION.match(line)):
                current.append((int(row.group(1), 16), row.group(2), row.group(3)))
        return functions

    @cached_property
    def calls(self) -> dict[str, set[str]]:
        """Function → the functions it calls or tail-calls; "<indirect>" for a call through
        a register, which the static graph cannot follow."""
        graph: dict[str, set[str]] = {}
        for name, instructions in self.disassembly.items():
            callees = graph.setdefault(name, set())
            for _, mnemonic, operands in instructions:
                target = _TARGET.search(operands.split(", ")[-1])
                if mnemonic.startswith("blx") and target is None:
                    callees.add("<indirect>")
                elif _BRANCH.match(mnemonic) and target is not None:
                    owner = self.function_at(int(target.group(1), 16))
                    if owner != name:
                        callees.add(owner or f"<0x{target.group(1)}>")
        return graph

    def controller_functions(self, prefix: str = "hovercraft_f32", source: str = "hovercraft_f32.c"
                             ) -> set[str]:
        """The controller's own functions: its external ones (named by `prefix`) and the
        static ones the symbol table lists after `source`'s file symbol."""
        ours, current = {n for n in self.symbols if n.startswith(prefix + "_")}, None
        for line in _tool("arm-none-eabi-objdump", "-t", str(self.elf)).splitlines():
            parts = line.split()
            if len(parts) >= 2 and parts[-2:-1] == ["00000000"] and " df " in line:
                current = parts[-1]
            elif current == source and " F .text" in line:
                ours.add(parts[-1])
        return ours & set(self.disassembly)

    def function_at(self, address: int) -> str | None:
        """The function whose code holds `address`."""
        for name, (start, size) in self.symbols.items():
            if start <= address < start + size and name in self.disassembly:
                return name
        return None

    def reachable(self, roots: tuple[str, ...] = ENTRY_POINTS) -> set[str]:
        """Every function a call from `roots` can reach."""
        seen, todo = set(), [r for r in roots if r in self.calls]
        while todo:
            name = todo.pop()
            if name not in seen:
                seen.add(name)
                todo.extend(self.calls.get(name, ()))
        return seen

    def soft_double_calls(self, roots: tuple[str, ...] = ENTRY_POINTS) -> list[str]:
        """The soft-double routines reachable from `roots` (empty when the code is clean)."""
        return sorted(name for name in self.reachable(roots) if is_soft_double(name))

    def code_bytes(self, functions: set[str]) -> int:
        return sum(self.symbols[name][1] for name in functions if name in self.symbols)
