"""Build stage: compile generated C with explicit paths and flags, cached by content.

The flags are `BuildConfig`'s (hovercraft_codegen.toolchain), the one copy:
`python -m hovercraft_codegen.runtime.build --flags strict|extension|cortex_m4|embedded|benchmark|fmu`
prints one set for the Makefile and other scripts.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.machinery
import importlib.util
import os
import subprocess
import sysconfig
import tempfile
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

import numpy as np

from ..errors import BuildError
from ..layout import Variant
from ..paths import cache_root
from ..toolchain import FLAG_SETS, BuildConfig

__all__ = ["BuildConfig", "BuildError", "compile_shared", "build_extension",
           "build_extension_from", "load_extension", "python_includes", "STRICT_FLAGS", "EXTENSION_FLAGS",
           "c_sources", "main"]

BUILD = BuildConfig()
STRICT_FLAGS = BUILD.strict
EXTENSION_FLAGS = BUILD.extension + BUILD.python_api


def c_sources(generated: Path, variant: Variant) -> list[Path]:
    """The controller's C sources of one variant (without the Python binding): one file,
    kernels and API together."""
    return [generated / f"{variant.prefix}.c"]


def _run(command: Sequence[str]) -> None:
    """Run a compiler; BuildError whose first line is the first diagnostic, then the
    command and everything it said."""
    try:
        result = subprocess.run(list(command), capture_output=True, text=True, check=False)
    except OSError as error:  # no such compiler
        raise BuildError(f"cannot run {command[0]}: {error.strerror or error}") from None
    if result.returncode != 0:
        said = result.stderr.strip()
        first = next((line for line in said.splitlines() if "error" in line), said[:200])
        raise BuildError(f"{command[0]} failed (exit {result.returncode}): {first}\n"
                         f"{' '.join(command)}\n{said}")


def compile_shared(sources: Sequence[Path], output: Path, *, flags: Sequence[str] = (),
                   include: Sequence[Path] = (), compiler: str = "gcc") -> Path:
    """Compile `sources` into `output` unless an identical build is already there."""
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=output.parent, suffix=output.suffix, delete=False) as tmp:
        partial = Path(tmp.name)
    try:
        _run([compiler, *flags, *(f"-I{d}" for d in include), *map(str, sources),
              "-o", str(partial), "-lm"])
        os.replace(partial, output)  # atomic: concurrent builders never see half a file
    finally:
        partial.unlink(missing_ok=True)
    return output


def _content_key(paths: Sequence[Path], flags: Sequence[str]) -> str:
    digest = hashlib.sha256(" ".join(flags).encode())
    for path in paths:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def build_extension(generated: Path, variant: Variant, build_root: Path | None = None) -> Path:
    """The CPython extension of one variant, compiled once per content."""
    sources = [*c_sources(generated, variant), generated / f"{variant.prefix}_python.c"]
    missing = [str(p) for p in sources if not p.exists()]
    if missing:
        raise BuildError(f"generated sources missing: {', '.join(missing)}; run `make generate`")
    root = build_root or cache_root() / "extensions"
    return _cached_extension(sources, variant.module, root, include=[generated])


def _cached_extension(sources: Sequence[Path], module: str, root: Path,
                      include: Sequence[Path]) -> Path:
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    key = _content_key(sources, [*EXTENSION_FLAGS, suffix, np.__version__])
    output = root / key / (module + suffix)
    if output.exists():
        return output
    return compile_shared(sources, output, flags=EXTENSION_FLAGS,
                          include=[*include, *python_includes()])


def python_includes() -> tuple[Path, ...]:
    """Python's and numpy's header folders, which the extensions are built with."""
    return (Path(sysconfig.get_paths()["include"]), Path(np.get_include()))


def build_extension_from(files: dict[str, str], module: str, root: Path) -> Path:
    """An extension from in-memory sources, written under root/<content hash>/ and built once."""
    digest = hashlib.sha256("".join(f"{n}\0{t}\0" for n, t in sorted(files.items())).encode())
    directory = root / "src" / digest.hexdigest()[:16]
    directory.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        path = directory / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
    sources = [directory / name for name in sorted(files) if name.endswith(".c")]
    return _cached_extension(sources, module, root, include=[directory])


def load_extension(library: Path, name: str) -> ModuleType:
    """Import a compiled extension module from its file."""
    loader = importlib.machinery.ExtensionFileLoader(name, str(library))
    spec = importlib.util.spec_from_file_location(name, str(library), loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def main(argv: Sequence[str] | None = None) -> int:
    """Print one set of BuildConfig's flags, space-separated (for the Makefile)."""
    parser = argparse.ArgumentParser(prog="python -m hovercraft_codegen.runtime.build",
                                     description=main.__doc__)
    parser.add_argument("--flags", choices=FLAG_SETS, required=True)
    print(" ".join(BUILD.flags(parser.parse_args(argv).flags)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
