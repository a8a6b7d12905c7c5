"""Where things live: the checkout (when there is one), the user's cache folder."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["PACKAGE", "checkout_root", "default_generated", "default_design", "cache_root",
           "DESIGN_FILE"]

PACKAGE = Path(__file__).resolve().parent
CACHE_VARIABLE = "HOVERCRAFT_CODEGEN_CACHE"
DESIGN_FILE = Path("design", "hovercraft.toml")


def checkout_root() -> Path | None:
    """The repository the package runs from, or None when it is installed from a wheel."""
    root = PACKAGE.parent
    return root if (root / "pyproject.toml").is_file() and (root / "design").is_dir() else None


def default_generated() -> Path | None:
    """The checkout's generated/ folder, or None outside a checkout."""
    root = checkout_root()
    return root / "generated" if root is not None else None


def default_design() -> Path | None:
    """The design file used when none is given: design/hovercraft.toml in the working
    folder, else the checkout's; None when there is neither."""
    if DESIGN_FILE.is_file():
        return DESIGN_FILE
    root = checkout_root()
    return root / DESIGN_FILE if root is not None and (root / DESIGN_FILE).is_file() else None


def cache_root() -> Path:
    """The folder of build caches: $HOVERCRAFT_CODEGEN_CACHE, else the user's cache folder."""
    if os.environ.get(CACHE_VARIABLE):
        return Path(os.environ[CACHE_VARIABLE]).expanduser().resolve()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser().resolve() / "hovercraft_codegen"
