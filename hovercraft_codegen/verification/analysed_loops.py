"""The analysed loops (`loops`) compiled to C once per version of the code and flown tick by
tick: one call flies a window of n ticks of a loop, with the measurement delay's shift
register, and carries a frame by the tick Jacobians when asked (their product, or the
tangent frame re-orthonormalised each tick).

The loops depend on no design (period, observer matrices, plant ratios, the law's
parameters and the limits are the `params` vector laid out by `LOOP_PARAMETERS`; the reference at
each tick is an input), so the extension is built once per version of the code and kept in
the user's cache under a key computed without generating anything: a warm run imports
neither CasADi nor the generator. A library that does not load is built again; a cache
folder that cannot be written gets a build in a temporary folder, with a warning.
"""

from __future__ import annotations

import hashlib
import importlib.util
import sysconfig
import tempfile
import warnings
from concurrent.futures import Future, ThreadPoolExecutor
from functools import cache
from importlib import resources
from pathlib import Path
from types import ModuleType
from typing import Literal

import numpy as np

from ..analysis.discretise import DiscreteObserver
from ..analysis.values import parameter_values
from ..design import Design
from ..layout import ESTIMATE, MEASUREMENT, PLANT, REFERENCE, Field, Struct, Variant
from ..paths import cache_root
from ..runtime.build import BUILD, EXTENSION_FLAGS, compile_shared, load_extension
from ..symbolic.derived import code_key

__all__ = ["LOOP_STATE", "LOOP_PARAMETERS", "LOOP_OUTPUTS", "CORE", "MEASURED", "OBSERVER_INPUTS",
           "INNOVATIONS", "OUTPUTS", "CONSTANTS", "PARAMETERS", "LOOPS", "LINK", "parameters", "fly",
           "prepare", "compiled", "Mode", "LoopName"]

CONSTANTS = ("m", "J", "k1", "k2", "k3", "delta_1", "delta_2", "sigma_v", "sigma_omega",
             "zeta_v", "zeta_omega")  # the law's and the observer's parameters, by symbol name
OBSERVER_INPUTS = 3       # w = (T R u1 / m, τ / J)
INNOVATIONS = 3           # the observer's corrections: p_x, p_y, ψ
_N = ESTIMATE.size
LOOP_STATE = Struct(
    "loop_state", "The analysed loop's core: the true plant, then the observer's estimates "
    "(the delayed measurements follow it, oldest first).", PLANT.fields + ESTIMATE.fields)
LOOP_PARAMETERS = Struct(
    "loop_parameters", "The loop's `params`: the period (or RK4 step) h, the sampled observer's "
    "Φ, Γ and L column-major, the true plant's mass and inertia as ratios to the design's, "
    "CONSTANTS, then the limits (thrust_min, thrust_max, torque_max).",
    (Field("h", 1, None), Field("Phi", _N * _N, None), Field("Gamma", _N * OBSERVER_INPUTS, None),
     Field("L", _N * INNOVATIONS, None), Field("ratios", 2, None),
     Field("constants", len(CONSTANTS), None), Field("limits", 3, None)))
LOOP_OUTPUTS = Struct("loop_outputs", "Each tick's outputs: ‖z1‖ and the unsaturated command.",
                      (Field("z1", 1, None), Field("thrust", 1, None), Field("torque", 1, None)))
CORE = LOOP_STATE.size
MEASURED = tuple(LOOP_STATE.indices(MEASUREMENT.names))  # p_x, p_y, ψ, ω in the core
OUTPUTS = LOOP_OUTPUTS.size
PARAMETERS = LOOP_PARAMETERS.size
# index, reals of r per tick: the reference and the link's state; the reference at t, t + h/2, t + h
LOOPS: dict[LoopName, tuple[int, int]] = {"sampled": (0, REFERENCE.size + 1),
                                          "continuous": (1, 3 * REFERENCE.size)}
# The sampled loop's last real of r: the link's state at the tick, as the generated step
# takes it (a measurement, none for up to max_coast ticks, none for longer).
LINK = {"measured": 0.0, "coasting": 1.0, "safe": 2.0}
Mode = Literal["tick", "product", "tangent"]  # a tick alone, the Jacobians' product, the tangent
MODES: dict[Mode, int] = {"tick": 0, "product": 1, "tangent": 2}
LoopName = Literal["sampled", "continuous"]
MODULE = "_loops"
# the extensions' flags at -O1: these straight-line kernels compile much faster than at -O2
# (one build per version of the code, inside a cold `verify`)
FLAGS = tuple("-O1" if flag == "-O2" else flag for flag in EXTENSION_FLAGS)
_VARIANT = Variant("loops", "double", "d")


def parameters(design: Design, h: float, observer: DiscreteObserver | None = None,
               mass_ratio: float = 1.0, inertia_ratio: float = 1.0) -> np.ndarray:
    """The `params` of a design's loop: the sampled observer's matrices (none for the
    continuous loop), the true plant's mass and inertia as ratios to the design's."""
    matrices = (np.zeros(sum(LOOP_PARAMETERS.field(f).width for f in ("Phi", "Gamma", "L")))
                if observer is None else
                np.concatenate([observer.Phi.ravel("F"), observer.Gamma.ravel("F"),
                                observer.L.ravel("F")]))
    values, limits = parameter_values(design), design.limits
    return np.concatenate([[h], matrices, [mass_ratio, inertia_ratio],
                           [values[name] for name in CONSTANTS],
                           [limits.thrust_min, limits.thrust_max, limits.torque_max]])


def fly(substeps: int, loop: LoopName, state: np.ndarray, reference: np.ndarray,
        params: np.ndarray, kind: Mode = "tick", frame: np.ndarray | None = None
        ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """n ticks of `loop` from state (core, then the delayed measurements, oldest first),
    reference (n × reals per tick): the state after them, the outputs (n × 3), the frame
    (state size × k, for kind "product" and "tangent") after them and, for "tangent", the
    log stretches (n × k). A sampled reference without the link's column is measured on
    every tick."""
    index, width = LOOPS[loop]
    ticks = reference.shape[0]
    if loop == "sampled" and reference.shape[1] == width - 1:
        reference = np.hstack([reference, np.full((ticks, 1), LINK["measured"])])
    state = np.array(state, dtype=float)
    core, shift = state[:CORE].copy(), state[CORE:].copy()
    out = np.empty((ticks, OUTPUTS))
    carried = np.empty(0) if kind == "tick" else np.array(frame, dtype=float, order="C")
    logs = np.empty((ticks, carried.shape[1])) if kind == "tangent" else np.empty(0)
    compiled(substeps).fly(index, core, shift, np.ascontiguousarray(reference, dtype=float),
                           np.ascontiguousarray(params, dtype=float), out, carried, logs,
                           MODES[kind])
    return (np.concatenate([core, shift]), out, None if kind == "tick" else carried,
            logs if kind == "tangent" else None)


def _template() -> str:
    return resources.files(__package__).joinpath("templates", "flights_module.c.jinja").read_text()


def _casadi_version() -> str:
    """The installed CasADi's distribution (its dist-info folder), without importing it."""
    spec = importlib.util.find_spec("casadi")
    if spec is None or spec.origin is None:
        return "no casadi"
    return ",".join(sorted(p.name for p in Path(spec.origin).parent.parent.glob("casadi-*")))


def _key(substeps: int) -> str:
    """The build's key: the package's code, CasADi's version, the template, the flags."""
    parts = [code_key(), _casadi_version(), str(substeps), _template(),
             BUILD.compiler, *FLAGS, sysconfig.get_config_var("EXT_SUFFIX") or ".so"]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:16]


def _library(substeps: int) -> Path:
    return cache_root() / "loops" / _key(substeps) / (MODULE + (sysconfig.get_config_var("EXT_SUFFIX")
                                                            or ".so"))


_BUILDS: dict[int, Future] = {}


def prepare(substeps: int) -> None:
    """Start the compiler on the loops' extension when the cache does not hold it, in a
    thread that waits on it, so that the build runs beside the caller's other work (a cold
    `verify` derives and checks the paper's findings meanwhile); `compiled` waits for it."""
    if substeps in _BUILDS or _library(substeps).exists():
        return
    sources = _sources(substeps)
    _BUILDS[substeps] = ThreadPoolExecutor(1).submit(_compile, sources, _library(substeps))


@cache
def compiled(substeps: int) -> ModuleType:
    """The loops' extension for the simulator's RK4 of `substeps`, built once into the
    cache (again when it does not load) and loaded once per process."""
    library = _library(substeps)
    if substeps in _BUILDS:
        try:
            _BUILDS.pop(substeps).result()
        except OSError:
            pass  # built again below
    if library.exists():
        try:
            return load_extension(library, MODULE)
        except (ImportError, OSError):
            pass  # damaged: built again below
    sources = _sources(substeps)
    try:
        return load_extension(_compile(sources, library), MODULE)
    except OSError as error:
        warnings.warn(f"loop cache not written ({error}); building in a temporary folder",
                      stacklevel=2)
        scratch = Path(tempfile.mkdtemp(prefix="hovercraft_loops_"))
        return load_extension(_compile(sources, scratch / library.name), MODULE)


def _sources(substeps: int) -> dict[str, str]:
    from ..emit.casadi_output import generate_raw, normalise
    from ..emit.rendering import environment, render_template
    from .loops import loop_functions

    source, header = (normalise(text, _VARIANT)
                      for text in generate_raw(loop_functions(substeps), "loop_kernels", _VARIANT))
    values = dict(stamp=f"/* the analysed loops, the plant by RK4 in {substeps} substeps */",
                  module=MODULE, format="d", real="double", core=CORE, measured=len(MEASURED),
                  parameters=PARAMETERS, outputs=OUTPUTS,
                  loops=[dict(name=name, reference=width) for name, (_, width) in LOOPS.items()])
    values["buffers"] = render_template("buffers.c.jinja", **values)
    module = environment(__package__).get_template("flights_module.c.jinja").render(**values)
    return {"loop_kernels.c": source, "loop_kernels.h": header, "loops_module.c": module}


def _compile(sources: dict[str, str], library: Path) -> Path:
    python = Path(sysconfig.get_paths()["include"])
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent) as scratch:
        files = []
        for name, text in sources.items():
            (Path(scratch) / name).write_text(text)
            files += [Path(scratch) / name] if name.endswith(".c") else []
        return compile_shared(files, library, flags=FLAGS, include=[Path(scratch), python])
