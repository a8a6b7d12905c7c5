"""The C data layout of the generated controller: one table, everything else derived."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Variant", "VARIANTS"]


@dataclass(frozen=True)
class Variant:
    """One precision of the generated code."""

    prefix: str
    real: str
    buffer_format: str  # struct/buffer format character of `real`

    @property
    def single(self) -> bool:
        return self.real == "float"

    @property
    def module(self) -> str:
        return f"_{self.prefix}"


VARIANTS = (Variant("hovercraft", "double", "d"), Variant("hovercraft_f32", "float", "f"))
