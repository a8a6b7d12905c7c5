"""replay: a logged flight through the generated controller; simulate --csv writes such a
log; a log that cannot be replayed is refused with the row that is wrong."""

from __future__ import annotations

import csv
import re

import numpy as np
import pytest

from hovercraft_codegen.cli import main
from hovercraft_codegen.reports.simulation import series_csv
from hovercraft_codegen.simulation.controller import controller_for
from hovercraft_codegen.simulation.replay import read_log, replay
from hovercraft_codegen.simulation.sim import simulate

PERIOD = 1 / 45.0


@pytest.mark.parametrize("scenario", ["experiment", "radio"])
def test_replaying_simulate_s_series_gives_its_commands(design, tmp_path, scenario):
    flown = simulate(design, scenario=scenario, duration=30.0)
    path = tmp_path / "flight.csv"
    path.write_text(series_csv(flown))
    result = replay(read_log(path, design.loop.rate_hz), controller_for(design))
    assert np.abs(result.command - flown.command).max() <= 1e-12
    assert np.array_equal(result.status, flown.status.astype(int))
    assert np.array_equal(result.time, flown.time[:-1])
    if scenario == "radio":  # the log's lost ticks are empty cells, coasted through
        assert np.isnan(result.log.measurement).any(axis=1).sum() > 50
        assert np.any(result.status & controller_for(design).COASTING)


def write_log(path, rows: list[str], header: str = "t,p_x,p_y,psi,omega") -> str:
    path.write_text("\n".join([header, *rows]) + "\n")
    return str(path)


def good_rows(n: int = 5) -> list[str]:
    return [f"{k * PERIOD!r},1.1,-0.2,0.0,0.0" for k in range(n)]


def test_a_log_of_the_loop_s_rate_replays_with_missing_cells(tmp_path, capsys):
    rows = good_rows()
    rows[2] = f"{2 * PERIOD!r},,,,"           # lost: empty
    rows[3] = f"{3 * PERIOD!r},nan,nan,nan,nan"  # lost: NaN
    log = write_log(tmp_path / "log.csv", rows)
    out = tmp_path / "out"
    assert main(["replay", log, "--out", str(out)]) == 0
    commands = list(csv.DictReader((out / "commands.csv").open()))
    assert [int(r["status"]) & 8 for r in commands] == [0, 8, 8, 0]  # COASTING on rows 3, 4
    assert {p.name for p in out.iterdir() if not p.name.startswith(".")} == {
        "commands.csv", "report.md", "replay.png"}


@pytest.mark.parametrize("rows, header, message", [
    (good_rows(), "t,p_x,p_y,psi", r"row 1: missing column\(s\) omega"),
    ([*good_rows(3), f"{3 * PERIOD!r},1.1,abc,0.0,0.0"], None, "row 5: p_y = 'abc' is not a number"),
    ([*good_rows(3), f"{1 * PERIOD!r},1.1,-0.2,0.0,0.0"], None, "row 5: t = .* is not after the row before"),
    ([f"{k * 0.02!r},1.1,-0.2,0.0,0.0" for k in range(4)], None, r"row 3: t = 0.02 is 0.02 s after the row before \(50 Hz\); the loop runs at 45 Hz"),
    ([",1.1,-0.2,0.0,0.0", *good_rows(3)[1:]], None, "row 2: t = '' is not a number"),
    (["0.0,,,,", *good_rows(3)[1:]], None, "row 2: the first row starts the observer"),
    ([*good_rows(2), f"{2 * PERIOD!r},1.1"], None, "row 4: 2 cell"),
])
def test_an_unusable_log_exits_2_naming_the_row_and_writes_nothing(tmp_path, capsys, rows,
                                                                   header, message):
    log = write_log(tmp_path / "log.csv", rows, header or "t,p_x,p_y,psi,omega")
    out = tmp_path / "out"
    assert main(["replay", log, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and re.search(message, err), err
    assert not out.exists()


def test_a_rate_just_inside_the_tolerance_is_taken(tmp_path, design):
    """Rows 4.9 % of a period late are the loop's; 5.1 % late are not."""
    for late, taken in ((0.049, True), (0.051, False)):
        rows = [f"{(k * PERIOD + (late * PERIOD if k == 3 else 0.0))!r},1.1,-0.2,0.0,0.0"
                for k in range(4)]
        path = write_log(tmp_path / f"log{late}.csv", rows)
        if taken:
            assert len(read_log(path, 45.0).time) == 4
        else:
            with pytest.raises(ValueError, match="row 5"):
                read_log(path, 45.0)


def test_simulate_csv_of_a_monte_carlo_is_refused(tmp_path, capsys):
    assert main(["simulate", "--runs", "2", "--csv", "--out", str(tmp_path / "o")]) == 2
    assert "--csv writes the time series of one flight" in capsys.readouterr().err
