"""The compiled cycle computes the formulas of the controller's docstring.

Each kernel of :mod:`predforce.control.qp.kernels` against the same formula written with
numpy: the braking speed bit for bit, the box, the collision rows' braking and the cost
to rounding, numpy's rules for zero, ``inf`` and ``NaN`` included.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from predforce.control.qp import ArmController, kernels
from predforce.control.qp.limits import braking_speed
from predforce.robots.arm import ROBOT_NAMES, load_robot

ROBOTS = {name: load_robot(name) for name in ROBOT_NAMES}
SIGNS = np.array([[-1.0], [1.0]])


@settings(max_examples=300, deadline=None)
@given(
    distance=st.floats(0.0, 0.5),
    deceleration=st.floats(1e-3, 50.0),
    dt_s=st.sampled_from([1e-3, 2e-3, 1e-2]),
)
def test_the_braking_speed_is_numpys_bit_for_bit(
    distance: float, deceleration: float, dt_s: float
) -> None:
    expected = braking_speed(np.array([distance]), np.array([deceleration]), dt_s)[0]
    assert kernels.braking_speed(distance, deceleration, dt_s) == expected


def test_the_braking_speed_of_an_infinite_distance_is_unbounded() -> None:
    assert kernels.braking_speed(math.inf, 10.0, 1e-3) == math.inf
    assert kernels.braking_speed(0.0, 10.0, 1e-3) == 0.0
    assert math.isnan(kernels.braking_speed(math.nan, 10.0, 1e-3))  # NaN stays NaN


@settings(max_examples=300, deadline=None)
@given(
    rates=st.lists(
        st.one_of(st.just(0.0), st.floats(-1e6, 1e6, allow_nan=False)), min_size=7, max_size=7
    ),
    unlimited=st.integers(-1, 6),
)
def test_the_smallest_ratio_is_numpys(rates: list[float], unlimited: int) -> None:
    limits = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
    if unlimited >= 0:
        limits[unlimited] = math.inf
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        expected = float(np.min(limits / np.abs(np.array(rates))))
    assert kernels.smallest_ratio(limits, np.array(rates)) == expected


def test_minimum_and_maximum_propagate_nan_as_numpy() -> None:
    for a, b in ((1.0, math.nan), (math.nan, 1.0), (1.0, 2.0), (2.0, 1.0), (0.0, -0.0)):
        assert np.array_equal(kernels.np_min(a, b), np.minimum(a, b), equal_nan=True)
        assert np.array_equal(kernels.np_max(a, b), np.maximum(a, b), equal_nan=True)


def _random_configuration(robot, rng: np.random.Generator, outside: bool) -> np.ndarray:
    """A configuration spread over the joint ranges; with ``outside``, some joints up to
    5 % of their range beyond a limit."""
    low, high = robot.dof_q_min, robot.dof_q_max
    span = np.where(np.isfinite(high - low), high - low, 2.0 * np.pi)
    centre = np.where(np.isfinite(low + high), 0.5 * (low + high), 0.0)
    reach = 0.55 if outside else 0.5
    q_dof = centre + span * rng.uniform(-reach, reach, size=robot.nv)
    q = np.array(robot.q_home, dtype=float)
    for dof in range(robot.nv):
        q = robot.with_dof(q, dof, float(q_dof[dof]))
    return q


def _numpy_box(controller: ArmController, q_dof, v_last, v_before_last, dt_s):
    """The box of the controller's docstring with numpy: the braking speed toward each
    limit (a joint outside keeps its sign), clipped into [-v_max, 0] x [0, v_max], then
    narrowed to the acceleration and the jerk windows (the box's nearest edge where a
    window does not meet it)."""
    limits = controller._limits
    distance = limits[[kernels.Q_MIN, kernels.Q_MAX]] - q_dof
    toward = distance * SIGNS
    speed = braking_speed(np.maximum(toward, 0.0), controller._a_max, dt_s) * SIGNS
    box = np.where(toward < 0.0, distance, speed)
    v_max = limits[kernels.V_MAX]
    zero = np.zeros_like(v_max)
    box = np.minimum(np.maximum(box, np.stack((-v_max, zero))), np.stack((zero, v_max)))
    windows = (
        (v_last, controller._a_max * dt_s),
        (2.0 * v_last - v_before_last, controller._j_max * dt_s * dt_s),
    )
    for centre, reach in windows:
        lower = np.minimum(np.maximum(box[0], centre - reach), box[1])
        upper = np.maximum(np.minimum(box[1], centre + reach), lower)
        box = np.stack((lower, upper))
    return box, (distance[0] > 0.0) | (distance[1] < 0.0)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_the_box_is_the_braking_and_narrowing_formula(name: str) -> None:
    """Random configurations (some joints outside their limits) and last velocities
    (some far outside the box): the kernel's box is numpy's bit for bit, and a joint
    outside its limits, only such a joint, gets the recovery term."""
    robot = ROBOTS[name]
    controller = ArmController(robot)
    rng = np.random.default_rng(7)
    dt_s = 2e-3
    controller._params[kernels.DT] = dt_s
    recovered = 0
    for trial in range(300):
        q = _random_configuration(robot, rng, outside=trial % 2 == 1)
        q_dof = q if controller._vector_space else q[controller._dof_index]
        spread = rng.choice([1e-4, 1e-2, 1.0])
        v_last = rng.normal(scale=spread, size=robot.nv) * robot.v_max
        v_before_last = v_last + rng.normal(scale=1e-3, size=robot.nv)
        H, c, bounds = np.eye(robot.nv), np.zeros(robot.nv), np.empty((2, robot.nv))
        kernels.joint_bounds(
            q_dof,
            v_last,
            v_before_last,
            controller._limits,
            controller._params,
            True,
            True,
            H,
            c,
            bounds,
        )
        expected, outside = _numpy_box(controller, q_dof, v_last, v_before_last, dt_s)
        assert np.array_equal(bounds, expected)
        weight = controller._params[kernels.RECOVERY_WEIGHT]
        np.testing.assert_array_equal(np.diag(H), 1.0 + weight * outside)
        assert np.all((c != 0.0) == outside)
        recovered += int(outside.any())
    assert recovered > 20


def test_a_nan_velocity_reaches_the_box_as_nan() -> None:
    robot = ROBOTS["panda"]
    controller = ArmController(robot)
    controller._params[kernels.DT] = 1e-3
    v_last = np.zeros(robot.nv)
    v_last[2] = math.nan
    bounds = np.zeros((2, robot.nv))
    kernels.joint_bounds(
        robot.q_home,
        v_last,
        np.zeros(robot.nv),
        controller._limits,
        controller._params,
        True,
        True,
        np.eye(robot.nv),
        np.zeros(robot.nv),
        bounds,
    )
    assert np.isnan(bounds[:, 2]).all() and np.isfinite(np.delete(bounds, 2, axis=1)).all()


@settings(max_examples=200, deadline=None)
@given(k=st.integers(1, 8), nv=st.integers(5, 9), seed=st.integers(0, 2**32 - 1))
def test_the_rows_brake_before_contact_as_the_numpy_formula(k: int, nv: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    G = rng.normal(size=(k + 2, nv)) * 10.0 ** rng.uniform(-6, 1, size=(k + 2, nv))
    G[rng.random((k + 2, nv)) < 0.2] = 0.0  # joints that do not move the pair
    h = rng.uniform(-0.1, 1.0, size=k + 2)
    distances = rng.uniform(0.0, 0.2, size=k + 2)
    a_max = rng.uniform(1.0, 20.0, size=nv)
    bounds = np.sort(rng.normal(size=(2, nv)), axis=0)
    dt_s, security = 1e-3, 0.01
    got = h.copy()
    kernels.brake_before_contact(G, got, k, distances, security, a_max, bounds, dt_s)
    used = G[:k]
    deceleration = kernels.CAPABILITY_MARGIN * np.abs(used).dot(a_max)
    with np.errstate(divide="ignore", invalid="ignore"):
        braking = braking_speed(np.maximum(distances[:k] - security, 0.0), deceleration, dt_s)
    braking = np.where(deceleration > 0.0, braking, np.inf)  # a row no joint moves: no bound
    reachable = np.minimum(used * bounds[0], used * bounds[1]).sum(axis=1)
    expected = np.maximum(np.minimum(h[:k], braking), reachable)
    np.testing.assert_allclose(got[:k], expected, rtol=1e-12, atol=1e-15)
    assert np.array_equal(got[k:], h[k:])  # padded rows untouched


def test_a_row_binds_within_its_tolerance() -> None:
    G = np.array([[1.0, 0.0], [0.0, 1.0]])
    h = np.array([1.0, 1.0])
    assert kernels.any_row_binding(G, h, np.array([0.5, 0.9995]), 1e-3)
    assert not kernels.any_row_binding(G, h, np.array([0.5, 0.99]), 1e-3)


def _numpy_cost(controller: ArmController, q: np.ndarray, with_rotation: bool):
    """H and c of the docstring with numpy, from the twist the kernel chose:
    ``H = J^T W J + w_q (I - J^+ J) + w_s I + lambda I``, ``c = P k_q e - J^T W xi``."""
    config = controller.configuration
    J = config.tool_jacobian
    rows = 6 if with_rotation else 3
    task = J[:rows]
    pinv = task.T @ np.linalg.inv(task @ task.T + kernels.PSEUDO_INVERSE_DAMPING * np.eye(rows))
    nearness = min(max(np.abs(pinv).max() * kernels.SINGULAR_SIGMA - 1.0, 0.0), 1.0)
    share = kernels.SINGULAR_POSTURE_SHARE
    w_q = controller.posture_task.weight
    n = controller._n
    P = w_q * (np.eye(n) - pinv @ task) + w_q * (share + nearness * (1.0 - share)) * np.eye(n)
    W = controller.frame_task.weights(with_orientation=with_rotation)
    H = J.T @ (W[:, None] * J) + P + controller.damping_task.weight * np.eye(n)
    error = pin.difference(controller.robot.model, controller.q_home, q)
    c = P @ error * controller.posture_task.gain - J.T @ (W * controller._twist)
    return H, c


@pytest.mark.parametrize("name", ROBOT_NAMES)
@pytest.mark.parametrize("with_rotation", [True, False])
def test_the_cost_is_the_docstring_formula(name: str, with_rotation: bool) -> None:
    """At random configurations inside the limits (near singular ones among them) and
    random targets, the kernel's H and c are the numpy formula's, and the twist is capped
    at the tool speed and rate limits."""
    robot = ROBOTS[name]
    controller = ArmController(robot)
    rng = np.random.default_rng(11)
    for _ in range(40):
        q = _random_configuration(robot, rng, outside=False)
        controller.configuration.update(q)
        p_target = controller.configuration.tool_position + rng.normal(scale=0.01, size=3)
        rotation = pin.exp3(rng.normal(scale=0.05, size=3)) @ controller.configuration.tool_rotation
        controller.reset_motion(rng.normal(scale=0.05, size=robot.nv))
        problem = controller.build_problem(q, p_target, rotation if with_rotation else None, 1e-3)
        H, c = _numpy_cost(controller, q, with_rotation)
        np.testing.assert_allclose(problem.H, H, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(problem.c, c, rtol=1e-9, atol=1e-12 * np.abs(c).max())
        assert np.array_equal(problem.H, problem.H.T)
        twist = controller._twist
        assert np.linalg.norm(twist[:3]) <= controller.max_tool_speed_m_per_s * (1 + 1e-12)
        assert np.linalg.norm(twist[3:]) <= controller.max_tool_rate_rad_per_s * (1 + 1e-12)
        if not with_rotation:
            assert not twist[3:].any()


def test_an_arm_without_acceleration_limits_asks_for_the_whole_lag_at_once() -> None:
    robot = ROBOTS["ur5"]
    controller = ArmController(robot, derivative_limits=False)
    p_tool = controller.configuration.tool_position.copy()
    controller.build_problem(robot.q_home, p_tool + np.array([2e-4, 0.0, -1e-4]), None, 1e-3)
    np.testing.assert_allclose(controller._twist[:3], [0.2, 0.0, -0.1], rtol=1e-12)


@settings(max_examples=300, deadline=None)
@given(
    axis=st.tuples(*(st.floats(-1.0, 1.0) for _ in range(3))).filter(
        lambda v: np.linalg.norm(v) > 1e-3
    ),
    angle=st.one_of(
        st.floats(0.0, 1e-6), st.floats(0.0, math.pi), st.floats(math.pi - 1e-2, math.pi)
    ),
    seed=st.integers(0, 2**32 - 1),
)
def test_the_rotation_vector_is_pinocchios(axis: tuple, angle: float, seed: int) -> None:
    """log3(A B^T) for B random and A = exp3(w) B, w at any angle up to pi (near zero and
    near pi, where the formula changes, included)."""
    w = np.array(axis) / np.linalg.norm(axis) * angle
    B = pin.exp3(np.random.default_rng(seed).normal(size=3))
    A = pin.exp3(w) @ B
    got = np.zeros(4)
    kernels.log3_of_product(A, np.asfortranarray(B), 2.0, got, 1)
    assert got[0] == 0.0
    if angle < math.pi - 1e-2:
        np.testing.assert_allclose(got[1:], 2.0 * pin.log3(A @ B.T), atol=1e-10)
    else:  # near pi the diagonal's square roots (1e-6); at pi w and -w are both right
        np.testing.assert_allclose(pin.exp3(got[1:] / 2.0), A @ B.T, atol=1e-6)
        assert abs(np.linalg.norm(got[1:] / 2.0) - angle) < 1e-6


def test_a_row_moved_by_a_joint_without_acceleration_limit_keeps_its_damper_speed() -> None:
    G = np.array([[1.0, 0.5], [0.0, 1.0]])
    h = np.array([0.3, 0.3])
    bounds = np.array([[-1.0, -1.0], [1.0, 1.0]])
    kernels.brake_before_contact(
        G, h, 2, np.array([0.02, 0.01]), 0.005, np.array([math.inf, 10.0]), bounds, 1e-3
    )
    assert h[0] == 0.3  # no braking bound: the damper's own h
    # the second row moves with the limited joint alone: braking at 5 m/s^2 over 5 mm
    assert h[1] == kernels.braking_speed(0.005, 5.0, 1e-3) < 0.3


@settings(max_examples=200, deadline=None)
@given(k=st.integers(1, 6), nv=st.integers(5, 9), seed=st.integers(0, 2**32 - 1))
def test_the_damper_rows_are_the_closing_rate_formula(k: int, nv: int, seed: int) -> None:
    """G = n^T (J_a(p_a) - J_b(p_b)) over the dofs moving each body, a point p moving at
    J_lin + J_ang x p with the WORLD-frame Jacobians; h = max(slope (d - d_s), 0)."""
    rng = np.random.default_rng(seed)
    pair_count = k + 3
    pairs = rng.choice(pair_count, size=k, replace=False)
    points = rng.normal(scale=0.5, size=(2 * k, 3))
    normals = rng.normal(size=(2 * k, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    J = rng.normal(size=(6, nv))
    support_first = (rng.random((pair_count, nv)) < 0.7).astype(float)
    support_second = (rng.random((pair_count, nv)) < 0.4).astype(float)
    distances = rng.uniform(-0.01, 0.08, size=k)
    G, h = np.full((k + 2, nv), 7.0), np.full(k + 2, 7.0)
    kernels.damper_rows(
        points, normals, J, support_first, support_second, pairs, distances, 25.0, 0.005, G, h
    )
    for row, pair in enumerate(pairs):
        n = normals[row]
        rate_a = (n @ J[:3] + np.cross(points[row], n) @ J[3:]) * support_first[pair]
        rate_b = (n @ J[:3] + np.cross(points[k + row], n) @ J[3:]) * support_second[pair]
        np.testing.assert_allclose(G[row], rate_a - rate_b, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(h[:k], np.maximum(25.0 * (distances - 0.005), 0.0), rtol=1e-15)
    assert (G[k:] == 7.0).all() and (h[k:] == 7.0).all()  # rows past k untouched


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_a_far_target_changes_the_twist_by_the_margin_of_the_acceleration_limits(
    name: str,
) -> None:
    """Away from singularities, the twist's change from the present one asks the joints
    (through the capability pseudo-inverse) for at most SPEED_UP_MARGIN of their
    acceleration limits in a cycle, and for that much when the target is far."""
    robot = ROBOTS[name]
    controller = ArmController(robot)
    rng = np.random.default_rng(5)
    dt_s, checked = 1e-3, 0
    for _ in range(30):
        q = _random_configuration(robot, rng, outside=False)
        controller.configuration.update(q)
        tool = controller.configuration.tool_position.copy()
        rotation = controller.configuration.tool_rotation.copy()
        v_last = rng.normal(scale=0.02, size=robot.nv)
        controller.reset_motion(v_last)
        controller.build_problem(q, tool, rotation, dt_s)  # last cycle's target: here
        controller._v_last = v_last.copy()
        controller.build_problem(q, tool + rng.normal(scale=0.05, size=3), rotation, dt_s)
        pinv = controller._null_space_inverse
        if np.abs(pinv).max() * kernels.SINGULAR_SIGMA > 1.0:
            continue  # near a singularity the twist is not shaped
        J = controller.configuration.tool_jacobian
        change = controller._twist - J @ v_last
        joint_change = controller._capability @ change
        used = np.abs(joint_change) / (controller._a_max * dt_s)
        assert used.max() <= kernels.SPEED_UP_MARGIN * (1.0 + 1e-9)
        assert used.max() >= 0.99 * kernels.SPEED_UP_MARGIN  # the far target: it binds
        checked += 1
    assert checked >= 10
