"""The design file's key table and `Design.replace`, validated as the loader validates."""

from __future__ import annotations

import pytest

from hovercraft_codegen.design import DesignError, key_rows, markdown_table, ranges


def test_every_key_has_a_documented_range(root):
    """The README's table of keys is the one the sections' field metadata give, and every
    key in it has a unit column and a meaning."""
    readme = (root / "README.md").read_text()
    assert markdown_table() in readme
    for row in key_rows():
        assert row.meaning and row.allowed, row.label
    assert len(key_rows()) == len(ranges()) == 79  # a new key changes this count on purpose


def test_design_replace_validates_as_the_loader_does(design):
    for sections, message in [({"observer": {"sigma_v": -5.0}}, r"\[observer\] sigma_v = -5.0"),
                              ({"observer": {"zeta_v": 12.0}}, r"\[observer\] zeta_v = 12.0"),
                              ({"loop": {"discretisation": "rk4"}}, r'one of "euler", "exact"'),
                              ({"vehicle": {"weight": 1.0}}, r"\[vehicle\].*weight"),
                              ({"gains": {}}, r"no section 'gains'")]:
        with pytest.raises(DesignError, match=message):
            design.replace(**sections)
    assert design.replace(observer={"sigma_v": 40.0}).observer.sigma_v == 40.0
