"""The generated controller of exactly a given design: the checked-in generated/ folder
when it was generated from that design, else one generated once into the user's cache.
The one place where the simulation calls the generator."""

from __future__ import annotations

import hashlib
import json
from functools import cache
from pathlib import Path

from ..design import Design
from ..paths import PACKAGE, cache_root
from ..runtime.wrapper import DEFAULT_GENERATED, GeneratedController, load_generated

__all__ = ["controller_for", "generated_for", "generated_at_hand", "generator_fingerprint"]

CACHE = cache_root() / "designs"


def _generated_digest(folder: Path) -> str | None:
    try:
        return json.loads((folder / "manifest.json").read_text())["design_digest"]
    except (OSError, ValueError, KeyError, TypeError):
        return None  # none, or not one that generate wrote: generate anew


def _cached(design: Design) -> Path:
    return CACHE / f"{design.digest[:16]}-{generator_fingerprint()}" / "generated"


def generated_at_hand(design: Design, generated: Path | None = None) -> Path | None:
    """The generated folder of exactly this design if one exists (`generated`, default
    generated/, or the cache's), without generating; None when there is none yet."""
    chosen = generated if generated is not None else DEFAULT_GENERATED
    for folder in (chosen, _cached(design)):
        if folder is not None and _generated_digest(folder) == design.digest:
            return folder
    return None


def generated_for(design: Design, generated: Path | None = None) -> Path:
    """The generated folder of exactly this design: `generated` (default generated/) if it
    matches, else one generated once under <cache>/designs/<digest>-<generator>/."""
    chosen = generated if generated is not None else DEFAULT_GENERATED
    if chosen is not None and _generated_digest(chosen) == design.digest:
        return chosen
    target = _cached(design)
    if _generated_digest(target) != design.digest:
        from ..emit.codegen import generate  # the generator only when nothing matches

        generate(design, target, force=True)  # the cache folder is the package's own
    return target


def controller_for(design: Design, generated: Path | None = None) -> GeneratedController:
    """The generated controller of exactly this design (the folder of generated_for)."""
    return load_generated(generated_for(design, generated))


@cache
def generator_fingerprint() -> str:
    """A hash of the package's code and templates: a cached generation or build is reused
    only by the generator that wrote it."""
    digest = hashlib.sha256()
    for path in sorted([*PACKAGE.rglob("*.py"), *PACKAGE.rglob("templates/*")]):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:12]
