"""A logged flight through the generated controller, and the log format `simulate --csv`
writes.

A log is a CSV file with a header naming at least the columns `t, p_x, p_y, psi, omega`
(s, m, rad, rad/s; other columns are ignored): one row per tick of the loop, its times
1/rate apart (within LOG_TOLERANCE of a period). The first row starts the observer
(hovercraft_init: it must hold a measurement); every later row is one tick of
hovercraft_step at its time t, with the design's reference at t. An empty cell or NaN is a
missing measurement: the step coasts through it, then gives the safe command.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design import DesignError
from ..layout import MEASUREMENT, OBSERVER, REFERENCE
from ..runtime.wrapper import GeneratedController

__all__ = ["FlightLog", "ReplayResult", "LOG_COLUMNS", "LOG_TOLERANCE", "read_log", "replay",
           "LogError", "log_text"]

LOG_COLUMNS = ("t", *MEASUREMENT.element_names())  # t, p_x, p_y, psi, omega
LOG_TOLERANCE = 0.05  # of a period: a log of another rate (50 Hz against 45 Hz: 10 %) is refused


class LogError(DesignError):
    """A flight log that cannot be replayed (exit 2), naming the row."""


@dataclass(frozen=True)
class FlightLog:
    """time (K+1,) s and the measurements (K+1, 4), NaN where missing."""

    source: str
    time: np.ndarray
    measurement: np.ndarray


@dataclass(frozen=True)
class ReplayResult:
    """The controller's answer to each tick of a log (rows 2, 3, ... of it)."""

    log: FlightLog
    time: np.ndarray      # (K,)
    command: np.ndarray   # (K, 2) applied
    status: np.ndarray    # (K,) int
    estimate: np.ndarray  # (K+1, 10) the observer from init on


def _number(text: str, where: str, column: str, missing_allowed: bool) -> float:
    """A cell: a finite number, or (for a measurement) empty or NaN for missing."""
    text = text.strip()
    if text == "" and missing_allowed:
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise LogError(f"{where}: {column} = {text[:40]!r} is not a number") from None
    if math.isnan(value) and missing_allowed:
        return value
    if not math.isfinite(value):
        raise LogError(f"{where}: {column} = {text!r} must be finite"
                       + ("" if missing_allowed else " (a time)"))
    return value


def _rows(path: Path) -> tuple[list[str], list[list[str]]]:
    try:
        with path.open(newline="", encoding="utf-8") as file:
            rows = list(csv.reader(file))
    except FileNotFoundError:
        raise LogError(f"{path}: no such log file") from None
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise LogError(f"{path}: cannot be read ({error})") from None
    if not rows:
        raise LogError(f"{path}: empty; expected a header with {', '.join(LOG_COLUMNS)}")
    return [name.strip() for name in rows[0]], rows[1:]


def read_log(path: str | Path, rate_hz: float) -> FlightLog:
    """The log at `path`, its times checked against the loop's rate; LogError naming the
    first bad row (line numbers of the file: the header is row 1)."""
    path = Path(path)
    header, rows = _rows(path)
    missing = [c for c in LOG_COLUMNS if c not in header]
    if missing:
        raise LogError(f"{path}: row 1: missing column(s) {', '.join(missing)}; expected "
                       f"{', '.join(LOG_COLUMNS)}")
    index = [header.index(c) for c in LOG_COLUMNS]
    if len(rows) < 2:
        raise LogError(f"{path}: {len(rows)} row(s) of data; expected a first measurement and "
                       "at least one tick")
    values = np.array([_row(path, n, row, index, len(header)) for n, row in enumerate(rows, 2)])
    _check_times(path, values[:, 0], 1.0 / rate_hz)
    if np.isnan(values[0, 1:]).any():
        raise LogError(f"{path}: row 2: the first row starts the observer; it must hold a "
                       "measurement")
    return FlightLog(str(path), values[:, 0], values[:, 1:])


def _row(path: Path, number: int, row: list[str], index: list[int], width: int) -> list[float]:
    where = f"{path}: row {number}"
    if len(row) != width:
        raise LogError(f"{where}: {len(row)} cell(s), the header has {width}")
    return [_number(row[i], where, c, c != "t") for i, c in zip(index, LOG_COLUMNS)]


def _check_times(path: Path, t: np.ndarray, period: float) -> None:
    """Each row one period after the one before, within LOG_TOLERANCE of a period."""
    steps = np.diff(t)
    bad = np.flatnonzero(np.abs(steps - period) > LOG_TOLERANCE * period)
    if bad.size:
        k = int(bad[0])
        why = "not after the row before" if steps[k] <= 0 else (
            f"{steps[k]:.6g} s after the row before ({1 / steps[k]:.4g} Hz)")
        raise LogError(f"{path}: row {k + 3}: t = {float(t[k + 1])!r} is {why}; the loop runs at "
                       f"{1 / period:g} Hz (a row every {period:.6g} s ± {100 * LOG_TOLERANCE:g} %)")


def replay(log: FlightLog, ctrl: GeneratedController) -> ReplayResult:
    """Every tick of `log` through the generated controller: init on the first row, then
    one step per row with the design's reference at the row's t."""
    ticks = len(log.time) - 1
    state = np.empty((ticks + 1, OBSERVER.size))
    state[0] = ctrl.init(*MEASUREMENT.split(log.measurement[0]))
    reference = np.ascontiguousarray(np.concatenate(ctrl.reference(log.time[1:]), axis=1)
                                     [:, :REFERENCE.size])
    y = np.ascontiguousarray(log.measurement[1:])
    command, status = np.empty((ticks, 2)), np.empty(ticks)
    for k in range(ticks):
        state[k + 1] = state[k]
        ctrl.step_rows(state[k + 1:k + 2], y[k:k + 1], reference[k:k + 1], command[k:k + 1],
                       status[k:k + 1])
    return ReplayResult(log, log.time[1:], command, status.astype(int), state)


def _cell(value: float, whole: bool = False) -> str:
    """A real as the log holds it: exact (repr round-trips), a whole number as one, empty
    when missing."""
    if math.isnan(value):
        return ""
    return str(int(value)) if whole else repr(float(value))


def log_text(time: np.ndarray, measurement: np.ndarray, extra: dict[str, np.ndarray],
             whole: tuple[str, ...] = ()) -> str:
    """CSV of a log: the LOG_COLUMNS (time (R,), measurement (R, 4)), then each `extra`
    column (R,) by name, those named in `whole` as whole numbers."""
    columns = [(c, False) for c in (time, *measurement.T)]
    columns += [(values, name in whole) for name, values in extra.items()]
    lines = [",".join([*LOG_COLUMNS, *extra])]
    lines += [",".join(_cell(c[i], w) for c, w in columns) for i in range(len(time))]
    return "\n".join(lines) + "\n"
