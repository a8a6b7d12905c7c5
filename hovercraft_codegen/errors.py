"""The errors of the library: each message is one line for the user, naming the value."""

from __future__ import annotations

__all__ = ["HovercraftError", "DesignError", "GenerationError", "BuildError"]


class HovercraftError(Exception):
    """Base of every error the library raises on purpose."""


class DesignError(HovercraftError, ValueError):
    """A design file or argument that cannot be used (the command line exits 2)."""


class GenerationError(HovercraftError):
    """The design is valid but code cannot be generated for it (exit 2)."""


class BuildError(HovercraftError, RuntimeError):
    """A compiler invocation failed; the message carries its diagnostics."""
