"""Symbolic design, certification and C code generation for observer-based backstepping
control of an underactuated hovercraft."""

__version__ = "0.1.0"

__all__ = ["__version__", "load_generated"]


def load_generated(path=None, *, precision: str = "double"):
    """Build (if needed) and load the generated controller; see :mod:`.wrapper`."""
    from .wrapper import load_generated as load

    return load(path, precision=precision)
