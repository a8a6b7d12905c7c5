"""`Design.replace`, validated as the loader validates."""

from __future__ import annotations

import pytest

from hovercraft_codegen.design import DesignError


def test_design_replace_validates_as_the_loader_does(design):
    for sections, message in [({"observer": {"sigma_v": -5.0}}, r"\[observer\] sigma_v = -5.0"),
                              ({"observer": {"zeta_v": 12.0}}, r"\[observer\] zeta_v = 12.0"),
                              ({"loop": {"discretisation": "rk4"}}, r'one of "euler", "exact"'),
                              ({"vehicle": {"weight": 1.0}}, r"\[vehicle\].*weight"),
                              ({"gains": {}}, r"no section 'gains'")]:
        with pytest.raises(DesignError, match=message):
            design.replace(**sections)
    assert design.replace(observer={"sigma_v": 40.0}).observer.sigma_v == 40.0
