"""Figure plumbing shared by the reports: a headless pyplot, PNG writing at the figures'
resolution, and drawing beside this process in a forked child when two cores are free."""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable
from itertools import zip_longest
from pathlib import Path
from typing import BinaryIO

__all__ = ["pyplot", "DPI", "write_png", "save", "render", "beside"]


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


DPI = 110  # the figures are made at the PNG's resolution: tight_layout's text measurements
# are then the ones savefig draws with (one renderer, its text-metric cache shared)


def write_png(fig, target: Path | BinaryIO) -> None:
    """`fig`, laid out, as PNG into `target` (a path or a binary file)."""
    fig.tight_layout()
    # tight_layout leaves a placeholder engine, for which savefig draws the whole figure once
    # more (render-disabled) before drawing it: the layout is final, so no engine at all
    fig.set_layout_engine(None)
    # zlib level 1: the same pixels, encoded in a quarter of the time of the default 6
    fig.savefig(target, format="png", dpi=DPI, pil_kwargs={"compress_level": 1})


def save(fig, path: Path) -> str:
    write_png(fig, path)
    pyplot().close(fig)
    return path.name



def render(figures: list[Callable[[], str]]) -> list[str]:
    """Draw the figures (each returns its file name), every other one in a forked child
    when this process may use two cores: rendering is most of a flight's wall time."""
    if len(figures) < 2:
        return [figure() for figure in figures]
    pyplot()  # imported once, before the fork, not in both processes
    theirs = beside(lambda: "\n".join(figure() for figure in figures[::2]).encode())
    try:
        own = [figure() for figure in figures[1::2]]
    finally:
        names = theirs().decode().split("\n")
    return [name for pair in zip_longest(names, own) for name in pair if name is not None]


def _two_cores() -> bool:
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    return hasattr(os, "fork") and cores >= 2


def beside(work: Callable[[], bytes]) -> Callable[[], bytes]:
    """Start work() (drawing: it returns bytes) in a forked child when this process may use
    two cores, else run it now; the returned function waits for it and gives its bytes.
    The child only draws (no OpenMP, no threads of its own) and exits without cleanup."""
    if not _two_cores():
        data = work()
        return lambda: data
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: the bytes back through the pipe, no cleanup
        code = 1
        try:
            os.close(read)
            with os.fdopen(write, "wb") as pipe:
                pipe.write(work())
            code = 0
        except BaseException:
            traceback.print_exc()
        finally:
            os._exit(code)
    os.close(write)

    def result() -> bytes:
        with os.fdopen(read, "rb") as pipe:
            data = pipe.read()
        _, status = os.waitpid(pid, 0)
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError("drawing failed in the child process (its traceback is on "
                               "stderr)")
        return data

    return result


