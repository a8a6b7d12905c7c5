"""Symbolic design, certification and C code generation for observer-based backstepping
control of an underactuated hovercraft.

The names below are the library's API. Each is imported on first use, so that
``hovercraft_codegen.load_generated()`` loads the built controller without the generator
(SymPy, CasADi, python-control, SciPy, matplotlib)::

    import hovercraft_codegen as hc
    design = hc.load_design("design/hovercraft.toml")
    report = hc.verify(design)                 # the paper's claims and the design's conditions
    hc.generate(design, "generated")           # C, binding and manifest
    ctrl = hc.load_generated("generated")      # the compiled controller
    result = hc.simulate(design, scenario="experiment")
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from ._version import __version__
from .errors import BuildError, DesignError, GenerationError, HovercraftError, OutputError, VerdictError

if TYPE_CHECKING:
    from .analysis.conditions import certify
    from .design import Design, load_design
    from .emit.codegen import generate
    from .runtime.wrapper import load_generated
    from .simulation.sim import simulate
    from .tuning.optimise import optimise
    from .tuning.refine import search
    from .tuning.select import select
    from .verification.report import verify

__all__ = ["__version__", "load_design", "Design", "verify", "certify", "generate",
           "load_generated", "simulate", "optimise", "select", "search", "HovercraftError",
           "DesignError", "GenerationError", "BuildError", "OutputError", "VerdictError"]

_LAZY = {  # name -> the module that defines it
    "load_design": ".design",
    "Design": ".design",
    "verify": ".verification.report",
    "certify": ".analysis.conditions",
    "generate": ".emit.codegen",
    "load_generated": ".runtime.wrapper",
    "simulate": ".simulation.sim",
    "optimise": ".tuning.optimise",
    "select": ".tuning.select",
    "search": ".tuning.refine",
}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(_LAZY[name], __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
