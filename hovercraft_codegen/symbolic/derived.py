"""Derivations computed once per version of the code and kept in the user's cache folder.

The derivation depends on no design (every gain, m and J is a symbol), only on this
package's code and SymPy, so ``@derived`` entry points are persisted under
``cache_root()/derivations/<key>/``, the key hashing the package's source files, the SymPy
and Python versions. Each entry is a pickle of (format, key, entry name, value), written
to a temporary file and moved into place with ``os.replace``, so a reader (another
process, a Dask worker) sees a whole entry or none. An entry that cannot be read, is
truncated, or names another key or entry is derived again and rewritten; a cache folder
that cannot be written costs the time of the derivation, never an error.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import io
import os
import pickle
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import sympy as sp

from ..paths import PACKAGE, cache_root

__all__ = ["derived", "code_key", "derivation_folder"]

FORMAT = 1  # the layout of an entry; bump to orphan every older entry
_MISSING = object()
F = TypeVar("F", bound=Callable[..., Any])


@functools.cache
def code_key() -> str:
    """Hash of the package's source files, the SymPy and Python versions, and FORMAT."""
    digest = hashlib.sha256(f"{FORMAT} {sp.__version__} {sys.version_info[:2]}".encode())
    for path in sorted(PACKAGE.rglob("*.py")):
        digest.update(path.relative_to(PACKAGE).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:24]


def derivation_folder() -> Path:
    """Where this version's derivations live (read at each call: the cache root may move)."""
    return cache_root() / "derivations" / code_key()


def _assoc(cls: type, args: tuple) -> sp.Basic:
    return cls._from_args(args)


def _power(base: sp.Expr, exponent: sp.Expr) -> sp.Expr:
    return sp.Pow(base, exponent, evaluate=False)


class _Pickler(pickle.Pickler):
    """Sums, products and powers rebuilt from their arguments as stored, without SymPy's
    evaluation: the same tree (argument order included), and about 10× faster to load."""

    def reducer_override(self, obj: Any) -> Any:
        if type(obj) in (sp.Add, sp.Mul):
            return _assoc, (type(obj), obj.args)
        if type(obj) is sp.Pow:
            return _power, obj.args
        return NotImplemented


def _dumps(value: Any) -> bytes:
    buffer = io.BytesIO()
    _Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(value)
    return buffer.getvalue()


def _entry_path(entry: str) -> Path:
    return derivation_folder() / (hashlib.sha256(entry.encode()).hexdigest()[:32] + ".pickle")


def _load(entry: str) -> Any:
    """The stored value of `entry`, or _MISSING when absent, unreadable or not this entry's."""
    try:
        stored = pickle.loads(_entry_path(entry).read_bytes())
    except Exception:  # absent, truncated, garbage, classes that moved: derive again
        return _MISSING
    if (not isinstance(stored, tuple) or len(stored) != 4
            or stored[:3] != (FORMAT, code_key(), entry)):
        return _MISSING
    return stored[3]


def _store(entry: str, value: Any) -> None:
    """Write `entry` atomically; skip (with a warning) what does not pickle back to itself
    or a folder that cannot be written."""
    data = _dumps((FORMAT, code_key(), entry, value))
    if pickle.loads(data)[3] != value:
        warnings.warn(f"derivation {entry} does not survive pickling; not cached", stacklevel=3)
        return
    path = _entry_path(entry)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".", suffix=".tmp")
        try:
            with os.fdopen(handle, "wb") as out:
                out.write(data)
            os.replace(temporary, path)
        except BaseException:
            os.unlink(temporary)
            raise
    except OSError as error:
        warnings.warn(f"derivation cache not written ({error}); deriving again next time",
                      stacklevel=3)


def derived(function: F | None = None, *, versions_of: tuple[str, ...] = ()) -> F:
    """Like ``functools.cache``, and persisted across processes in `derivation_folder()`.

    Arguments must be hashable and have a faithful ``repr`` (strings, numbers, tuples of
    them); the entry's name is the function's qualified name with the arguments' reprs.
    `versions_of` names modules whose numerics the result depends on (e.g. numpy): their
    versions join the entry's name.
    """
    if function is None:
        return functools.partial(derived, versions_of=versions_of)  # type: ignore[return-value]
    name = f"{function.__module__}.{function.__qualname__}"
    memo: dict[tuple, Any] = {}

    @functools.wraps(function)
    def wrapper(*args: Any) -> Any:
        if args in memo:
            return memo[args]
        versions = "".join(f" {m}={importlib.import_module(m).__version__}" for m in versions_of)
        entry = f"{name}({', '.join(map(repr, args))}){versions}"
        value = _load(entry)
        if value is _MISSING:
            value = function(*args)
            _store(entry, value)
        memo[args] = value
        return value

    wrapper.cache_clear = memo.clear  # type: ignore[attr-defined]
    return wrapper  # type: ignore[return-value]
