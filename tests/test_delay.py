"""The communication link, the sent-command history and the pairing of Pt with Pc."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from predforce.control.delay import CommandHistory, Link, PointSpeed, SentCommand
from predforce.errors import ConfigError
from predforce.runlog import ASSIST_COLUMNS
from predforce.scenario import load_scenario
from predforce.simulation import simulate

DT = 0.001


def test_link_delivers_after_the_delay_and_holds() -> None:
    link = Link(0.005, initial="none")
    received = []
    for k in range(20):
        link.send(k * DT, k)
        received.append(link.receive(k * DT))
    assert received[:5] == ["none"] * 5
    assert received[5:] == list(range(15))


def test_zero_delay_is_transparent() -> None:
    link = Link(0.0, initial=None)
    for k in range(5):
        link.send(k * DT, k)
        assert link.receive(k * DT) == k


@settings(max_examples=50, deadline=None)
@given(jitter=st.floats(0.0, 0.05), loss=st.floats(0.0, 0.5), seed=st.integers(0, 1000))
def test_jitter_and_loss_never_go_back_in_time(jitter: float, loss: float, seed: int) -> None:
    link = Link(0.01, initial=-1, jitter_s=jitter, loss=loss, rng=np.random.default_rng(seed))
    last = -1
    for k in range(400):
        link.send(k * DT, k)
        item = link.receive(k * DT)
        assert item >= last
        assert item <= k - 10 or item == -1
        last = item
    assert link.sent == 400
    assert 0 <= link.lost <= 400


def test_link_rejects_bad_options() -> None:
    with pytest.raises(ConfigError, match="packet_loss"):
        Link(0.0, None, loss=1.5)
    with pytest.raises(ConfigError, match="delay_jitter_s"):
        Link(0.0, None, jitter_s=float("nan"))


def test_history_looks_up_by_stamp_and_forgets_old() -> None:
    history = CommandHistory(horizon_s=0.01)
    for k in range(100):
        history.append(SentCommand(k * DT, np.full(3, float(k)), np.eye(3)))
    assert history.at(95 * DT).p_cmd[0] == 95
    assert history.at(95.5 * DT).p_cmd[0] == 95
    assert len(history) <= 13
    assert history.latest.p_cmd[0] == 99
    with pytest.raises(ConfigError, match="stamp"):
        history.append(SentCommand(0.0, np.zeros(3), np.eye(3)))


def test_point_speed() -> None:
    speed = PointSpeed(0.01)
    for k in range(50):
        v = speed.update(k * DT, np.array([0.02 * k * DT, 0.0, 0.0]))
    np.testing.assert_allclose(v, [0.02, 0.0, 0.0], rtol=1e-9)


@pytest.mark.parametrize("mode", ["auto", "manual"])
def test_delayed_run_pairs_pt_with_the_pc_in_force(mode: str) -> None:
    """dm = Pc(stamp) - Pt(t_m): the Pc in force at t_m is the logged Pc one cycle earlier."""
    delay_s = 0.1
    scenario = load_scenario("hinge-panel").with_overrides(
        mode=mode, delay_s=delay_s, duration_s=2.0
    )
    log = simulate(scenario).log
    col = log.column
    t, t_meas = col("t"), col("t_meas")
    late = t > 2 * delay_s + 0.1
    np.testing.assert_allclose((t - t_meas)[late], delay_s, atol=1e-9)
    pt = np.column_stack([col(f"pt_{a}") for a in "xyz"])
    pc = np.column_stack([col(f"pc_{a}") for a in "xyz"])
    dm = np.column_stack([col(f"dm_{a}") for a in "xyz"])
    index = np.rint(t_meas / scenario.dt_s).astype(int)
    rows = np.nonzero(late)[0]
    expected = pc[index[rows] - 1] - pt[index[rows]]
    np.testing.assert_allclose(dm[rows], expected, atol=2e-5)
    moving = np.linalg.norm(pc[rows] - pc[index[rows] - 1], axis=1) > 1e-3
    assert moving.any(), "the command must move during the delay for the test to bite"
    naive = pc[rows] - pt[index[rows]]
    assert np.max(np.linalg.norm(naive - dm[rows], axis=1)) > 1e-3
    assert np.isfinite(log.numeric).all()
    assert set(ASSIST_COLUMNS) <= set(log.columns)
