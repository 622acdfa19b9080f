"""The communication link, the sent-command history and the pairing of Pt with Pc."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from predforce.control.assist import axis_angle_rotation
from predforce.control.delay import (
    AdmittanceFit,
    AdvanceModel,
    CommandHistory,
    RotationRate,
    SentCommand,
)
from predforce.errors import ConfigError, RuntimeFaultError
from predforce.runlog import ASSIST_COLUMNS
from predforce.scenario import load_scenario
from predforce.simulation import simulate
from predforce.worlds.link import Link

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
    with pytest.raises(RuntimeFaultError, match="stamp"):
        history.append(SentCommand(0.0, np.zeros(3), np.eye(3)))


def test_admittance_fit_recovers_damping_and_friction() -> None:
    """v = g (F - f): the fit from paired (F, Pt) samples finds g = 1/b and f."""
    fit = AdmittanceFit(window_s=0.01, min_samples=50)
    tangent = np.array([1.0, 0.0, 0.0])
    s = 0.0
    for k in range(3000):
        force = 6.0 + 4.0 * np.sin(k * DT * 3.0)
        fit.update(k * DT, np.array([s, 0.0, 0.0]), tangent, force)
        s += (force - 1.0) / 200.0 * DT
    assert fit.admittance == pytest.approx(1 / 200.0, rel=0.05)
    assert fit.friction_n == pytest.approx(1.0, abs=0.2)
    assert fit.speed(0.5) == 0.0
    assert fit.speed(11.0) == pytest.approx(10.0 * fit.admittance, rel=0.05)


def test_admittance_fit_is_off_until_it_has_data_and_gain_limited() -> None:
    fit = AdmittanceFit(max_admittance=0.01, min_samples=100)
    tangent = np.array([1.0, 0.0, 0.0])
    for k in range(50):
        fit.update(k * DT, np.array([k * DT, 0.0, 0.0]), tangent, 2.0)
    assert fit.admittance == 0.0  # too few samples: no predicted advance
    for k in range(50, 2000):
        fit.update(k * DT, np.array([k * DT, 0.0, 0.0]), tangent, 2.0 + k * 1e-3)
    assert 0.0 < fit.admittance <= 0.01


def test_advance_model_predicts_the_motion_of_the_commands_in_flight() -> None:
    """A command moving at v: in steady state the point advances v per second too."""
    fit = AdmittanceFit()
    fit.admittance, fit.friction_n = 1 / 200.0, 1.0
    model = AdvanceModel(2000.0, horizon_s=5.0)
    tangent = np.array([1.0, 0.0, 0.0])
    for k in range(3000):
        p = np.array([0.005 + 0.04 * k * DT, 0.0, 0.0])
        model.advance(SentCommand(k * DT, p, np.eye(3)), tangent, fit)
    assert model.ahead_m(2.0) == pytest.approx(0.04 * 0.999, rel=1e-3)
    assert model.ahead_m(1e9) == 0.0


def test_rotation_rate_per_metre_predicts_the_orientation_ahead() -> None:
    """A grasp turning 1/R rad per metre of travel (a hinge of radius R): exp(w ahead) R."""
    radius = 0.2
    rate = RotationRate(min_distance_m=0.005)
    for k in range(30):
        angle = k * 0.001 / radius
        point = radius * np.array([np.sin(angle), 1.0 - np.cos(angle), 0.0])
        rotation = axis_angle_rotation(np.array([0.0, 0.0, 1.0]), angle)
        w = rate.update(point, rotation)
    assert w[2] == pytest.approx(1.0 / radius, rel=1e-3)
    ahead = rate.ahead(rotation, 0.05)
    expected = axis_angle_rotation(np.array([0.0, 0.0, 1.0]), angle + 0.05 / radius)
    np.testing.assert_allclose(ahead, expected, atol=1e-3)
    assert rate.ahead(rotation, 0.0) is rotation


def test_compensated_ground_loop_is_bounded_and_fast_at_one_second() -> None:
    """RT 1 s, generator on the ground with compensation: no divergence, completes.

    The Smith predictor must not overshoot (the old speed-based prediction peaked at
    94 N here); uncompensated the loop reaches only 60 % of the travel in 60 s.
    """
    scenario = load_scenario("hinge-panel").with_overrides(
        mode="auto", delay_s=0.5, delay_compensation=True, duration_s=14.0
    )
    metrics = simulate(scenario).metrics
    assert metrics["completed"]
    assert metrics["peak_force_n"] <= 1.5 * scenario.target_force_n
    assert metrics["normal_force_ratio"] <= 0.05


@pytest.mark.parametrize("compensate", [False, True])
@pytest.mark.parametrize("mode", ["auto", "manual"])
def test_delayed_run_pairs_pt_with_the_pc_in_force(mode: str, compensate: bool) -> None:
    """dm = Pc(stamp) - Pt(t_m): the Pc in force at t_m is the arm's command logged one cycle
    earlier (``cmd_*``; the tool ``pc_*`` follows it within the arm's acceleration limits)."""
    delay_s = 0.1
    scenario = load_scenario("hinge-panel").with_overrides(
        mode=mode, delay_s=delay_s, duration_s=2.0, delay_compensation=compensate
    )
    log = simulate(scenario).log
    col = log.column
    t, t_meas = col("t"), col("t_meas")
    late = t > 2 * delay_s + 0.1
    np.testing.assert_allclose((t - t_meas)[late], delay_s, atol=1e-9)
    pt = np.column_stack([col(f"pt_{a}") for a in "xyz"])
    pc = np.column_stack([col(f"pc_{a}") for a in "xyz"])
    cmd = np.column_stack([col(f"cmd_{a}") for a in "xyz"])
    dm = np.column_stack([col(f"dm_{a}") for a in "xyz"])
    index = np.rint(t_meas / scenario.dt_s).astype(int)
    rows = np.nonzero(late)[0]
    expected = cmd[index[rows] - 1] - pt[index[rows]]
    np.testing.assert_allclose(dm[rows], expected, atol=2e-5)
    moving = np.linalg.norm(pc[rows] - pc[index[rows] - 1], axis=1) > 1e-3
    assert moving.any(), "the command must move during the delay for the test to bite"
    naive = pc[rows] - pt[index[rows]]
    assert np.max(np.linalg.norm(naive - dm[rows], axis=1)) > 1e-3
    assert np.isfinite(log.numeric).all()
    assert set(ASSIST_COLUMNS) <= set(log.columns)
