"""Output files and folders, written atomically, and strict JSON.

Every command writes into a temporary sibling of its target and renames it into place at
the end: a run that fails leaves the previous output byte for byte as it was, and a rerun
replaces the whole folder, so no file of an earlier run is left beside the new ones. A
folder is replaced only when every file in it was written by this package (its record
lists them), unless `force` is given.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .errors import OutputError

__all__ = ["RECORD", "output_folder", "output_files", "strict_json", "strict_values",
           "written_files"]

RECORD = ".hovercraft-codegen-files"  # the names a folder's writer wrote, one a line
LISTED = 5  # foreign files named in a refusal


def strict_values(data: Any, path: str = "") -> tuple[Any, list[str]]:
    """`data` with every non-finite float replaced by None, and the dotted paths replaced."""
    if isinstance(data, float) and not math.isfinite(data):
        return None, [path or "."]
    if isinstance(data, dict):
        pairs = [(k, strict_values(v, f"{path}.{k}" if path else str(k))) for k, v in data.items()]
        return {k: v for k, (v, _) in pairs}, [p for _, (_, ps) in pairs for p in ps]
    if isinstance(data, (list, tuple)):
        items = [strict_values(v, f"{path}[{i}]") for i, v in enumerate(data)]
        return [v for v, _ in items], [p for _, ps in items for p in ps]
    if hasattr(data, "item") and callable(data.item):  # a numpy scalar
        return strict_values(data.item(), path)
    return data, []


def strict_json(data: dict, *, flag: str | None = "non_finite", indent: int | None = 2) -> str:
    """JSON that every parser reads (no NaN or Infinity): non-finite numbers become null and,
    with `flag`, their paths are listed under that key (an empty list when there are none)."""
    clean, replaced = strict_values(data)
    if flag is not None:
        clean[flag] = replaced
    return json.dumps(clean, indent=indent, ensure_ascii=False, allow_nan=False) + "\n"


def _files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if not p.is_dir())


def written_files(folder: Path) -> set[str]:
    """The files the record of `folder` says this package wrote (empty without a record)."""
    try:
        return set((folder / RECORD).read_text(encoding="utf-8").split("\n")) - {""}
    except (OSError, UnicodeDecodeError):
        return set()


def _check_replaceable(target: Path, force: bool, ours: Callable[[Path], set[str]]) -> None:
    if target.exists() and not target.is_dir():
        raise OutputError(f"{target}: is a file, not a folder", path=target)
    if force or not target.is_dir():
        return
    foreign = [name for name in _files(target) if name not in ours(target) | {RECORD}]
    if foreign:
        shown = ", ".join(foreign[:LISTED]) + (f" and {len(foreign) - LISTED} more"
                                               if len(foreign) > LISTED else "")
        raise OutputError(f"{target}: holds files that hovercraft-codegen did not write ({shown}); "
                          "refusing to delete them", path=target, forcible=True)


def _mkdir(path: Path, target: Path) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"{target}: cannot create the folder {path} ({error.strerror or error})",
                          path=target) from None


def _staging(target: Path) -> Path:
    """An empty sibling of `target`, with the permissions a plain mkdir would give."""
    _mkdir(target.parent, target)
    try:
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.new-", dir=target.parent))
    except OSError as error:
        raise OutputError(f"{target}: cannot write in {target.parent} ({error.strerror or error})",
                          path=target) from None
    staging.chmod(0o777 & ~_umask())  # mkdtemp's 0700 would make the output private
    return staging


def _swap(staging: Path, target: Path) -> None:
    """Put `staging` where `target` is, in one rename once the old folder is moved aside."""
    retired = target.parent / f".{target.name}.old-{staging.name.rsplit('-', 1)[-1]}"
    try:
        if target.exists():
            target.rename(retired)
        staging.rename(target)
    except OSError as error:
        if retired.exists() and not target.exists():
            retired.rename(target)  # the swap failed half way: put the previous folder back
        raise OutputError(f"{target}: cannot be replaced ({error.strerror or error})",
                          path=target) from None
    shutil.rmtree(retired, ignore_errors=True)


@contextmanager
def output_folder(target: str | Path, *, force: bool = False,
                  ours: Callable[[Path], set[str]] | None = None) -> Iterator[Path]:
    """Yield an empty staging folder; when the block ends without error it replaces `target`
    whole, else it is removed and `target` stays untouched.

    Refused before the block runs (OutputError): a target that is a file, that cannot be
    written, or that holds files its writer did not write, unless `force`. The writer's
    files are those `ours` lists, or without it those of the record (RECORD) written here.
    """
    target = Path(target).absolute()
    _check_replaceable(target, force, ours or written_files)
    staging = _staging(target)
    try:
        yield staging
        if ours is None:
            names = "".join(f"{n}\n" for n in _files(staging))
            (staging / RECORD).write_text(names, encoding="utf-8")
        _swap(staging, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@contextmanager
def output_files(targets: Sequence[str | Path]) -> Iterator[list[Path]]:
    """Yield a temporary sibling for each target file; when the block ends without error
    each replaces its target (one rename each), else they are removed, targets untouched."""
    targets = [Path(t).absolute() for t in targets]
    temporaries: list[Path] = []
    try:
        for target in targets:
            if target.is_dir():
                raise OutputError(f"{target}: is a folder; give a file name", path=target)
            _mkdir(target.parent, target)
            try:
                handle, name = tempfile.mkstemp(prefix=f".{target.name}.new-", dir=target.parent)
            except OSError as error:
                raise OutputError(f"{target}: cannot write in {target.parent} "
                                  f"({error.strerror or error})", path=target) from None
            os.close(handle)
            temporaries.append(Path(name))
        yield list(temporaries)
        for temporary, target in zip(temporaries, targets):
            temporary.chmod(0o666 & ~_umask())
            try:
                os.replace(temporary, target)
            except OSError as error:
                raise OutputError(f"{target}: cannot be replaced ({error.strerror or error})",
                                  path=target) from None
    finally:
        for temporary in temporaries:
            temporary.unlink(missing_ok=True)


def _umask() -> int:
    umask = os.umask(0o022)
    os.umask(umask)
    return umask
