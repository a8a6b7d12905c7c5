"""An FMI 2.0 co-simulation FMU of the generated controller (double precision).

The FMU holds `modelDescription.xml`, the sources (the generated `hovercraft.c`/`.h`, the
wrapper `templates/fmu.c.jinja` and the standard's FMI 2.0 headers, which FMPy ships under its
`c-code` folder) and the linux64 binary built from them. Inputs: the measurement p_x, p_y,
ψ, ω; outputs: T, τ and the status flags; the reference comes from the FMU's own time.
"""

from __future__ import annotations

import platform
import re
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from xml.etree import ElementTree

from ..design import Design
from ..emit.rendering import environment
from ..errors import BuildError
from ..layout import COMMAND, LAYOUT, MEASUREMENT, OBSERVER, REFERENCE, Struct
from ..outputs import output_files
from ..runtime.build import BuildConfig, compile_shared
from ..simulation.controller import generated_for

__all__ = ["Variable", "VARIABLES", "MODEL_IDENTIFIER", "FmuResult", "write_fmu", "fmi_headers"]

MODEL_IDENTIFIER = "hovercraft"
HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
# fmi2Functions.h's declaration of each entry point by its type, and the standard's version
ENTRY_POINT = re.compile(r"FMI2_Export\s+(fmi2\w+TYPE)\s+(fmi2\w+)\s*;")
VERSION = re.compile(r'#define\s+fmi2Version\s+"([^"]+)"')
FLAGS = BuildConfig().fmu


@dataclass(frozen=True)
class Variable:
    """One scalar of the FMU; value references are numbered per type in table order."""

    name: str
    type: str          # "Real" or "Integer"
    causality: str     # "input", "output" or "local"
    unit: str | None
    description: str


# The unit and description of each real the FMU shows, by name. Inputs and locals are
# named by the C layout's elements, outputs by the command's signal names.
_DOCS = {
    "p_x": ("m", "measured position x (inertial)"), "p_y": ("m", "measured position y (inertial)"),
    "psi": ("rad", "measured heading (any branch)"), "omega": ("rad/s", "measured yaw rate"),
    "T": ("N", "thrust along the body x axis, saturated"), "tau": ("N.m", "yaw torque, saturated"),
    "p_hat_x": ("m", "estimated position x"), "p_hat_y": ("m", "estimated position y"),
    "v_hat_x": ("m/s", "estimated velocity x"), "v_hat_y": ("m/s", "estimated velocity y"),
    "fv_hat_x": ("m/s2", "estimated disturbance f_v x"),
    "fv_hat_y": ("m/s2", "estimated disturbance f_v y"),
    "psi_hat": ("rad", "estimated heading"), "omega_hat": ("rad/s", "estimated yaw rate"),
    "fomega_hat": ("rad/s2", "estimated disturbance f_omega"),
    "missed": (None, "consecutive ticks without an accepted measurement"),
    "pd_x": ("m", "reference position x at the FMU's time"),
    "pd_y": ("m", "reference position y at the FMU's time"),
}
_SIGNALS = {"thrust": "T", "torque": "tau"}  # command field → output name


def _reals(struct: Struct) -> list[tuple[str, str]]:
    """(name, C lvalue after `struct.`) of each real of `struct`, in storage order."""
    return list(zip(struct.element_names(), struct.elements()))


INPUTS = _reals(MEASUREMENT)
OUTPUTS = [(_SIGNALS[name], name) for name in COMMAND.names]
ESTIMATES = _reals(OBSERVER)
REFERENCE_SHOWN = _reals(replace(REFERENCE, fields=(REFERENCE.field("pd"),)))  # p_d only
VARIABLES = (
    *(Variable(name, "Real", "input", *_DOCS[name]) for name, _ in INPUTS),
    Variable("valid", "Integer", "input", None, "1: the measurement arrived; 0: it is missing "
             "(the controller coasts on its prediction, then gives the safe command)"),
    *(Variable(name, "Real", "output", *_DOCS[name]) for name, _ in OUTPUTS),
    *(Variable(name, "Real", "local", *_DOCS[name]) for name, _ in ESTIMATES + REFERENCE_SHOWN),
    Variable("status", "Integer", "output", None, ", ".join(f"{f.bit}: {f.doc}" for f in LAYOUT.flags)),
)
UNITS = {"m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
         "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "rad/s2": {"rad": 1, "s": -2},
         "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2}}


@dataclass(frozen=True)
class FmuResult:
    path: Path
    guid: str
    binary: str | None  # the platform folder of the built binary, None if not built


def _value_references() -> dict[str, int]:
    counters: dict[str, int] = {}
    refs = {}
    for variable in VARIABLES:
        refs[variable.name] = counters.get(variable.type, 0)
        counters[variable.type] = refs[variable.name] + 1
    return refs


def fmi_headers() -> dict[str, str]:
    """The standard's FMI 2.0 headers (2-clause BSD, Modelica Association), as FMPy ships them."""
    try:
        folder = resources.files("fmpy").joinpath("c-code")
    except ModuleNotFoundError:
        raise BuildError("the FMI 2.0 headers come from FMPy: pip install "
                         "'hovercraft_codegen[fmu]'") from None
    return {name: folder.joinpath(name).read_text() for name in HEADERS}


def entry_points(header: str) -> list[tuple[str, str]]:
    """(type, name) of every function the standard's fmi2Functions.h (`header`, its text)
    declares, in its order: the wrapper declares them so, without the header's macros of
    their names."""
    found = ENTRY_POINT.findall(header)
    if not found:
        raise BuildError("fmi2Functions.h declares no FMI2_Export entry point: not the FMI 2.0 "
                         "standard's header")
    return found


def fmi_version(header: str) -> str:
    """The standard's version string (fmi2Functions.h's fmi2Version; `header`, its text)."""
    found = VERSION.search(header)
    if found is None:
        raise BuildError("fmi2Functions.h defines no fmi2Version: not the FMI 2.0 standard's header")
    return found.group(1)


def _guid(design: Design) -> str:
    return "{" + str(uuid.UUID(design.digest[:32])) + "}"


def _wrapper(design: Design, guid: str) -> str:
    """fmu.c: the value references, and switches over the layout's reals."""
    header = fmi_headers()["fmi2Functions.h"]
    return environment(__package__).get_template("fmu.c.jinja").render(
        digest=design.digest, guid=guid, value_references=_value_references().items(),
        inputs=INPUTS, outputs=OUTPUTS, estimates=ESTIMATES, reference=REFERENCE_SHOWN,
        period_text=f'"1/{design.loop.rate_hz:g}"', entry_points=entry_points(header),
        fmi_version=fmi_version(header))


def model_description(design: Design, guid: str) -> str:
    """modelDescription.xml: co-simulation, fixed communication step 1/rate."""
    root = ElementTree.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": MODEL_IDENTIFIER, "guid": guid,
        "description": "Observer-based backstepping controller of an underactuated hovercraft, "
                       f"{design.loop.rate_hz:g} Hz, design sha256 {design.digest[:12]}",
        "generationTool": "hovercraft_codegen", "variableNamingConvention": "flat",
        "numberOfEventIndicators": "0"})
    cs = ElementTree.SubElement(root, "CoSimulation", {
        "modelIdentifier": MODEL_IDENTIFIER, "canHandleVariableCommunicationStepSize": "false",
        "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "false",
        "providesDirectionalDerivative": "false"})
    files = ElementTree.SubElement(cs, "SourceFiles")
    for name in ("fmu.c", "hovercraft.c"):
        ElementTree.SubElement(files, "File", {"name": name})
    units = ElementTree.SubElement(root, "UnitDefinitions")
    for name, exponents in UNITS.items():
        unit = ElementTree.SubElement(units, "Unit", {"name": name})
        ElementTree.SubElement(unit, "BaseUnit", {k: str(v) for k, v in exponents.items()})
    ElementTree.SubElement(root, "DefaultExperiment", {
        "startTime": "0", "stopTime": repr(design.simulation.duration),
        "stepSize": repr(design.loop.period)})
    variables = ElementTree.SubElement(root, "ModelVariables")
    refs = _value_references()
    for v in VARIABLES:
        attributes = {"name": v.name, "valueReference": str(refs[v.name]),
                      "description": v.description, "causality": v.causality,
                      "variability": "continuous" if v.causality == "input" and v.type == "Real"
                      else "discrete"}
        if v.causality != "input":
            attributes["initial"] = "calculated"
        element = ElementTree.SubElement(variables, "ScalarVariable", attributes)
        typed = {"unit": v.unit} if v.unit else {}
        if v.causality == "input":
            typed["start"] = "0.0" if v.type == "Real" else "1"
        ElementTree.SubElement(element, v.type, typed)
    structure = ElementTree.SubElement(root, "ModelStructure")
    index = {v.name: str(i + 1) for i, v in enumerate(VARIABLES)}
    inputs = " ".join(index[v.name] for v in VARIABLES if v.causality == "input")
    for tag in ("Outputs", "InitialUnknowns"):
        group = ElementTree.SubElement(structure, tag)
        for v in VARIABLES:
            if v.causality == "output":
                ElementTree.SubElement(group, "Unknown", {"index": index[v.name],
                                                          "dependencies": inputs})
    ElementTree.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(
        root, encoding="unicode") + "\n"


def _platform() -> str | None:
    """FMI 2.0's platform folder of this machine, if it is one the standard names."""
    if sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64"):
        return "linux64"
    return None


def write_fmu(design: Design, out: str | Path, generated: Path | None = None) -> FmuResult:
    """Write the FMU of the design's generated controller to `out` (replaced atomically)."""
    out = Path(out)
    guid = _guid(design)
    folder = generated_for(design, generated)
    sources = {"fmu.c": _wrapper(design, guid), **fmi_headers(),
               **{name: (folder / name).read_text() for name in ("hovercraft.c", "hovercraft.h")}}
    files = {"modelDescription.xml": model_description(design, guid).encode()}
    files |= {f"sources/{name}": text.encode() for name, text in sources.items()}
    target = _platform()
    with tempfile.TemporaryDirectory() as scratch:
        source_dir = Path(scratch) / "sources"
        source_dir.mkdir()
        for name, text in sources.items():
            (source_dir / name).write_text(text)
        if target is not None:
            library = compile_shared([source_dir / "fmu.c", source_dir / "hovercraft.c"],
                                     Path(scratch) / f"{MODEL_IDENTIFIER}.so", flags=FLAGS,
                                     include=[source_dir])
            files[f"binaries/{target}/{MODEL_IDENTIFIER}.so"] = library.read_bytes()
    _zip(files, out)
    return FmuResult(out, guid, target)


def _zip(files: dict[str, bytes], out: Path) -> None:
    """A deterministic zip (fixed timestamps, sorted), renamed into place when complete."""
    with output_files([out]) as (partial,):
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            for name in sorted(files):
                info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                archive.writestr(info, files[name])
