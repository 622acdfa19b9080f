"""Tests of control/qp: kinematics, tasks, limits, solvers, controller and IK."""

from __future__ import annotations

import itertools
import sys

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from predforce.control.qp import (
    SOLVER_NAMES,
    ArmController,
    Configuration,
    ConfigurationLimit,
    QPProblem,
    make_solver,
    solve_ik,
)
from predforce.control.qp.kernels import CAPABILITY_DAMPING, damped_pseudo_inverse
from predforce.errors import ConfigError, UnreachableError
from predforce.robots.arm import load_robot

ROBOTS = {name: load_robot(name) for name in ("panda", "ur5")}


@pytest.mark.parametrize("name", ["panda", "ur5", "xarm7"])
def test_jacobian_vs_finite_differences(name: str) -> None:
    robot = load_robot(name)
    config = Configuration(robot)
    rng = np.random.default_rng(0)
    q = np.clip(robot.q_home + rng.normal(scale=0.2, size=robot.nq), robot.q_min, robot.q_max)
    config.update(q)
    J = config.tool_jacobian.copy()
    p0, R0 = config.tool_position.copy(), config.tool_rotation.copy()
    step = 1e-6
    for k in range(robot.nv):
        dq = np.zeros(robot.nv)
        dq[k] = step
        config.update(pin.integrate(robot.model, q, dq))
        lin = (config.tool_position - p0) / step
        ang = pin.log3(config.tool_rotation @ R0.T) / step
        assert np.allclose(J[:3, k], lin, atol=1e-5)
        assert np.allclose(J[3:, k], ang, atol=1e-5)


def test_configuration_bad_q() -> None:
    config = Configuration(ROBOTS["panda"])
    with pytest.raises(ConfigError):
        config.update(np.zeros(3))
    with pytest.raises(ConfigError):
        config.update(np.full(7, np.inf))


def _random_problem(rng: np.random.Generator, n: int) -> QPProblem:
    A = rng.normal(size=(6, n))
    H = A.T @ A + 1e-3 * np.eye(n)
    return QPProblem(H, rng.normal(size=n) * 3, -rng.uniform(0.1, 1, n), rng.uniform(0.1, 1, n))


def test_solvers_agree_on_random_box_qps() -> None:
    rng = np.random.default_rng(1)
    solvers = {name: make_solver(name, 7) for name in SOLVER_NAMES}
    for _ in range(200):
        problem = _random_problem(rng, 7)
        results = {name: s.solve(problem) for name, s in solvers.items()}
        assert all(r.success for r in results.values())
        for name in ("osqp", "quadprog", "proxqp"):
            assert np.allclose(results[name].v, results["daqp"].v, atol=1e-6), name
        for r in results.values():
            assert np.all(r.v >= problem.lower) and np.all(r.v <= problem.upper)


@pytest.mark.parametrize("solver", SOLVER_NAMES)
def test_infeasible_or_invalid_gives_zeros(solver: str) -> None:
    s = make_solver(solver, 3)
    bad = QPProblem(np.eye(3), np.ones(3), np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.5, 1.0]))
    result = s.solve(bad)
    assert not result.success and result.status == "infeasible"
    assert np.array_equal(result.v, np.zeros(3)) and result.problem is bad
    nan = QPProblem(np.eye(3), np.array([np.nan, 0, 0]), -np.ones(3), np.ones(3))
    assert not s.solve(nan).success


def test_make_solver_unknown() -> None:
    with pytest.raises(ConfigError):
        make_solver("cvxopt", 3)


def test_configuration_limit_bounds() -> None:
    limit = ConfigurationLimit(0.5)
    b = limit.bounds(np.zeros(2), -np.ones(2), np.ones(2), 0.1)
    assert np.allclose(b.lower, -5.0) and np.allclose(b.upper, 5.0)
    with pytest.raises(ConfigError):
        ConfigurationLimit(0.0)


@pytest.mark.parametrize("name", ["panda", "ur5"])
@pytest.mark.parametrize("solver", SOLVER_NAMES)
def test_met_target_gives_zero_velocity(name: str, solver: str) -> None:
    robot = ROBOTS[name]
    controller = ArmController(robot, solver=solver)
    pose = robot.tool_pose(robot.q_home)
    result = controller.step(robot.q_home, pose.translation, pose.rotation, 1e-3)
    assert result.success
    assert np.abs(result.v).max() < 1e-7


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_solvers_agree_in_controller(name: str) -> None:
    robot = ROBOTS[name]
    rng = np.random.default_rng(2)
    controllers = {s: ArmController(robot, solver=s, derivative_limits=False) for s in SOLVER_NAMES}
    rotation = robot.tool_pose(robot.q_home).rotation
    q = robot.q_home.copy()
    for k in range(150):
        target = robot.tool_pose(q).translation + rng.normal(scale=0.01, size=3)
        rot = None if k % 4 == 0 else rotation
        results = {s: c.step(q, target, rot, 1e-3) for s, c in controllers.items()}
        for s in ("osqp", "quadprog", "proxqp"):
            assert np.allclose(results[s].v, results["daqp"].v, atol=1e-6), s
        q = controllers["daqp"].integrate(q, results["daqp"].v, 1e-3)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_error_decreases(name: str) -> None:
    robot = ROBOTS[name]
    controller = ArmController(robot, derivative_limits=False)
    pose = robot.tool_pose(robot.q_home)
    target = pose.translation + np.array([0.05, -0.03, 0.04])
    q = robot.q_home.copy()
    errors = []
    for _ in range(300):
        errors.append(np.linalg.norm(robot.tool_pose(q).translation - target))
        result = controller.step(q, target, pose.rotation, 1e-3)
        assert result.success
        q = controller.integrate(q, result.v, 1e-3)
    assert errors[-1] < 1e-4 and errors[-1] < errors[0]
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(errors))


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_an_arm_with_acceleration_limits_reaches_the_target_without_overshoot(name: str) -> None:
    """The data sheet's limits: no joint step changes by more than a_max dt (nor, on the
    Panda, its change by more than j_max dt^2), and the tool closes a 7 cm gap without
    overshooting it: the error never grows."""
    robot = ROBOTS[name]
    controller = ArmController(robot)
    pose = robot.tool_pose(robot.q_home)
    target = pose.translation + np.array([0.05, -0.03, 0.04])
    q, dt = robot.q_home.copy(), 1e-3
    errors, velocities = [], [np.zeros(robot.nv)]
    for _ in range(2000):
        errors.append(np.linalg.norm(robot.tool_pose(q).translation - target))
        result = controller.step(q, target, pose.rotation, dt)
        assert result.success
        velocities.append(result.v)
        q = controller.integrate(q, result.v, dt)
    acceleration = np.diff(velocities, axis=0) / dt
    assert np.all(np.abs(acceleration) <= robot.a_max * (1 + 1e-9))
    if np.isfinite(robot.j_max).all():
        assert np.all(np.abs(np.diff(acceleration, axis=0)) / dt <= robot.j_max * (1 + 1e-6))
    assert errors[-1] < 1e-4
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(errors))


@pytest.mark.parametrize("dt_s", [1e-3, 4e-3])
def test_every_velocity_in_the_box_brakes_before_a_joint_limit(dt_s: float) -> None:
    """Joint 0 of the Panda swinging at 2 rad/s toward its limit 0.2 rad away (braking at
    15 rad/s^2 needs 0.133 rad), and always taking the top of its box, the worst a solver
    may do: it stops at the limit, never past it, its speed changing by no more than
    a_max dt a cycle: the braking bound and the acceleration box never contradict."""
    robot = ROBOTS["panda"]
    controller = ArmController(robot)
    q = robot.q_home.copy()
    q[0] = robot.q_max[0] - 0.2
    v = np.zeros(robot.nv)
    v[0] = 2.0
    controller.reset_motion(v)
    target = robot.tool_pose(q).translation
    highest = q[0]
    for _ in range(round(1.0 / dt_s)):
        problem = controller.build_problem(q, target, None, dt_s)
        assert problem.is_feasible()
        v_next = v.copy()
        v_next[0] = problem.upper[0]
        assert abs(v_next[0] - v[0]) <= robot.a_max[0] * dt_s * (1 + 1e-9)
        v = v_next
        controller.reset_motion(v)
        q = controller.integrate(q, v, dt_s)
        assert q[0] <= robot.q_max[0]
        highest = max(highest, q[0])
    assert robot.q_max[0] - highest < 1e-6  # it got there
    assert abs(v[0]) < 1e-6


@settings(max_examples=25, deadline=None)
@given(
    offset=st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3),
    name=st.sampled_from(["panda", "ur5"]),
    with_rotation=st.booleans(),
)
def test_random_targets_respect_limits(offset: list[float], name: str, with_rotation: bool) -> None:
    robot = ROBOTS[name]
    controller = ArmController(robot, solver="daqp")
    rotation = robot.tool_pose(robot.q_home).rotation if with_rotation else None
    target = robot.tool_pose(robot.q_home).translation + np.array(offset)
    q = robot.q_home.copy()
    dt = 0.01
    for _ in range(60):
        result = controller.step(q, target, rotation, dt)
        assert result.success
        assert np.all(np.abs(result.v) <= robot.v_max + 1e-9)
        q = controller.integrate(q, result.v, dt)
        assert robot.within_limits(q)


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # inf rotation
def test_controller_bad_inputs() -> None:
    robot = ROBOTS["panda"]
    controller = ArmController(robot)
    p = robot.tool_pose(robot.q_home).translation
    for args in (
        (np.zeros(3), p, None, 1e-3),
        (robot.q_home, np.array([np.nan, 0, 0]), None, 1e-3),
        (robot.q_home, p, np.full((3, 3), np.inf), 1e-3),
        (robot.q_home, p, None, 0.0),
        (np.full(7, np.nan), p, None, 1e-3),
    ):
        with pytest.raises(ConfigError):
            controller.step(*args)
    with pytest.raises(ConfigError):
        ArmController(robot, solver="nope")
    with pytest.raises(ConfigError):
        ArmController(robot, damping=-1.0)


def test_outside_limits_recovers() -> None:
    robot = ROBOTS["ur5"]
    controller = ArmController(robot)
    q = robot.q_home.copy()
    q[2] = robot.q_max[2] + 0.1
    result = controller.step(q, robot.tool_pose(robot.q_home).translation, None, 1e-3)
    assert result.success and result.v[2] < 0


@pytest.mark.parametrize("beyond_rad", [0.01, 0.1, 1.0])
def test_out_of_limits_joint_never_moves_farther_out_and_comes_back_softly(
    beyond_rad: float,
) -> None:
    """The known failure of a plain limit intersection (an infeasible QP) does not happen:
    the joint may not go farther out, the recovery term brings it back at about v_r where
    the redundant Panda can keep its tool still, and the tool stays within microns."""
    robot = ROBOTS["panda"]
    controller = ArmController(robot, derivative_limits=False)
    q = robot.q_home.copy()
    q[0] = robot.q_max[0] + beyond_rad
    tool = robot.tool_pose(q)
    problem = controller.build_problem(q, tool.translation, tool.rotation, 1e-3)
    assert problem.upper[0] == 0.0 and problem.lower[0] == -robot.v_max[0]
    result = controller.step(q, tool.translation, tool.rotation, 1e-3)
    assert result.success
    # v_r = 0.2 rad/s, plus the posture task's pull toward home (q0 = 0) on top.
    assert -robot.v_max[0] <= result.v[0] < -0.15
    moved = robot.tool_pose(controller.integrate(q, result.v, 1e-3)).translation
    assert np.linalg.norm(moved - tool.translation) < 2e-6


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_ik_converges_and_raises(name: str) -> None:
    robot = ROBOTS[name]
    rotation = robot.tool_pose(robot.q_home).rotation
    target = np.array([0.5, 0.1, 0.3])
    q = solve_ik(robot, target, rotation)
    assert robot.within_limits(q)
    pose = robot.tool_pose(q)
    assert np.linalg.norm(pose.translation - target) < 1e-5
    assert np.linalg.norm(pin.log3(rotation @ pose.rotation.T)) < 1e-4
    with pytest.raises(UnreachableError, match=r"2\.5"):
        solve_ik(robot, np.array([2.5, 0.0, 0.4]), rotation, max_iterations=60)


@pytest.mark.parametrize("solver", SOLVER_NAMES)
def test_infinite_bounds_solve_every_time(solver: str) -> None:
    """An unbounded side (+-inf) solves on every call, not only the first: OSQP's compiled
    update does not clip inf to its own infinity, so the back-end must."""
    s = make_solver(solver, 2)
    problem = QPProblem(
        np.eye(2), np.array([1.0, -1.0]), np.array([-np.inf, -1.0]), np.array([0.5, np.inf])
    )
    for _ in range(3):
        result = s.solve(problem)
        assert result.success and np.allclose(result.v, [-1.0, 1.0], atol=1e-7)


@pytest.mark.parametrize(
    ("name", "module", "hint"),
    [
        ("proxqp", "proxsuite", "pip install 'predforce[solvers]'"),
        ("qpsolvers:piqp", "qpsolvers", "dependency of predforce: pip install qpsolvers"),
    ],
)
def test_a_missing_solver_package_names_what_to_install(
    name: str, module: str, hint: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, module, None)  # import -> ImportError
    with pytest.raises(ConfigError) as error:
        make_solver(name, 7)
    assert error.value.field == "solver" and error.value.value == name
    assert hint in error.value.reason


def test_the_two_pseudo_inverses_are_the_damped_formula() -> None:
    # The compiled Cholesky solve of the damped Gram matrix, near and far from a singularity.
    robot = load_robot("panda")
    configuration = Configuration(robot)
    for q in (robot.q_home, robot.with_dof(robot.q_home, 3, -0.08)):  # elbow almost straight
        configuration.update(q)
        J = configuration.tool_jacobian
        for rows in (6, 3):
            task = J[:rows]
            for mu in (1e-6, CAPABILITY_DAMPING):
                got = np.full((robot.nv, 6), np.nan)
                damped_pseudo_inverse(J, rows, mu, got)
                expected = task.T @ np.linalg.inv(task @ task.T + mu * np.eye(rows))
                np.testing.assert_allclose(got[:, :rows], expected, rtol=1e-8, atol=1e-10)
