"""Symbolic design, certification and C code generation for observer-based backstepping
control of an underactuated hovercraft."""

from ._version import __version__

__all__ = ["__version__", "load_generated"]


def load_generated(path=None, *, precision: str = "double"):
    """Build (if needed) and load the generated controller; see :mod:`.wrapper`."""
    from .runtime.wrapper import load_generated as load

    return load(path, precision=precision)
