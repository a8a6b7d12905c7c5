"""Reading, validating and writing design files, and the reference table of their keys.

Every check happens here, at the boundary; a bad file raises :class:`DesignError` with one
line naming the key, the value found and what is allowed.
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from pathlib import Path
from typing import Any

from ..errors import DesignError
from .rules import finite, shown, spelled
from .sections import (
    KIND,
    NOMINAL,
    OPTIONAL_SECTIONS,
    REFERENCES,
    SCENARIO_NAME,
    SECTIONS,
    TUNED_GAINS,
    Design,
    Key,
    Limits,
    Reference,
    Scenario,
    Tuning,
    WaypointsReference,
    keys,
    optional_keys,
)

MIN_TICKS = 2  # a flight of fewer control periods has no statistics
MAX_TICKS = 10**7  # control periods of one flight: 2.6 days at 45 Hz, 83 min at 2 kHz


def ticks_problem(ticks: float, rate_hz: float) -> str | None:
    """None when a flight of `ticks` control periods at `rate_hz` is MIN_TICKS to MAX_TICKS
    of them, else what it is and what is allowed."""
    if MIN_TICKS <= ticks <= MAX_TICKS:
        return None
    return (f"is {ticks:.6g} control period(s) at {rate_hz:g} Hz; must be {MIN_TICKS} to "
            f"{MAX_TICKS:.0e} ({MIN_TICKS / rate_hz:g} s to {MAX_TICKS / rate_hz:g} s)")


def _name(key: str) -> str:
    """A key or section name as written, or quoted when it is not a plain name."""
    return key if re.fullmatch(r"[\w.-]{1,60}", key) else shown(key)


def _section(where: str, name: str, table: Any, cls: type,
             extra: dict[str, Any] | None = None) -> Any:
    """One table of the file as an instance of `cls`, every key checked by its rule."""
    if not isinstance(table, dict):
        raise DesignError(f"{where}: [{name}] must be a table, found {shown(table)}")
    described, optional = keys(cls), optional_keys(cls)
    for key in table:
        if key not in described:
            raise DesignError(f"{where}: unknown key [{name}] {_name(key)}; allowed: "
                              f"{', '.join(described)}")
    values = {}
    for key, spec in described.items():
        if key not in table:
            if key in optional:
                continue
            raise DesignError(f"{where}: missing key [{name}] {key}")
        values[key] = _value(where, name, key, table[key], spec)
    return cls(**values, **(extra or {}))


def _value(where: str, name: str, key: str, value: Any, spec: Key) -> Any:
    """A checked value as the section holds it: lists as tuples, numbers as floats."""
    problem = spec.rule(value)
    if problem:
        raise DesignError(f"{where}: [{name}] {key} = {shown(value)}: must be {problem}",
                          value=shown(value), allowed=problem)  # a key of the file, not a flag
    if isinstance(value, list):
        return tuple(value) if value and all(isinstance(v, bool) for v in value) else _floats(value)
    if finite(value) and not spec.rule.integer:
        return float(value)
    return value


def _floats(value: list) -> tuple:
    """A TOML list (of numbers, or of lists of numbers) as nested tuples of floats."""
    return tuple(_floats(v) if isinstance(v, list) else v if isinstance(v, str) else float(v)
                 for v in value)


def _reference(where: str, table: Any) -> Reference:
    """[reference]: the keys of its kind; waypoints with times or speed, not both."""
    if not isinstance(table, dict):
        raise DesignError(f"{where}: [reference] must be a table, found {shown(table)}")
    if "kind" not in table:
        raise DesignError(f"{where}: missing key [reference] kind")
    kind = table["kind"]
    if KIND(kind):
        raise DesignError(f"{where}: [reference] kind = {shown(kind)}: must be {KIND(kind)}")
    cls = REFERENCES[kind]
    for key in table:
        if key not in keys(cls):
            raise DesignError(f"{where}: unknown key [reference] {_name(key)} for kind = \"{kind}\"; "
                              f"allowed: {', '.join(keys(cls))}")
    reference = _section(where, "reference", table, cls)
    if isinstance(reference, WaypointsReference):
        _check_waypoints(where, reference)
    return reference


def _check_waypoints(where: str, ref: WaypointsReference) -> None:
    if ref.times is not None and ref.speed is not None:
        raise DesignError(f"{where}: [reference] kind = \"waypoints\" takes times or speed, "
                          "not both")
    if ref.times is None and ref.speed is None:
        raise DesignError(f"{where}: [reference] kind = \"waypoints\" needs times (s, at each "
                          "point) or speed (m/s along the legs)")
    legs = len(ref.points) - (0 if ref.closed else 1)
    if ref.times is not None and len(ref.times) != legs + 1:
        closing = " (closed: one more, the return to the first point)" if ref.closed else ""
        raise DesignError(f"{where}: [reference] times = {list(ref.times)!r}: must have "
                          f"{legs + 1} entries for {len(ref.points)} points{closing}")
    if ref.stop is not None and len(ref.stop) != len(ref.points):
        raise DesignError(f"{where}: [reference] stop = {shown(ref.stop)}: must "
                          f"have one entry (true or false) for each of the {len(ref.points)} points")
    ends = list(zip(ref.points, ref.points[1:] + ((ref.points[0],) if ref.closed else ())))
    if ref.speed is not None and any(a == b for a, b in ends):
        raise DesignError(f"{where}: [reference] points = {[list(p) for p in ref.points]!r}: "
                          "with speed, consecutive points must differ (a leg of zero length "
                          "has no time)")


def _check_box(where: str, tuning: Tuning) -> None:
    """Each gain's searched interval is [low, high] with low below high."""
    for name in TUNED_GAINS:
        low, high = tuning.box(name)
        if not low < high:
            raise DesignError(f"{where}: [tuning] {name} = {[low, high]!r}: must be [low, high] "
                              "with low below high")


def _scenarios(where: str, tables: Any) -> tuple[Scenario, ...]:
    if not isinstance(tables, dict) or not all(isinstance(t, dict) for t in tables.values()):
        raise DesignError(f"{where}: [scenario] must hold named tables such as [scenario.nominal]")
    for name in tables:
        if not SCENARIO_NAME.fullmatch(name):
            raise DesignError(f"{where}: scenario name {shown(name)}: must be 1 to 64 letters, "
                              "digits, _ or -")
    named = {name: _section(where, f"scenario.{name}", table, Scenario, {"name": name})
             for name, table in tables.items()}
    named.setdefault("nominal", NOMINAL)
    return tuple(named.values())


def parse_design(data: dict[str, Any], source: str = "<memory>") -> Design:
    """Validate a parsed TOML document into a :class:`Design`."""
    for name in data:
        if name not in SECTIONS:
            raise DesignError(f"{source}: unknown section [{_name(name)}]; allowed: "
                              f"{', '.join(SECTIONS)}")
    for name in SECTIONS:
        if name not in data and name not in OPTIONAL_SECTIONS:
            raise DesignError(f"{source}: missing section [{name}]")
    sections = {name: _section(source, name, table, SECTIONS[name]) for name, table in data.items()
                if name not in ("scenario", "reference")}
    sections["reference"] = _reference(source, data["reference"])
    if "scenario" in data:
        sections["scenarios"] = _scenarios(source, data["scenario"])
    limits = sections.get("limits", Limits())
    if limits.thrust_min >= limits.thrust_max:
        raise DesignError(f"{source}: [limits] thrust_min = {limits.thrust_min:g} must be below "
                          f"thrust_max = {limits.thrust_max:g}")
    _check_box(source, sections.get("tuning", Tuning()))
    design = Design(**sections, source=source)
    _check_link(design)
    problem = ticks_problem(design.simulation.duration * design.loop.rate_hz, design.loop.rate_hz)
    if problem:
        raise DesignError(f"{source}: [simulation] duration = {design.simulation.duration:g} s: "
                          f"{problem}")
    return design


def _check_link(design: Design) -> None:
    """A gate needs coasting (a refused measurement is a missing one, and the gate is lifted
    after max_coast of them); jitter must stay below one period."""
    loop = design.loop
    if loop.innovation_gate > 0 and loop.max_coast == 0:
        raise DesignError(f"{design.source}: [loop] innovation_gate = {loop.innovation_gate:g} "
                          "needs max_coast of at least 1 (a gated measurement is a missing one)")
    for s in design.scenarios:
        if s.loss > s.loss_burst / (1 + s.loss_burst):
            raise DesignError(f"{design.source}: [scenario.{s.name}] loss = {s.loss:g}: with "
                              f"loss_burst = {s.loss_burst:g} at most {s.loss_burst / (1 + s.loss_burst):.6g}"
                              " (gaps between bursts of at least one tick)")
        if s.jitter >= loop.period:
            raise DesignError(f"{design.source}: [scenario.{s.name}] jitter = {s.jitter:g}: must "
                              f"be below one period ({loop.period:g} s at {loop.rate_hz:g} Hz)")


def _table_data(obj: Any) -> dict[str, Any]:
    """The keys of a section as the design file holds them (defaults left out)."""
    table = {}
    for name in keys(type(obj)):
        field = obj.__dataclass_fields__[name]
        value = getattr(obj, name)
        if value is None or (field.default is not dataclasses.MISSING and value == field.default):
            continue
        table[name] = _lists(value)
    return table


def _lists(value: Any) -> Any:
    """Tuples (of tuples) as the lists of a TOML document."""
    return [_lists(v) for v in value] if isinstance(value, tuple) else value


def design_data(design: Design) -> dict[str, Any]:
    """The design as the parsed TOML document that :func:`parse_design` validates."""
    data = {name: _table_data(getattr(design, name)) for name in SECTIONS if name != "scenario"}
    data["scenario"] = {s.name: _table_data(s) for s in design.scenarios}
    return data


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return spelled(value)


def dump_design(design: Design, comment: str = "") -> str:
    """TOML text that :func:`parse_design` reads back into an equal design."""
    lines = [f"# {line}" for line in comment.splitlines()] + ([""] if comment else [])
    data = design_data(design)
    scenarios = data.pop("scenario")
    tables = [(name, table) for name, table in data.items()]
    tables += [(f"scenario.{name}", table) for name, table in scenarios.items()]
    for header, table in tables:
        if header == "tuning" and not table:  # every default: no section
            continue
        lines += [f"[{header}]", *(f"{k} = {_toml_value(v)}" for k, v in table.items()), ""]
    return "\n".join(lines)


def load_design(path: str | Path) -> Design:
    """Read and validate a design file.

    Parameters
    ----------
    path : str or Path
        The TOML design file.

    Returns
    -------
    Design
        The frozen, validated design; its ``source`` is `path`.

    Raises
    ------
    DesignError
        For a file that is missing, unreadable or not TOML, and for any key that is
        missing, unknown or out of its range (one line naming the key and the value).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DesignError(f"{path}: no such design file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise DesignError(f"{path}: cannot be read ({error})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise DesignError(f"{path}: not valid TOML ({error})") from None
    return parse_design(data, source=str(path))
