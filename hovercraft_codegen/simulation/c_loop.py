"""Whole flights in C: the loop of `sim.run` (measurement, controller step, disturbance,
plant) compiled with a controller's C into one extension, `templates/flight.c`.

The extension is built once per content and kept in the user's cache under a key computed
without generating anything (the package's code, the controller's C, the plant's substeps
and period), so a warm flight imports neither CasADi nor SymPy.
"""

from __future__ import annotations

import hashlib
import os
import sysconfig
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from ..design import Scenario
from ..layout import COMMAND, ESTIMATE, LAYOUT, MEASUREMENT, OBSERVER, PLANT, REFERENCE
from ..paths import cache_root
from ..runtime.build import BUILD, compile_shared, load_extension
from .controller import generator_fingerprint
from .faults import RATES
from .scenario import DisturbanceDraw

if TYPE_CHECKING:
    import jinja2

__all__ = ["LoopController", "generated_loop", "load_flight", "disturbance_arguments",
           "FLIGHT_ROOT", "template"]

FLIGHT_ROOT = cache_root() / "flights"
MODULE = "_flight"
KINDS = {"none": 0, "constant": 1}  # every other kind is a sum of sinusoids (2)
_LOADED: dict[str, ModuleType] = {}


def template(name: str) -> jinja2.Template:
    """The loop's C template `name`, in the emitted C's engine (strict about names);
    imported only when a loop is built, not by a warm flight."""
    from ..emit.rendering import environment

    return environment(__package__).get_template(name)


@dataclass(frozen=True)
class LoopController:
    """A controller the C loop calls every tick.

    key: names its C for the build cache (a content hash, cheap to compute);
    sources: makes its C files on demand, `flight_controller.h` among them;
    params: (runs, P) parameters per run, P = 0 for none.
    """

    key: str
    sources: Callable[[], dict[str, str]] = field(compare=False)
    params: np.ndarray = field(compare=False, default_factory=lambda: np.empty((1, 0)))


def generated_loop(folder: Path, prefix: str = "hovercraft") -> LoopController:
    """The generated controller of `folder` (its double variant) in the C loop."""
    files = [folder / f"{prefix}.c", folder / f"{prefix}.h"]
    digest = hashlib.sha256(b"generated\0" + prefix.encode())
    for path in files:
        digest.update(path.read_bytes())

    def sources() -> dict[str, str]:
        return {path.name: path.read_text() for path in files} | {
            "flight_controller.h": template("controller_generated.h.jinja").render(prefix=prefix)}

    return LoopController(digest.hexdigest()[:16], sources)


def _config(substeps: int, params: int) -> str:
    """flight_config.h: the sizes and indices of the loop, from the layout table."""
    sizes = {"plant": PLANT, "observer": OBSERVER, "estimate": ESTIMATE, "measurement": MEASUREMENT,
             "reference": REFERENCE, "command": COMMAND}
    return template("flight_config.h.jinja").render(
        substeps=substeps, params=params, sizes=[(n, s.size) for n, s in sizes.items()],
        measured=LAYOUT.measured, heading=MEASUREMENT.offset("psi"), rates=RATES)


def _sources(controller: LoopController, substeps: int, period: float) -> dict[str, str]:
    from .plant import plant_kernels

    files = dict(controller.sources())
    files |= plant_kernels(substeps, period)
    files["flight_config.h"] = _config(substeps, controller.params.shape[1])
    for name in ("flight.c", "flight.h", "flight_module.c"):
        files[name] = resources.files(__package__).joinpath("templates", name).read_text()
    return files


def load_flight(controller: LoopController, substeps: int, period: float) -> ModuleType:
    """The C loop of `controller` with the plant of `substeps` RK4 steps per `period`,
    built into the cache once and loaded once per process."""
    key = hashlib.sha256(f"{generator_fingerprint()}\0{controller.key}\0{substeps}\0"
                         f"{period!r}\0{controller.params.shape[1]}".encode()).hexdigest()[:16]
    if key in _LOADED:
        return _LOADED[key]
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    library = FLIGHT_ROOT / key / (MODULE + suffix)
    if not library.exists():
        _build(_sources(controller, substeps, period), library)
    _LOADED[key] = load_extension(library, MODULE)
    return _LOADED[key]


def _build(files: dict[str, str], library: Path) -> None:
    source = library.parent / f"src-{os.getpid()}"
    source.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (source / name).write_text(text)
    python = Path(sysconfig.get_paths()["include"])
    compile_shared(sorted(source / n for n in files if n.endswith(".c")), library,
                   flags=BUILD.flight + BUILD.python_api, include=[source, python])


def disturbance_arguments(scenario: Scenario, draw: DisturbanceDraw) -> tuple:
    """The `fly` arguments of the scenario's disturbance: bias, amplitude, scale, phase,
    freq, kind, components (see flight.h)."""
    as_array = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731
    return (as_array([*scenario.fv_bias, scenario.fomega_bias]),
            as_array([*scenario.fv, scenario.fomega]), as_array(draw.scale.ravel()),
            as_array(draw.phase), as_array(draw.freq), KINDS.get(scenario.disturbance, 2),
            draw.phase.shape[-1])
