"""The public API's docstrings are numpydoc's form, checked by numpydoc itself: every
parameter documented in order, none documented that the signature lacks, a one-line summary,
and Returns and Raises sections (as python-control's tests/docstrings_test.py checks its own)."""

from __future__ import annotations

import pytest
from numpydoc.docscrape import FunctionDoc
from numpydoc.validate import validate

import hovercraft_codegen as hc

# PR01 a parameter not documented, PR02 one documented that does not exist, PR03 the wrong
# order, PR04 no type, SS06 a summary over more than one line, RT01 no Returns section
CHECKED = ("PR01", "PR02", "PR03", "PR04", "SS06", "RT01")
FUNCTIONS = [n for n in hc.__all__ if n != "__version__" and not n.endswith("Error")
             and n != "Design"]
ALL = [*FUNCTIONS, "Design", "Design.replace", "Design.scenario"]


def problems(import_path: str) -> list[tuple[str, str]]:
    """numpydoc's findings of the CHECKED kinds for one object."""
    return [(code, text) for code, text in validate(import_path)["errors"] if code in CHECKED]


def test_the_public_functions_are_the_curated_ones():
    assert sorted(FUNCTIONS) == sorted(["load_design", "verify", "certify", "generate",
                                        "load_generated", "simulate", "optimise", "select",
                                        "search"])


@pytest.mark.parametrize("name", ALL)
def test_every_parameter_is_documented_and_nothing_else(name):
    assert problems(f"hovercraft_codegen.{name}") == []


def public(name: str):
    obj = hc
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


@pytest.mark.parametrize("name", [*FUNCTIONS, "Design.replace", "Design.scenario"])
def test_each_function_says_what_it_raises(name):
    raises = FunctionDoc(public(name))["Raises"]
    assert raises and all(p.type.endswith("Error") and p.desc for p in raises), name


def documented_twice(a, b):
    """Add two numbers.

    Parameters
    ----------
    a : float
        The first.
    c : float
        Not a parameter.

    Returns
    -------
    float
        The sum.
    """
    return a + b


def undocumented_return(a):
    """Return a, raising nothing said.

    Parameters
    ----------
    a : float
        The value.
    """
    return a


def test_the_check_finds_a_missing_an_extra_parameter_and_no_returns():
    found = {code for code, _ in problems(f"{__name__}.documented_twice")}
    assert found == {"PR01", "PR02"}  # b undocumented, c documented but absent
    assert {code for code, _ in problems(f"{__name__}.undocumented_return")} == {"RT01"}
    assert FunctionDoc(undocumented_return)["Raises"] == []
