"""Shared fixtures."""

from pathlib import Path

import pytest

from hovercraft_codegen.design import load_design

ROOT = Path(__file__).resolve().parent.parent
DESIGN_PATH = ROOT / "design" / "hovercraft.toml"


@pytest.fixture(scope="session")
def design():
    return load_design(DESIGN_PATH)


@pytest.fixture
def design_text() -> str:
    return DESIGN_PATH.read_text()
