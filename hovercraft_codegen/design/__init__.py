"""Design file: load a TOML design into a frozen, validated configuration.

The sections are dataclasses whose fields carry their rules (:mod:`.sections`); the loader
checks every key at the boundary (:mod:`.loading`), and a bad file raises
:class:`DesignError` with one line naming the key, the value found and what is allowed.
"""

from ..errors import DesignError
from .loading import (
    MAX_TICKS,
    MIN_TICKS,
    design_data,
    dump_design,
    load_design,
    parse_design,
    ticks_problem,
)
from .rules import Rule, check_argument, integer, number, one_of, shown
from .sections import (
    BUDGET,
    DISCRETISATIONS,
    DURATION,
    NOMINAL,
    OBJECTIVES,
    REFERENCE_KINDS,
    REFERENCES,
    SECTIONS,
    SEED,
    TUNED_GAINS,
    Controller,
    Design,
    DisturbanceBounds,
    EllipseReference,
    ExpressionReference,
    Key,
    Limits,
    LissajousReference,
    Loop,
    Observer,
    PointReference,
    Reference,
    Scenario,
    Simulation,
    Tuning,
    Vehicle,
    WaypointsReference,
    keys,
    optional_keys,
)
from .table import KeyRow, key_rows, markdown_table, ranges

__all__ = [
    "DesignError", "Vehicle", "Controller", "Observer", "DisturbanceBounds", "Loop", "Limits",
    "Reference", "EllipseReference", "PointReference", "LissajousReference",
    "ExpressionReference", "WaypointsReference", "Simulation", "Scenario", "Tuning", "Design",
    "load_design", "parse_design", "dump_design", "design_data", "DISCRETISATIONS", "Rule",
    "Key", "KeyRow", "keys", "optional_keys", "key_rows", "markdown_table", "ranges",
    "check_argument", "number", "integer", "one_of", "shown", "ticks_problem", "MIN_TICKS",
    "MAX_TICKS", "BUDGET", "DURATION", "SEED", "NOMINAL", "OBJECTIVES", "REFERENCE_KINDS",
    "REFERENCES", "SECTIONS", "TUNED_GAINS",
]
