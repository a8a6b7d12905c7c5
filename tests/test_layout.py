"""The C layout table: everything that spells the layout follows from it, so adding a field
is one line (here: a yaw-bias estimate in the observer, a speed in the measurement and the plant)."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from hovercraft_codegen.emit.codegen import lvalues
from hovercraft_codegen.emit.rendering import render_template
from hovercraft_codegen.layout import (
    ESTIMATE,
    LAW_INPUTS,
    LAYOUT,
    MEASUREMENT,
    OBSERVER,
    PLANT,
    REFERENCE_EXTRA,
    Field,
    Layout,
)
from hovercraft_codegen.runtime.wrapper import STATE_SIZE
from hovercraft_codegen.simulation.sim import MEASURED
from hovercraft_codegen.symbolic.model import field_symbols, symbols
from hovercraft_codegen.symbolic.observer_form import OBSERVER_STATE, state_symbols


def with_field(struct_name: str, field: Field, layout: Layout = LAYOUT) -> Layout:
    """`layout` with one more field at the end of struct `struct_name`: the one-line change."""
    struct = getattr(layout, struct_name)
    return dataclasses.replace(layout, **{struct_name: dataclasses.replace(
        struct, fields=(*struct.fields, field))})


@pytest.fixture(scope="module")
def extended() -> Layout:
    layout = with_field("observer", Field("bias_hat", 1, "f_w_hat"))
    layout = with_field("measurement", Field("speed", 1, "w"), layout)
    return with_field("plant", Field("speed", 1, "w"), layout)


def template_values(layout: Layout) -> dict:
    """What the C templates need beside the layout, with placeholder values."""
    nothing = dict(name="k", ins=(), outs=())
    return dict(stamp="/* stamp */", prefix="hc", PREFIX="HC", real="double", single=False,
                guard="HC_H", module="_hc", format="d", digest="0", buffers="", kernels="",
                layout=layout, columns=layout.law_columns(), extra=REFERENCE_EXTRA,
                local={"measurement": "y", "observer": "obs", "reference": "ref"},
                lvalues=lvalues, rate_hz=45.0, scheme="exact", unchecked=[], max_coast=0, gate=0.0,
                limits=dataclasses.make_dataclass("L", ["thrust_min", "thrust_max", "torque_max"])(
                    -1.0, 1.0, float("inf")),
                calls={k: nothing for k in ("init", "step", "coast", "control_law", "reference")},
                reference=dict(form="constant", closed=False, phases=0, phase_per_tick=[],
                               phase_per_second=[], values=[0.0] * 10),
                width=layout.reference.size + REFERENCE_EXTRA,
                reference_kind="point")


def test_the_python_sizes_are_the_table_s():
    assert STATE_SIZE == OBSERVER.size == ESTIMATE.size + 1 == len(OBSERVER_STATE) + 1 == 10
    assert OBSERVER.names[-1] == "missed" and OBSERVER.offset("missed") == ESTIMATE.size
    assert OBSERVER_STATE[:2] == ("p_hat_x", "p_hat_y") and OBSERVER_STATE[-1] == "fomega_hat"
    assert MEASURED == [0, 1, 4, 5]  # p, ψ, ω in (p, v, ψ, ω)
    assert state_symbols() == field_symbols(ESTIMATE)
    x = symbols()
    assert field_symbols(MEASUREMENT) == [*x.p, x.psi, x.w]
    assert field_symbols(PLANT) == [*x.p, *x.v, x.psi, x.w]
    assert [f.name for _, f in LAW_INPUTS] == ["p", "psi", "omega", "v_hat", "fv_hat",
                                                "fomega_hat", "pd", "pd1", "pd2", "pd3"]


def test_an_added_field_moves_sizes_and_indices(extended):
    assert extended.observer.size == OBSERVER.size + 1
    assert extended.observer.element_names()[-1] == "bias_hat"
    assert extended.measurement.size == MEASUREMENT.size + 1
    assert extended.measured == [*MEASURED, PLANT.size]  # the speed follows ω in the plant
    assert extended.observer.indices(["bias_hat"]) == [OBSERVER.size]


def test_an_added_field_reaches_the_header(extended):
    header = render_template("api.h.jinja", **template_values(extended))
    observer = re.search(r"typedef struct \{\n(.*?)\} hc_observer;", header, re.S).group(1)
    assert observer.splitlines()[-1] == "    hc_real bias_hat;"
    assert "    hc_real speed;\n} hc_measurement;" in header
    for flag in LAYOUT.flags:
        assert re.search(rf"#define HC_{flag.name} {flag.bit} +/\* {re.escape(flag.doc)} \*/", header)


def test_an_added_field_reaches_the_finiteness_tests_and_the_binding(extended):
    values = template_values(extended)
    source = render_template("api.c.jinja", **values)
    assert "isfinite(observer->bias_hat)" in source and "isfinite(y->speed)" in source
    binding = render_template("python_module.c.jinja", **values)
    nx, ny = OBSERVER.size + 1, MEASUREMENT.size + 1
    assert f"widths[] = {{{ny}, {nx}, 8, 2}};" in binding          # control_law_batch
    assert f"widths[] = {{{nx}, {ny}, 8, 2, 1}};" in binding       # step_batch
    assert f"open_buffer(args[0], &state, true, &one, {nx})" in binding
    assert "obs = {{0, 0}, {0, 0}, {0, 0}, 0, 0, 0, 0, 0};" in binding  # every element zeroed


def test_the_binding_of_the_table_compiles_to_the_checked_in_text():
    """The checked-in binding is what the table gives (no hand-kept copy)."""
    binding = render_template("python_module.c.jinja", **template_values(LAYOUT))
    assert "static const Py_ssize_t widths[] = {2, 1, 1, 2, 2, 1, 2, 2, 2, 2};" in binding
    assert "control_law(p, psi, omega, v_hat, fv_hat, fomega_hat, \"\n" in binding


def test_unknown_fields_are_named():
    with pytest.raises(KeyError, match="observer has no field 'speed'"):
        OBSERVER.offset("speed")
    assert np.array_equal(np.arange(9)[OBSERVER.slice("v_hat")], [2, 3])


def test_split_gives_the_fields_as_the_wrapper_takes_them():
    p, psi, omega = MEASUREMENT.split(np.arange(4.0))
    assert np.array_equal(p, [0.0, 1.0]) and (psi, omega) == (2.0, 3.0)
    assert [np.size(f) for f in OBSERVER.split(np.zeros(OBSERVER.size))] == list(OBSERVER.widths)
