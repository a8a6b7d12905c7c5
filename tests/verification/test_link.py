"""The loss margin of the loop that flies: bursts of missing measurements once per
reference period, coasting then safe, as the generated step flies them."""

from __future__ import annotations

import pytest

from hovercraft_codegen.verification.analysed_loops import LINK
from hovercraft_codegen.verification.link import link_states, loss_margin, tolerates, with_loss_line


def test_a_burst_coasts_for_max_coast_ticks_then_is_safe():
    c, s, m = LINK["coasting"], LINK["safe"], LINK["measured"]
    assert list(link_states(8, 5, 3)) == [c, c, c, s, s, m, m, m]
    assert list(link_states(4, 2, 3)) == [c, c, m, m]
    assert list(link_states(4, 2, 0)) == [s, s, m, m]  # max_coast 0: safe at once


@pytest.fixture(scope="module")
def margin(design):
    return loss_margin(design)


def test_the_margin_is_tolerated_and_one_more_sample_is_not(design, margin):
    assert 22 < margin < 141  # longer than the coasting, shorter than half the period
    assert tolerates(design, margin) and not tolerates(design, margin + 1)


def test_coasting_tolerates_longer_bursts_than_the_safe_command_alone(design, margin):
    safe_only = loss_margin(design.replace(loop={"max_coast": 0, "innovation_gate": 0.0}))
    assert 0 < safe_only < margin


def test_the_report_line_sits_with_the_loop_before_the_limits():
    lines = ["the loop that flies", "  measurement delay margin: 4 samples", "limits: ..."]
    sampled = {"loss_margin_samples": 60, "rate_hz": 45.0, "window_s": 6.283}
    got = with_loss_line(lines, sampled)
    assert got[2].startswith("  measurement loss margin: a burst of 60 missing samples (1333 ms)")
    assert got[-1] == "limits: ..." and with_loss_line(lines, {"loss_margin_samples": None}) == lines


def test_verify_reports_the_loss_margin_beside_the_delay_margin(capsys, margin):
    import json

    from hovercraft_codegen.cli import main

    assert main(["verify", "--json"]) == 1  # Theorem 3 fails; the loop that flies holds
    sampled = json.loads(capsys.readouterr().out)["sampled"]
    assert sampled["loss_margin_samples"] == margin and sampled["delay_margin_samples"] >= 1
    main(["verify"])
    text = capsys.readouterr().out
    assert f"measurement loss margin: a burst of {margin} missing samples" in text
    assert text.index("delay margin") < text.index("loss margin") < text.index("limits:")
