"""The C the project emits, as translation units for the analysers.

- the controller of `generated/` in both precisions (host, and the float variant for the
  Cortex-M4F too), analysed where it is;
- the same controller rendered for a design of waypoints (the pieces form of the reference,
  which the checked-in design does not emit), in the staging folder;
- the FMU's wrapper `fmu.c` beside the FMI headers and the double controller's header;
- the PIL firmware (`pil_main.c`, `startup.c`) around generated/hovercraft_f32.h.

The CPython bindings (`*_python.c`) are host glue around the Python C API and are not
analysed (their macros are CPython's).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..design import Design
from ..emit.codegen import EmitConfig, render
from ..interop.fmu import _guid, _wrapper, fmi_headers
from ..pil.firmware import FIRMWARE_SOURCES, TARGET_SOURCES

__all__ = ["Unit", "units", "CONTROLLERS"]

CONTROLLERS = ("hovercraft.c", "hovercraft_f32.c")
FLOAT_CONTROLLER = "hovercraft_f32.c"


@dataclass(frozen=True)
class Unit:
    """One translation unit: the file, the folders it includes from, whether it is built for
    the Cortex-M4F (besides or instead of the host), and the scope of its lines."""

    path: Path
    include: tuple[Path, ...]
    host: bool
    arm: bool
    scope: str  # "controller" (kernels and generator), "fmu" or "firmware"


def _controllers(folder: Path) -> list[Unit]:
    return [Unit(folder / name, (folder,), True, name == FLOAT_CONTROLLER, "controller")
            for name in CONTROLLERS]


def _write(folder: Path, files: dict[str, str]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
    return folder


def units(generated: Path, design: Design, waypoints: Design, staging: Path) -> list[Unit]:
    """Every unit analysed: `generated` is the checked-in folder (of `design`), `waypoints`
    a design of waypoints rendered into `staging`, where the FMU's sources go too."""
    pieces = {k: v for k, v in render(waypoints, EmitConfig(binding=False)).items()
              if k.endswith((".c", ".h"))}
    rendered = _write(staging / "waypoints", pieces)
    fmu = _write(staging / "fmu", {"fmu.c": _wrapper(design, _guid(design)), **fmi_headers(),
                                   "hovercraft.h": (generated / "hovercraft.h").read_text()})
    firmware = [Unit(FIRMWARE_SOURCES / name, (generated, FIRMWARE_SOURCES), False, True,
                     "firmware") for name in TARGET_SOURCES]
    return [*_controllers(generated), *_controllers(rendered),
            Unit(fmu / "fmu.c", (fmu,), True, False, "fmu"), *firmware]
