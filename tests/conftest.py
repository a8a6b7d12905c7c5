"""Shared fixtures: the checkout, its design file and generated/ folder, the loaded design;
the `toolchain` marker's skip where the cross compiler is missing."""

import shutil
from pathlib import Path

import pytest

from hovercraft_codegen.design import load_design
from hovercraft_codegen.toolchain import BuildConfig

ARM_CC = BuildConfig().cross_compiler


@pytest.fixture(scope="session")
def root() -> Path:
    """The checkout the tests run from."""
    return Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def design_path(root: Path) -> Path:
    return root / "design" / "hovercraft.toml"


@pytest.fixture(scope="session")
def generated_dir(root: Path) -> Path:
    """The checked-in generated/ folder."""
    return root / "generated"


@pytest.fixture(scope="session")
def design(design_path: Path):
    return load_design(design_path)


@pytest.fixture
def design_text(design_path: Path) -> str:
    return design_path.read_text()


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """`toolchain` tests skip, with the reason, where arm-none-eabi-gcc is not installed."""
    if shutil.which(ARM_CC) is not None:
        return
    skip = pytest.mark.skip(reason=f"{ARM_CC} not found (`make toolchain` installs it)")
    for item in items:
        if "toolchain" in item.keywords:
            item.add_marker(skip)
