"""Property-based fuzzing: mutated design files through the CLI, odd arguments through the
Python API. Whatever the input, a command exits 0, 1 or 2 with no traceback, and the API
answers or raises ValueError / TypeError.

The examples are derandomized and bounded so the suite stays fast and reproducible;
HOVERCRAFT_FUZZ=deep runs many more (and random) ones.
"""

from __future__ import annotations

import math
import os
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from hovercraft_codegen.cli import main
from hovercraft_codegen.design import SECTIONS
from hovercraft_codegen.design import keys as section_keys
from hovercraft_codegen.paths import DESIGN_FILE, checkout_root

# capsys is function-scoped: each example reads and clears it, so sharing it is sound.
HEALTH = [HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
settings.register_profile("suite", derandomize=True, deadline=None, database=None,
                          suppress_health_check=HEALTH)
settings.register_profile("deep", deadline=None, max_examples=2000, suppress_health_check=HEALTH)
settings.load_profile("deep" if os.environ.get("HOVERCRAFT_FUZZ") == "deep" else "suite")
DEEP = os.environ.get("HOVERCRAFT_FUZZ") == "deep"

DESIGN_PATH = checkout_root() / DESIGN_FILE  # module level: the strategies are built at import
BASE = tomllib.loads(DESIGN_PATH.read_text())


# --- design files -------------------------------------------------------------------------

def _paths(data: dict) -> list[tuple]:
    """Every value of the design file, as a path of keys (and list indices)."""
    found = []
    for section, table in data.items():
        tables = table.items() if section == "scenario" else [(None, table)]
        for name, keys in tables:
            prefix = (section,) if name is None else (section, name)
            for key, value in keys.items():
                found.append((*prefix, key))
                if isinstance(value, list):
                    found += [(*prefix, key, i) for i in range(len(value))]
    return found


PATHS = _paths(BASE)
ODD_VALUES = [0, 0.0, -1, -1.0, 1e308, -1e308, 5e-324, -5e-324, math.nan, math.inf, -math.inf,
              2**64, -(2**63), 10**400, True, False, "", "x" * 100_000, "1.0", "nan", "../x",
              [], [1.0], [1.0, 2.0, 3.0], [math.nan, 0.0], ["a", "b"], {}, {"k": 1.0}]


def _check_of(path: tuple):
    """The validation rule of the key at `path` (None for an unknown key)."""
    spec = section_keys(SECTIONS[path[0]]).get(path[2] if path[0] == "scenario" else path[1])
    return None if spec is None else spec.rule


def _edges(path: tuple) -> list:
    """Values at and just beyond the documented range of the key at `path`."""
    check = _check_of(path)
    if check is not None and isinstance(path[-1], int):
        check = check.element or check
    if check is None or check.bounds is None:
        return []
    low, high = check.bounds
    if check.integer:
        return [low, high, low - 1, high + 1]
    beyond = [low - max(abs(low), 1.0) * 1e-9, high + max(abs(high), 1.0) * 1e-9]
    return [float(low), float(high), math.nextafter(low, math.inf), math.nextafter(high, -math.inf),
            *beyond]


def _inside(path: tuple) -> list:
    """The ends of the documented range of the key at `path`, and values just inside."""
    edges = _edges(path)
    return edges[:4] if edges else []


@st.composite
def mutations(draw, inside: bool = False) -> tuple[dict, list[str]]:
    """The paper's design with one to three values changed, deleted or added; `inside`:
    one to four values moved to the ends of their ranges (a valid design, mostly)."""
    data = tomllib.loads(DESIGN_PATH.read_text())
    said = []
    kinds = ["inside"] if inside else ["odd", "odd", "edge", "edge", "float", "delete", "unknown"]
    for _ in range(draw(st.integers(1, 4 if inside else 3))):
        path = draw(st.sampled_from(PATHS))
        kind = draw(st.sampled_from(kinds))
        parent = data
        for key in path[:-1]:
            present = isinstance(parent, dict) and key in parent or \
                isinstance(parent, list) and isinstance(key, int) and key < len(parent)
            parent = parent[key] if present else None
        if not isinstance(parent, (dict, list)) or isinstance(parent, list) and path[-1] >= len(parent):
            continue  # an earlier mutation replaced what held this value
        if isinstance(parent, list) and kind in ("delete", "unknown"):
            kind = "odd"
        if kind == "delete":
            parent.pop(path[-1], None)
        elif kind == "unknown":
            parent[draw(st.sampled_from(["k4", "Mass", "x" * 300, "sigma v"]))] = 1.0
        else:
            if kind == "inside" and _inside(path):
                value = draw(st.sampled_from(_inside(path)))
            elif kind == "inside":
                continue
            elif kind == "edge" and _edges(path):
                value = draw(st.sampled_from(_edges(path)))
            elif kind == "float":
                value = draw(st.floats(allow_nan=True, allow_infinity=True))
            else:
                value = draw(st.sampled_from(ODD_VALUES))
            parent[path[-1]] = value
        said.append(f"{kind} {path}")
    return data, said


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else "inf" if value == math.inf else "-inf" \
            if value == -math.inf else repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(map(_toml_value, value)) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _toml_key(key: str) -> str:
    return key if key.replace("_", "").replace("-", "").isalnum() else _toml_value(key)


def to_toml(data: dict) -> str:
    lines = []
    for section, table in data.items():
        tables = table.items() if section == "scenario" and isinstance(table, dict) else [(None, table)]
        for name, keys in tables:
            header = section if name is None else f"{section}.{_toml_key(name)}"
            if not isinstance(keys, dict):
                lines.append(f"{_toml_key(header)} = {_toml_value(keys)}")
                continue
            lines.append(f"[{header}]")
            lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in keys.items()]
    return "\n".join(lines) + "\n"


def test_the_toml_writer_round_trips_the_design():
    assert tomllib.loads(to_toml(BASE)) == BASE


def assert_contract(argv: list[str], capsys) -> int:
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse's usage errors
        code = stop.code
    err = capsys.readouterr().err
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err and "internal error" not in err, err
    if code == 2:
        assert len(err.strip().splitlines()) == 1, err  # refused before any work (or progress)
    event(f"{argv[0]} exit {code}")
    return code


def _write(data: dict, folder: Path) -> Path:
    path = folder / "design.toml"
    path.write_text(to_toml(data), encoding="utf-8")
    return path


@settings(max_examples=2000 if DEEP else 80)
@given(mutations())
def test_verify_survives_any_design_file(capsys, mutated):
    data, _ = mutated
    with tempfile.TemporaryDirectory() as folder:
        assert_contract(["verify", str(_write(data, Path(folder))), "--json"], capsys)


@settings(max_examples=300 if DEEP else 4)
@given(mutations(inside=True))
def test_verify_finishes_anywhere_inside_the_ranges(capsys, mutated):
    """A valid design runs every analysis (the sampled loop's too: seconds each), so fewer."""
    data, _ = mutated
    with tempfile.TemporaryDirectory() as folder:
        assert_contract(["verify", str(_write(data, Path(folder))), "--json"], capsys)


def _short_flight(data: dict) -> str:
    """About 20 control periods, at least 1 s and at most 30 s of flight."""
    rate = data.get("loop", {}).get("rate_hz") if isinstance(data.get("loop"), dict) else None
    ok = isinstance(rate, (int, float)) and not isinstance(rate, bool) and 0.1 <= rate <= 1e4
    return f"{min(30.0, max(1.0, 20.0 / rate)) if ok else 1.0:g}"


@settings(max_examples=300 if DEEP else 10)
@given(st.one_of(mutations(), mutations(inside=True)))
def test_generate_and_a_short_simulate_survive_any_design_file(capsys, mutated):
    data, _ = mutated
    with tempfile.TemporaryDirectory() as folder:
        path = _write(data, Path(folder))
        assert_contract(["generate", str(path), "--out", f"{folder}/generated"], capsys)
        assert_contract(["simulate", str(path), "--scenario", "experiment", "--duration",
                         _short_flight(data), "--out", f"{folder}/simulation"], capsys)


# --- the Python API -------------------------------------------------------------------------

@pytest.fixture(scope="module", params=["double", "single"])
def controller(request):
    from hovercraft_codegen import load_generated

    return load_generated(precision=request.param)


N = 3
SHAPES = {2: [(2,), (N, 2), (2, N), (1, 2), (), (N,), (3,)], 1: [(), (N,), (N, 1), (2,), (1,)]}
DTYPES = [np.float64, np.float32, np.int64, np.bool_, np.complex128, object]
FILL = st.sampled_from([0.0, 1.0, -3.5, 1e308, -1e308, 5e-324, 1e-30, math.nan, math.inf, -math.inf])


@st.composite
def arguments(draw, width: int, batch: bool):
    """One argument: usually well formed (a single value, or N of them in a batch), else
    of an odd shape or dtype; its values are drawn among the extremes, NaN and ±∞."""
    if draw(st.booleans()):
        shape = ((N, width) if width > 1 else (N,)) if batch else ((width,) if width > 1 else ())
    else:
        shape = draw(st.sampled_from(SHAPES[width]))
    dtype = np.float64 if draw(st.booleans()) else draw(st.sampled_from(DTYPES))
    values = draw(st.lists(FILL, min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))
    array = np.array(values, dtype=float).reshape(shape)
    with np.errstate(all="ignore"):
        return array.astype(dtype) if dtype is not object else array.astype(object)


LAW = (("p", 2), ("psi", 1), ("omega", 1), ("v_hat", 2), ("fv_hat", 2), ("fomega_hat", 1),
       ("pd", 2), ("pd1", 2), ("pd2", 2), ("pd3", 2))


@st.composite
def calls(draw):
    batch = draw(st.booleans())
    function = draw(st.sampled_from(["control_law", "step", "init", "reference"]))
    names = {"control_law": LAW, "init": LAW[:3], "step": LAW[:3] + LAW[6:],
             "reference": (("t", 1),)}[function]
    return function, batch, {name: draw(arguments(width, batch)) for name, width in names}


def _finite(values) -> bool:
    return all(np.all(np.isfinite(np.asarray(v, dtype=complex))) for v in values)


_ZERO2 = np.zeros(2)
# a NaN in the measurement alone: a missing measurement (COASTING), not an invalid input
_NAN_MEASUREMENT = ("step", False, {"p": np.array([0.0, np.nan]), "psi": np.array(0.0),
                                    "omega": np.array(0.0), "pd": _ZERO2, "pd1": _ZERO2,
                                    "pd2": _ZERO2, "pd3": _ZERO2})


@settings(max_examples=2000 if DEEP else 150)
@given(call=calls())
@example(call=_NAN_MEASUREMENT)
def test_the_api_answers_or_raises_value_or_type_error(controller, call):
    function, batch, kwargs = call
    state = None
    if function == "step":
        state = controller.init(np.zeros((N, 2)), np.zeros(N), np.zeros(N)) if batch else \
            controller.init([0.0, 0.0], 0.0, 0.0)
        before = state.copy()
    try:
        with np.errstate(all="ignore"):
            if function == "step":
                result = controller.step(state, **kwargs)
            else:
                result = getattr(controller, function)(**kwargs)
    except (ValueError, TypeError) as error:
        assert str(error)
        return
    if function == "step":
        thrust, torque, status = (np.atleast_1d(r) for r in result)
        assert np.all(np.isfinite(thrust)) and np.all(np.isfinite(torque))  # a safe command
        invalid = (status.astype(int) & controller.INVALID_INPUT) != 0
        coasted = (status.astype(int) & (controller.COASTING | controller.SAFE)) != 0
        measurement = [kwargs[name] for name, _ in LAW[:3]]
        if not _finite(v for name, v in kwargs.items() if name not in dict(LAW[:3])):
            assert np.any(invalid)  # a non-finite reference: the safe command
        elif not _finite(measurement):
            assert np.any(coasted)  # a non-finite measurement is a missing one: coasted through
        rows = np.atleast_2d(state)[invalid]
        assert np.array_equal(rows, np.atleast_2d(before)[invalid])  # untouched on invalid input
    elif function == "init":
        assert np.all(np.isfinite(result))
    elif function == "reference":
        t = np.asarray(kwargs["t"], dtype=float)  # NaN beyond the C time's 2^30 ticks
        inside = np.isfinite(t) & (np.abs(t) < 2**30 / controller.rate_hz)
        for part in result:
            assert np.array_equal(np.ravel(np.all(np.isfinite(part), axis=-1)), np.ravel(inside))
