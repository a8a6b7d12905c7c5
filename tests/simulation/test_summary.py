"""The fractions of a flight's ticks under each status flag of the C API (generated/
hovercraft.h: thrust 1, torque 2 saturated, invalid input 4, coasting 8, gated 16, safe
32), counted by hand over a literal record."""

import numpy as np

from hovercraft_codegen.simulation.summary import _flags


def test_each_flag_is_counted_on_the_ticks_that_carry_it_whatever_the_others():
    statuses = np.array([[0, 1], [2, 16], [16 | 8, 4], [32, 16 | 32]], dtype=np.uint8)  # (tick, run)
    assert _flags(statuses) == {  # eighths: exact in binary
        "saturated_fraction": 2 / 8, "invalid_fraction": 1 / 8, "coasting_fraction": 1 / 8,
        "gated_fraction": 3 / 8, "safe_fraction": 2 / 8}
    assert _flags(np.zeros((3, 2))) == dict.fromkeys(_flags(statuses), 0.0)
