"""The generated step on a lossy link: coasting through missing measurements, the safe
command after max_coast of them, the innovation gate and its release (both precisions)."""

from __future__ import annotations

import numpy as np
import pytest

from hovercraft_codegen.layout import ESTIMATE, OBSERVER
from hovercraft_codegen.runtime.wrapper import load_generated

MISSED = OBSERVER.offset("missed")
REF = dict(pd=[0.5, -0.2], pd1=[0.1, 1.2], pd2=[-1.1, 0.0], pd3=[0.0, -1.2])
NAN = float("nan")


@pytest.fixture(scope="module", params=["double", "single"])
def ctrl(request):
    return load_generated(precision=request.param)


def flying_state(ctrl) -> np.ndarray:
    state = ctrl.init([0.4, -0.3], 0.7, 0.2)
    state[2:ESTIMATE.size] = [0.1, -0.2, 0.05, 0.02, 0.6, 0.3, -0.1]
    return state


def predicted(state: np.ndarray) -> dict[str, object]:
    """The measurement equal to the estimate's prediction: zero innovation."""
    return dict(p=[float(state[0]), float(state[1])], psi=float(state[ESTIMATE.offset("psi_hat")]),
                omega=float(state[ESTIMATE.offset("omega_hat")]))


def test_the_design_coasts_and_gates(design):
    assert design.loop.max_coast == 22 and design.loop.innovation_gate == 0.15


def test_coasting_is_the_step_with_zero_innovation(ctrl):
    """Independent of the coasting kernel: the corrected step fed the predicted measurement
    has a zero correction L (y - H x̂), so it is the uncorrected prediction."""
    coasted, corrected = flying_state(ctrl), flying_state(ctrl)
    T, tau, status = ctrl.step(coasted, [NAN, NAN], NAN, NAN, **REF)
    T0, tau0, status0 = ctrl.step(corrected, **predicted(corrected), **REF)
    assert status == ctrl.COASTING | (status0 & 3) and not status0 & ~3
    tolerance = 1e-12 if ctrl.precision == "double" else 2e-6
    assert np.allclose([T, tau], [T0, tau0], rtol=tolerance, atol=tolerance)
    assert np.allclose(coasted[:ESTIMATE.size], corrected[:ESTIMATE.size], rtol=tolerance,
                       atol=tolerance)
    assert coasted[MISSED] == 1 and corrected[MISSED] == 0


def test_coasting_moves_the_position_by_the_velocity(ctrl):
    """The model alone: p̂⁺ = p̂ + v̂ h + O(h²) (on the reference, at its velocity, the
    command is small and f̂_v is zero)."""
    state = ctrl.init([0.0, 0.0], 0.0, 0.0)
    state[ESTIMATE.slice("v_hat")] = [0.3, -0.6]
    before = state[:2].copy()
    ctrl.step(state, [NAN, NAN], NAN, NAN, pd=[0.0, 0.0], pd1=[0.3, -0.6], pd2=[0.0, 0.0],
              pd3=[0.0, 0.0])
    h = 1 / ctrl.rate_hz
    assert np.allclose(state[:2] - before, np.array([0.3, -0.6]) * h, atol=2e-3 * h)


def test_max_coast_ticks_coast_then_safe_until_a_measurement(ctrl, design):
    state = flying_state(ctrl)
    for k in range(design.loop.max_coast):
        _, _, status = ctrl.step(state, [NAN, NAN], NAN, NAN, **REF)
        assert status & ctrl.COASTING and state[MISSED] == k + 1
    frozen = state.copy()
    T, tau, status = ctrl.step(state, [NAN, NAN], NAN, NAN, **REF)
    assert status == ctrl.SAFE and (T, tau) == (0.0, 0.0)
    assert state.tobytes() == frozen.tobytes()
    _, _, status = ctrl.step(state, [3.0, 3.0], 0.7, 0.2, **REF)  # far away: still taken
    assert not status & (ctrl.COASTING | ctrl.GATED | ctrl.SAFE) and state[MISSED] == 0


@pytest.mark.parametrize("factor, gated", [(0.999, False), (1.001, True)])
def test_the_gate_just_inside_and_just_outside(ctrl, design, factor, gated):
    state = flying_state(ctrl)
    y = predicted(state)
    offset = design.loop.innovation_gate * factor / np.sqrt(2)
    y["p"] = [y["p"][0] + offset, y["p"][1] - offset]
    _, _, status = ctrl.step(state, **y, **REF)
    assert bool(status & ctrl.GATED) == gated and bool(status & ctrl.COASTING) == gated
    assert state[MISSED] == (1 if gated else 0)


def test_a_real_jump_is_accepted_after_max_coast_ticks(ctrl, design):
    """The gate cannot lock the vehicle out: a position that moved by 1 m for good is
    refused for max_coast ticks, then taken (never the safe command)."""
    state = flying_state(ctrl)
    jumped = dict(p=[float(state[0]) + 1.0, float(state[1])], psi=0.7, omega=0.2)
    statuses = [ctrl.step(state, **jumped, **REF)[2] for _ in range(design.loop.max_coast + 1)]
    assert all(s & ctrl.GATED and s & ctrl.COASTING for s in statuses[:-1])
    assert not statuses[-1] & (ctrl.GATED | ctrl.COASTING | ctrl.SAFE) and state[MISSED] == 0


def test_a_batch_row_without_a_measurement_coasts_alone(ctrl):
    state = np.tile(flying_state(ctrl), (3, 1))
    psi = np.array([0.7, NAN, 0.7])
    _, _, status = ctrl.step(state, np.tile([0.4, -0.3], (3, 1)), psi, np.full(3, 0.2),
                             *(np.tile(v, (3, 1)) for v in REF.values()))
    assert [bool(s & ctrl.COASTING) for s in status] == [False, True, False]
    assert list(state[:, MISSED]) == [0, 1, 0]


def _with_radio(design, **keys):
    from hovercraft_codegen.design import design_data, parse_design

    data = design_data(design)
    data["scenario"]["radio"] |= keys
    return parse_design(data, "radio.toml")


def test_a_gate_needs_coasting(design):
    from hovercraft_codegen.design import DesignError

    assert design.replace(loop={"max_coast": 1}).loop.innovation_gate == 0.15
    with pytest.raises(DesignError, match=r"innovation_gate = 0.15 needs max_coast of at least 1"):
        design.replace(loop={"max_coast": 0})


@pytest.mark.parametrize("keys, allowed", [
    ({"loss": 0.75, "loss_burst": 3.0}, True),     # at most 3 / (1 + 3)
    ({"loss": 0.751, "loss_burst": 3.0}, False),
    ({"jitter": 0.0222}, True),                     # below 1/45 s
    ({"jitter": 1 / 45}, False),
])
def test_loss_and_jitter_just_inside_and_just_outside(design, keys, allowed):
    from hovercraft_codegen.design import DesignError

    if allowed:
        assert _with_radio(design, **keys).scenario("radio").loss >= 0
    else:
        with pytest.raises(DesignError, match=r"\[scenario.radio\] (loss|jitter) = "):
            _with_radio(design, **keys)


def test_the_gilbert_elliott_chain_loses_what_it_is_asked_in_bursts_of_its_length(design):
    """Independent of the draws: the lost share and the mean run length of 2·10⁵ ticks
    (about 6700 bursts: a standard error of 0.0016 on the share, 1 % on the length)."""
    from hovercraft_codegen.simulation.faults import LinkFaults

    scenario = _with_radio(design, outliers=0.0).scenario("radio")
    noise = np.zeros((200_000, 1, 4))
    LinkFaults(scenario, 1, 5).apply(noise)
    lost = np.isnan(noise[:, 0, 0])
    starts = np.count_nonzero(lost[1:] & ~lost[:-1]) + lost[0]
    assert lost.mean() == pytest.approx(0.1, abs=0.006)
    assert lost.sum() / starts == pytest.approx(3.0, rel=0.04)


def _chain_by_ticks(start, stays, enters):
    """The chain's definition, one tick at a time: the oracle of `chain_states`."""
    state, states = start.copy(), np.empty(stays.shape, bool)
    for j in range(stays.shape[0]):
        state = np.where(state, stays[j], enters[j])
        states[j] = state
    return states


def test_the_chain_without_a_loop_is_the_chain_tick_by_tick():
    """Every case of a tick (set, flip, hold) from both states, on a literal and on random
    draws of several runs, chunk sizes 0 and 1 included."""
    from hovercraft_codegen.simulation.faults import chain_states

    stays = np.array([[1], [0], [0], [1], [1], [0], [0]], bool)
    enters = np.array([[0], [1], [0], [1], [0], [1], [1]], bool)
    got = chain_states(np.array([True]), stays, enters)[:, 0]
    assert got.tolist() == [True, False, False, True, True, False, True]
    rng = np.random.default_rng(7)
    for ticks in (0, 1, 2, 40):
        draws, start = rng.random((ticks, 3)), rng.random(3) < 0.5
        expected = _chain_by_ticks(start, draws >= 0.4, draws < 0.6)
        assert (chain_states(start, draws >= 0.4, draws < 0.6) == expected).all()
