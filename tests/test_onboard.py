"""The on-board loop and the ground station as a user embeds them: the stage order, the
supervisor's reactions on the arm's command, and what they refuse."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from predforce.control.delay import SentCommand
from predforce.control.onboard import SensorSample, predictive_force_loop
from predforce.control.supervisor import Action
from predforce.errors import ConfigError, RuntimeFaultError
from predforce.robots.arm import load_robot

ROBOT = load_robot("panda")
DT_S = 0.001
MAX_STEP_M = 0.25 * DT_S  # the default command rate limit, per cycle


def _loop(**options: object):
    loop = predictive_force_loop(
        ROBOT,
        target_force_n=10.0,
        stiffness_n_per_m=2000.0,
        initial_tangent=[1.0, 0.0, 0.0],
        **options,  # type: ignore[arg-type]
    )
    loop.reset(ROBOT.q_home)
    return loop


def _sample(t_s: float, point: np.ndarray, force: np.ndarray | None = None) -> SensorSample:
    rotation = ROBOT.tool_pose(ROBOT.q_home).rotation
    return SensorSample(t_s, point, rotation, np.zeros(3) if force is None else force, np.zeros(3))


def test_a_cycle_before_reset_is_a_runtime_fault() -> None:
    loop = predictive_force_loop(
        ROBOT, target_force_n=10.0, stiffness_n_per_m=2000.0, initial_tangent=[1, 0, 0]
    )
    grasp = ROBOT.tool_pose(ROBOT.q_home).translation
    with pytest.raises(RuntimeFaultError, match="reset"):
        loop.step(0.0, ROBOT.q_home, _sample(0.0, grasp))


def test_a_bad_initial_tangent_is_named() -> None:
    with pytest.raises(ConfigError, match="initial_tangent"):
        predictive_force_loop(
            ROBOT, target_force_n=10.0, stiffness_n_per_m=2000.0, initial_tangent=[0, 0, 0]
        )


def test_the_command_moves_at_the_rate_limit_toward_the_target_force() -> None:
    """At rest, the rule asks for |Fd| / fp = 5 mm along the tangent: the command gets there
    in 20 cycles of 0.25 mm, never faster."""
    loop = _loop(supervisor_profile=None)
    grasp = ROBOT.tool_pose(ROBOT.q_home).translation
    previous = grasp.copy()
    for k in range(30):
        out = loop.step(k * DT_S, ROBOT.q_home, _sample(k * DT_S, grasp))
        step = np.linalg.norm(out.p_cmd - previous)
        assert step <= MAX_STEP_M * (1 + 1e-9)
        previous = out.p_cmd.copy()
    np.testing.assert_allclose(out.p_cmd - grasp, [0.005, 0.0, 0.0], atol=1e-9)
    assert np.all(np.isfinite(out.v)) and out.qp_ok


def test_relax_takes_the_arms_command_back_to_the_measured_point() -> None:
    """A force over the lab-arm limit (20 N): RELAX, and the arm's command walks back to Pt
    at the rate limit, while the generator would push on."""
    loop = _loop()
    grasp = ROBOT.tool_pose(ROBOT.q_home).translation
    for k in range(20):  # the command goes 5 mm ahead of the point
        loop.step(k * DT_S, ROBOT.q_home, _sample(k * DT_S, grasp))
    out = loop.step(0.020, ROBOT.q_home, _sample(0.020, grasp, np.array([25.0, 0.0, 0.0])))
    assert out.action == Action.RELAX and "25.0 N" in out.reason
    distances = [np.linalg.norm(out.p_cmd - grasp)]
    for k in range(21, 30):
        out = loop.step(k * DT_S, ROBOT.q_home, _sample(k * DT_S, grasp, np.array([25.0, 0, 0])))
        assert out.action == Action.RELAX
        distances.append(np.linalg.norm(out.p_cmd - grasp))
    np.testing.assert_allclose(np.diff(distances), -MAX_STEP_M, atol=1e-12)


def test_stop_holds_the_arms_command_to_the_end() -> None:
    loop = _loop()
    grasp = ROBOT.tool_pose(ROBOT.q_home).translation
    for k in range(5):
        loop.step(k * DT_S, ROBOT.q_home, _sample(k * DT_S, grasp))
    held = loop.step(0.005, ROBOT.q_home, _sample(0.005, grasp), emergency_stop=True)
    assert held.action == Action.STOP
    for k in range(6, 40):  # released: STOP latches
        out = loop.step(k * DT_S, ROBOT.q_home, _sample(k * DT_S, grasp))
        assert out.action == Action.STOP
        np.testing.assert_array_equal(out.p_cmd, held.p_cmd)


@settings(max_examples=40, deadline=None)
@given(
    samples=st.lists(
        st.tuples(
            st.sampled_from(["good", "nan", "jump", "late"]),
            st.floats(-0.002, 0.002),
        ),
        min_size=5,
        max_size=40,
    )
)
def test_bad_samples_never_reach_the_command(samples: list[tuple[str, float]]) -> None:
    """NaN, jumps and stale stamps among good samples: the guard rejects them, the command
    stays finite and within the rate limit, and the joint velocities finite."""
    loop = _loop()
    grasp = ROBOT.tool_pose(ROBOT.q_home).translation
    previous = grasp.copy()
    for k, (kind, offset) in enumerate(samples):
        point = grasp + np.array([offset, 0.0, 0.0])
        t_s = k * DT_S
        if kind == "nan":
            point = np.array([np.nan, 0.0, 0.0])
        elif kind == "jump":
            point = grasp + np.array([0.0, 0.5, 0.0])
        elif kind == "late":
            t_s = -1.0
        out = loop.step(k * DT_S, ROBOT.q_home, _sample(t_s, point))
        assert np.all(np.isfinite(out.v)) and np.all(np.isfinite(out.p_cmd))
        assert np.linalg.norm(out.p_cmd - previous) <= MAX_STEP_M * (1 + 1e-9)
        previous = out.p_cmd.copy()


def test_the_split_cycle_echoes_the_command_and_follows_the_uplink() -> None:
    """With the command from a ground station: sense() hands down the filtered Pt and the
    command in force; act() follows the command that came up, rate-limited."""
    loop = predictive_force_loop(
        ROBOT, target_force_n=10.0, stiffness_n_per_m=2000.0, initial_tangent=[1, 0, 0]
    )
    loop.generator = None  # the command comes up the link
    loop.reset(ROBOT.q_home)
    grasp = ROBOT.tool_pose(ROBOT.q_home)
    far = SentCommand(0.0, grasp.translation + np.array([0.0, 0.01, 0.0]), grasp.rotation)
    sensed = loop.sense(_sample(0.0, grasp.translation), ROBOT.q_home)
    assert sensed.rejected is None and sensed.telemetry is not None
    assert sensed.telemetry.command_stamp_s == pytest.approx(-DT_S)
    np.testing.assert_array_equal(sensed.telemetry.command.p_cmd, grasp.translation)
    out = loop.act(0.0, ROBOT.q_home, far)
    np.testing.assert_allclose(out.p_cmd - grasp.translation, [0.0, MAX_STEP_M, 0.0], atol=1e-12)
    assert loop.sense(_sample(0.001, grasp.translation)).telemetry.command_stamp_s == 0.0
    with pytest.raises(ConfigError, match="generator"):
        loop.step(0.002, ROBOT.q_home, _sample(0.002, grasp.translation))
    with pytest.raises(RuntimeFaultError, match="no command"):
        loop.act(0.002, ROBOT.q_home, None)


def test_a_force_reading_that_is_not_finite_relaxes_and_a_bad_shape_is_named() -> None:
    """A NaN force cannot be trusted: the supervisor relaxes (zero force is the safe side)
    and keeps relaxing while the reading stays NaN; a reading of the wrong shape is a
    ConfigError naming the field."""
    loop = _loop()
    grasp = ROBOT.tool_pose(ROBOT.q_home).translation
    for k in range(10):
        loop.step(k * DT_S, ROBOT.q_home, _sample(k * DT_S, grasp))
    nan_force = np.array([np.nan, 0.0, 0.0])
    for k in range(10, 15):
        out = loop.step(k * DT_S, ROBOT.q_home, _sample(k * DT_S, grasp, nan_force))
        assert out.action == Action.RELAX
        assert np.all(np.isfinite(out.v)) and np.all(np.isfinite(out.p_cmd))
    with pytest.raises(ConfigError, match=r"sample\.force_n"):
        loop.step(0.015, ROBOT.q_home, _sample(0.015, grasp, np.zeros(2)))
