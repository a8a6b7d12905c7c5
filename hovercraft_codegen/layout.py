"""The C data layout of the generated controller: one table, everything else derived.

The structs of the C API (field order and widths in reals), the status bits, and the state
of the simulated plant. The header's structs, the binding's buffer widths, the kernels'
argument vectors, the Python sizes and the simulator's indices are all read from here, so
adding a field is one line of `LAYOUT`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

__all__ = ["Variant", "VARIANTS", "variants", "Field", "Struct", "Flag", "Layout", "LAYOUT", "MEASUREMENT",
           "REFERENCE", "OBSERVER", "ESTIMATE", "COMMAND", "PLANT", "FLAGS", "INVALID_INPUT",
           "COASTING", "GATED", "SAFE", "MISSING",
           "THRUST_SATURATED", "TORQUE_SATURATED", "SATURATED", "LAW_INPUTS", "REFERENCE_EXTRA"]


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


Precision = Literal["double", "single"]


def variants(prefix: str, precisions: tuple[Precision, ...] = ("double", "single")) -> tuple[Variant, ...]:
    """The variants of `prefix`: "double" as `prefix`, "single" as `prefix_f32`."""
    made = {"double": Variant(prefix, "double", "d"), "single": Variant(f"{prefix}_f32", "float", "f")}
    return tuple(made[p] for p in precisions)


VARIANTS = variants("hovercraft")


@dataclass(frozen=True)
class Field:
    """One field of a struct: `width` reals (an array when more than one).

    symbol: the attribute of `symbolic.model.symbols()` it holds ("pd[1]" indexes a tuple);
    measured: for an estimate, the measured field it starts from; angle: kept in [-π, π).
    """

    name: str
    width: int
    symbol: str
    measured: str | None = None
    angle: bool = False


@dataclass(frozen=True)
class Struct:
    """A struct of reals, fields in storage order."""

    name: str
    doc: str
    fields: tuple[Field, ...]

    @property
    def size(self) -> int:
        return sum(f.width for f in self.fields)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    @property
    def derived(self) -> "Struct":
        """The fields that hold symbols of the derivation, the C code's bookkeeping dropped:
        what the kernels compute on (the same offsets while the bookkeeping comes last)."""
        return Struct(self.name, self.doc, tuple(f for f in self.fields if f.symbol is not None))

    @property
    def widths(self) -> tuple[int, ...]:
        return tuple(f.width for f in self.fields)

    def field(self, name: str) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"{self.name} has no field {name!r}; fields: {', '.join(self.names)}")

    def offset(self, name: str) -> int:
        """Index of the first real of field `name` in the struct."""
        self.field(name)
        return sum(f.width for f in self.fields[:self.names.index(name)])

    def slice(self, name: str) -> slice:
        start = self.offset(name)
        return slice(start, start + self.field(name).width)

    def indices(self, names: tuple[str, ...] | list[str]) -> list[int]:
        """The indices of the reals of fields `names`, in that order."""
        return [i for name in names for i in range(*self.slice(name).indices(self.size))]

    def split(self, reals):
        """`reals` (this struct's, in storage order) field by field: a slice for a field of
        more than one real, the real itself for one (the wrapper's arguments)."""
        return tuple(reals[self.slice(f.name)] if f.width > 1 else reals[self.offset(f.name)]
                     for f in self.fields)

    def elements(self) -> list[str]:
        """Each real as `field` or `field[i]` (the C lvalue after `struct.`)."""
        return [f.name + (f"[{i}]" if f.width > 1 else "") for f in self.fields for i in range(f.width)]

    def element_names(self) -> tuple[str, ...]:
        """Each real by name: `field` or `field_x`, `field_y` (`field_0`, ... beyond two)."""
        axes = lambda width: "xy" if width == 2 else [str(i) for i in range(width)]  # noqa: E731
        return tuple(f.name if f.width == 1 else f"{f.name}_{a}"
                     for f in self.fields for a in (axes(f.width) if f.width > 1 else [""]))


@dataclass(frozen=True)
class Flag:
    """A status bit; `saturates` names the command field whose clipping sets it."""

    name: str
    bit: int
    doc: str
    saturates: str | None = None


@dataclass(frozen=True)
class Layout:
    """The whole C boundary: the API's structs, the status bits, and the plant's state."""

    measurement: Struct
    reference: Struct
    observer: Struct
    command: Struct
    flags: tuple[Flag, ...]
    plant: Struct
    law_inputs: tuple[tuple[str, str], ...] = field(default=())  # (struct, field) of control_law

    @property
    def structs(self) -> tuple[Struct, ...]:
        """The API's structs in the header's order."""
        return (self.measurement, self.reference, self.observer, self.command)

    def flag(self, name: str) -> int:
        return next(f.bit for f in self.flags if f.name == name)

    @property
    def saturation_flags(self) -> tuple[Flag, ...]:
        return tuple(f for f in self.flags if f.saturates is not None)

    @property
    def measured(self) -> list[int]:
        """Where the measured reals sit in the plant state."""
        return self.plant.indices(self.measurement.names)

    def law_columns(self) -> list[tuple[Struct, Field]]:
        """control_law's arguments: (struct, field) in call order."""
        by_name = {s.name: s for s in (*self.structs, self.plant)}
        return [(by_name[s], by_name[s].field(f)) for s, f in self.law_inputs]


LAYOUT = Layout(
    measurement=Struct(
        "measurement",
        "Measured each tick: position p (m), heading psi (rad, any branch), yaw rate omega (rad/s).",
        (Field("p", 2, "p"), Field("psi", 1, "psi"), Field("omega", 1, "w"))),
    reference=Struct(
        "reference", "Reference trajectory p_d and its first three time derivatives.",
        (Field("pd", 2, "pd[0]"), Field("pd1", 2, "pd[1]"), Field("pd2", 2, "pd[2]"),
         Field("pd3", 2, "pd[3]"))),
    observer=Struct(
        "observer",
        "Observer state: estimates of p, v, f_v, psi (kept in [-pi, pi)), omega, f_omega; "
        "missed, the consecutive ticks without an accepted measurement.",
        (Field("p_hat", 2, "p_hat", measured="p"), Field("v_hat", 2, "v_hat"),
         Field("fv_hat", 2, "f_v_hat"), Field("psi_hat", 1, "psi_hat", measured="psi", angle=True),
         Field("omega_hat", 1, "w_hat", measured="omega"), Field("fomega_hat", 1, "f_w_hat"),
         Field("missed", 1, None))),
    command=Struct(
        "command", "Command: thrust T (N) along the body x axis, yaw torque tau (N m).",
        (Field("thrust", 1, "T"), Field("torque", 1, "tau"))),
    flags=(Flag("THRUST_SATURATED", 1, "the thrust was clipped to its limits", saturates="thrust"),
           Flag("TORQUE_SATURATED", 2, "the torque was clipped to its limit", saturates="torque"),
           Flag("INVALID_INPUT", 4, "non-finite reference or state: safe command, state untouched"),
           Flag("COASTING", 8, "no measurement: command from the observer's prediction"),
           Flag("GATED", 16, "measurement refused: its position innovation exceeds the gate"),
           Flag("SAFE", 32, "no measurement for longer than max_coast: safe command")),
    plant=Struct(
        "plant", "True plant state: position, velocity, heading, yaw rate.",
        (Field("p", 2, "p"), Field("v", 2, "v"), Field("psi", 1, "psi"), Field("omega", 1, "w"))),
    law_inputs=(("measurement", "p"), ("measurement", "psi"), ("measurement", "omega"),
                ("observer", "v_hat"), ("observer", "fv_hat"), ("observer", "fomega_hat"),
                ("reference", "pd"), ("reference", "pd1"), ("reference", "pd2"),
                ("reference", "pd3")),
)

MEASUREMENT, REFERENCE, OBSERVER, COMMAND, PLANT = (
    LAYOUT.measurement, LAYOUT.reference, LAYOUT.observer, LAYOUT.command, LAYOUT.plant)
ESTIMATE = OBSERVER.derived  # the observer's estimates: the state of the derived observer
FLAGS = LAYOUT.flags
INVALID_INPUT = LAYOUT.flag("INVALID_INPUT")
THRUST_SATURATED = LAYOUT.flag("THRUST_SATURATED")
TORQUE_SATURATED = LAYOUT.flag("TORQUE_SATURATED")
SATURATED = THRUST_SATURATED | TORQUE_SATURATED
COASTING, GATED, SAFE = (LAYOUT.flag(n) for n in ("COASTING", "GATED", "SAFE"))
MISSING = COASTING | SAFE  # a tick without an accepted measurement
LAW_INPUTS = LAYOUT.law_columns()
REFERENCE_EXTRA = 2  # p_d'''' beside the reference struct in reference_at's output
