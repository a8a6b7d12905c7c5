"""The design file's reference table (`design.table.markdown_table`, the design-reference
page's source), read from the sections' field metadata: its columns, rows as literals, and
the Markdown escape of a `|` inside a cell."""

from hovercraft_codegen.design import markdown_table


def _rows() -> dict[str, str]:
    return {line.split(" | ")[0].removeprefix("| "): line for line in markdown_table().splitlines()}


def test_the_table_has_its_header_and_one_row_per_key():
    lines = markdown_table().splitlines()
    assert lines[:2] == ["| key | unit | meaning | allowed | default |", "|---|---|---|---|---|"]
    assert all(line.startswith("| `[") and line.endswith(" |") for line in lines[2:])
    assert _rows()["`[vehicle] mass`"] == (
        "| `[vehicle] mass` | kg | mass m of the vehicle | a finite number in [0.001, 10000] kg "
        "| required |")


def test_a_searched_box_is_named_with_its_gain_and_default():
    assert _rows()["`[tuning] k1`"] == (
        "| `[tuning] k1` | 1/s | searched interval [low, high] of k1 | a list of 2 numbers, each "
        "in [0.001, 10000] 1/s | [0.2, 10.0] |")


def test_a_bar_inside_a_cell_is_escaped():
    row = _rows()["`[limits] torque_max`"]
    assert "largest \\|τ\\|, the torque's limit" in row and row.count(" | ") == 4


def test_an_infinite_default_of_either_sign_is_unbounded():
    rows = _rows()
    assert rows["`[limits] thrust_min`"].endswith(" | unbounded |")  # -inf
    assert rows["`[limits] thrust_max`"].endswith(" | unbounded |")  # +inf
