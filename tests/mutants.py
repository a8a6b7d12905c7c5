"""The mutation campaign's pytest plugin: each mutant sees results computed by its own code.

`make mutation` runs mutmut with ``-p tests.mutants``; `make test` never loads this file, and
the package has no hook for it. mutmut 3 runs every mutant from one copy of the source (the
trampolines pick the mutant by MUTANT_UNDER_TEST), so the package's cache keys (`code_key`,
`generator_fingerprint`: hashes of that copy) are the same for every mutant, and the cache of
the clean run would answer for the mutated code. So, in each mutant's worker, before the
package is imported (mutmut's fork server preloads only third-party modules, so the package,
its memos and its module-level cache folders start fresh in each worker):

- $HOVERCRAFT_CODEGEN_CACHE points at a folder of the mutant's own, removed afterwards;
- it is seeded, read-only in spirit, with what the mutated code cannot have changed: a cache
  area (a derivation entry, or the loops, designs, flights, plant, extensions folders) is
  linked from the clean run's cache only when the module that computes it does not import,
  directly or through others (grimp's import graph, lazy imports included), the mutated
  module. Everything else the mutant computes anew, as a fresh process would.
"""

from __future__ import annotations

import os
import pickletools
import shutil
from functools import cache
from pathlib import Path

import pytest

VARIABLE = "HOVERCRAFT_CODEGEN_CACHE"
PACKAGE = "hovercraft_codegen"
# cache folder -> the module whose code (with all it imports) computes what it holds
AREAS = {
    "loops": f"{PACKAGE}.verification.analysed_loops",
    "designs": f"{PACKAGE}.simulation.controller",
    "flights": f"{PACKAGE}.simulation.c_loop",
    "plant": f"{PACKAGE}.simulation.plant",
    "extensions": f"{PACKAGE}.runtime.build",
    "pil": f"{PACKAGE}.pil.firmware",
}
OWN = "mutants"  # the per-mutant folders, under the clean run's cache


def mutated_module(name: str) -> str | None:
    """The module of a mutmut mutant's name (`pkg.mod.x_f__mutmut_3` -> `pkg.mod`), or None
    for the clean, stats and forced-failure runs."""
    if "__mutmut_" not in name:
        return None
    return name.split("__mutmut_")[0].rsplit(".", 1)[0]


@cache
def _graph():
    import grimp

    return grimp.build_graph(PACKAGE)


def reaches(producer: str, mutated: str) -> bool:
    """Whether `producer`'s code can run `mutated`'s: it is that module or imports it."""
    return producer == mutated or mutated in _graph().find_upstream_modules(producer)


def entry_name(path: Path) -> str | None:
    """The entry name of a derivation pickle (FORMAT, key, entry, value), read from its
    opcodes without unpickling (nothing of the package is imported here)."""
    strings = []
    try:
        for opcode, argument, _ in pickletools.genops(path.read_bytes()):
            if "UNICODE" in opcode.name:
                strings.append(argument)
                if len(strings) == 2:
                    return strings[1]
    except Exception:  # unreadable: not seeded, derived again
        return None
    return None


def producer_of(entry: str) -> str:
    """The module of a derivation entry `pkg.mod.function(args)`."""
    parts = entry.split("(", 1)[0].split(".")
    modules = set(_graph().modules)
    for end in range(len(parts), 0, -1):
        if ".".join(parts[:end]) in modules:
            return ".".join(parts[:end])
    return PACKAGE


def seed(clean: Path, own: Path, mutated: str) -> int:
    """Link into `own` what of `clean` the mutated module cannot have changed; the count."""
    linked = 0
    for area, producer in AREAS.items():
        if (clean / area).is_dir() and not reaches(producer, mutated):
            (own / area).symlink_to(clean / area, target_is_directory=True)
            linked += 1
    for entry in sorted((clean / "derivations").glob("*/*.pickle")):
        name = entry_name(entry)
        if name is not None and not reaches(producer_of(name), mutated):
            target = own / "derivations" / entry.parent.name / entry.name
            target.parent.mkdir(parents=True, exist_ok=True)
            os.link(entry, target)
            linked += 1
    return linked


@pytest.hookimpl(tryfirst=True)
def pytest_load_initial_conftests(early_config: pytest.Config) -> None:
    mutated = mutated_module(os.environ.get("MUTANT_UNDER_TEST", ""))
    if mutated is None or not os.environ.get(VARIABLE):
        return
    clean = Path(os.environ[VARIABLE]).resolve()
    own = clean / OWN / os.environ["MUTANT_UNDER_TEST"]
    shutil.rmtree(own, ignore_errors=True)
    own.mkdir(parents=True)
    seed(clean, own, mutated)
    os.environ[VARIABLE] = str(own)
    early_config.add_cleanup(lambda: shutil.rmtree(own, ignore_errors=True))
