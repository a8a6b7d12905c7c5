"""The C the project emits, as translation units for the analysers, grouped in the programs
they are linked into:

- the FMU's library: the double controller of `generated/` (analysed where it is) and the
  FMU's wrapper `fmu.c`, staged beside the FMI headers;
- the PIL firmware: the float controller of `generated/` (host, and the Cortex-M4F too) with
  `startup.c` and `pil_main.c`;
- the same two programs around the controller rendered for a design of waypoints (the
  pieces form of the reference, which the checked-in design does not emit), in the staging
  folder.

cppcheck analyses each program in one run, so that its MISRA addon's rules across units
(2.3-2.5, 5.6-5.9, 8.5-8.7) see every caller of the API; the other tools take each unit once.

- the CPython bindings: each controller of `generated/` with its `*_python.c`, and the
  simulation plant's `plant_python.c` beside its kernels' header, staged (CasADi's plant
  kernels themselves are not linked in: the binding calls one entry point of them). Their
  scope is `binding`; Python's and numpy's headers are system includes (`-isystem`) for the
  compilers, and cppcheck reads the C API from its `python` library instead of the headers.

The controller's external functions the bindings call (`control_law`, `reference_at_time`)
are not called inside the controller's unit, which calls static helpers.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..design import Design
from ..emit.codegen import EmitConfig, render
from ..interop.fmu import _guid, _wrapper, fmi_headers
from ..pil.firmware import FIRMWARE_SOURCES, TARGET_SOURCES
from ..runtime.build import python_includes
from ..simulation.plant import plant_sources

__all__ = ["Unit", "Program", "programs", "CONTROLLERS"]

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
    scope: str  # "controller" (kernels and generator), "fmu", "firmware" or "binding"
    system: tuple[Path, ...] = ()  # folders of headers not ours (Python's, numpy's)


@dataclass(frozen=True)
class Program:
    """The units linked into one binary, named for the report."""

    name: str
    units: tuple[Unit, ...]


def _controller(folder: Path, name: str) -> Unit:
    return Unit(folder / name, (folder,), True, name == FLOAT_CONTROLLER, "controller")


def _write(folder: Path, files: dict[str, str]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
    return folder


def _fmu(design: Design, controllers: Path, folder: Path) -> Program:
    """The FMU's library: the double controller of `controllers` and the wrapper, staged in
    `folder` with the standard's headers."""
    fmu = _write(folder, {"fmu.c": _wrapper(design, _guid(design)), **fmi_headers()})
    return Program(f"fmu ({controllers.name})", (
        _controller(controllers, "hovercraft.c"),
        Unit(fmu / "fmu.c", (fmu, controllers), True, False, "fmu")))


def _firmware(controllers: Path) -> Program:
    """The PIL firmware around the float controller of `controllers`."""
    return Program(f"firmware ({controllers.name})", (
        _controller(controllers, FLOAT_CONTROLLER),
        *(Unit(FIRMWARE_SOURCES / name, (controllers, FIRMWARE_SOURCES), False, True,
               "firmware") for name in TARGET_SOURCES)))


def _binding(controllers: Path, prefix: str) -> Program:
    """A controller of `controllers` with its CPython binding, as the extension links them."""
    return Program(f"binding {prefix} ({controllers.name})", (
        _controller(controllers, f"{prefix}.c"),
        Unit(controllers / f"{prefix}_python.c", (controllers,), True, False, "binding",
             python_includes())))


def _plant(design: Design, folder: Path) -> Program:
    """The simulation plant's binding for `design`, staged in `folder` with its kernels."""
    sources = plant_sources(design.simulation.substeps, design.loop.period)
    plant = _write(folder, {k: v for k, v in sources.items() if k != "plant_kernels.c"})
    return Program("binding plant", (
        Unit(plant / "plant_python.c", (plant,), True, False, "binding", python_includes()),))


def programs(generated: Path, design: Design, waypoints: Design, staging: Path) -> list[Program]:
    """Every program analysed: `generated` is the checked-in folder (of `design`), `waypoints`
    a design of waypoints rendered into `staging`, where the FMUs' sources go too."""
    pieces = {k: v for k, v in render(waypoints, EmitConfig(binding=False)).items()
              if k.endswith((".c", ".h"))}
    rendered = _write(staging / "waypoints", pieces)
    return [_fmu(design, generated, staging / "fmu"), _firmware(generated),
            _fmu(waypoints, rendered, staging / "waypoints-fmu"), _firmware(rendered),
            *(_binding(generated, prefix) for prefix in ("hovercraft", "hovercraft_f32")),
            _plant(design, staging / "plant")]
