"""Awkward start configurations for fault injection: singular, or outside the joint limits.

Both keep the tool point on the path's start point (so the run starts with zero force);
the tool orientation is whatever the configuration gives, and the run takes it as the
grasp orientation. They are found by position-only inverse kinematics with one or two
joints held at chosen values.
"""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin

from predforce.errors import ConfigError, UnreachableError
from predforce.robots.arm import Robot

_CANDIDATE_VALUES_RAD = (0.0, np.pi / 2, -np.pi / 2, np.pi)
_IK_ITERATIONS = 300
_IK_TOL_M = 1e-7


def conditioning(robot: Robot, q: np.ndarray) -> float:
    """Smallest over largest singular value of the tool Jacobian at ``q`` (0: singular)."""
    data = robot.model.createData()
    jacobian = pin.computeFrameJacobian(
        robot.model, data, q, robot.tool_frame_id, pin.LOCAL_WORLD_ALIGNED
    )
    singular_values = np.linalg.svd(jacobian, compute_uv=False)
    return float(singular_values[-1] / singular_values[0])


def _position_ik(
    robot: Robot, point: np.ndarray, q_seed: np.ndarray, held: dict[int, float]
) -> np.ndarray | None:
    """Damped least squares on the tool position, joints in ``held`` fixed (None: failed).

    ``held`` maps velocity-dof indices to joint positions [rad]."""
    model, data = robot.model, robot.model.createData()
    q = q_seed.copy()
    for joint, value in held.items():
        q = robot.with_dof(q, joint, value)
    free = np.array([i for i in range(robot.nv) if i not in held])
    limited = free[robot.dof_q_index[free] >= 0]  # continuous joints have no position limit
    index, lo, hi = robot.dof_q_index[limited], robot.dof_q_min[limited], robot.dof_q_max[limited]
    for _ in range(_IK_ITERATIONS):
        pin.framesForwardKinematics(model, data, q)
        error = point - data.oMf[robot.tool_frame_id].translation
        if error @ error < _IK_TOL_M**2:
            return q
        jacobian = pin.computeFrameJacobian(
            model, data, q, robot.tool_frame_id, pin.LOCAL_WORLD_ALIGNED
        )[:3, free]
        step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-6 * np.eye(3), error)
        if robot.nq == robot.nv:
            q[free] += step
        else:  # (cos, sin) of continuous joints: integrate on the circle
            dq = np.zeros(robot.nv)
            dq[free] = step
            q = pin.integrate(model, q, dq)
        q[index] = np.clip(q[index], lo, hi)
    return None


def singular_start(robot: Robot, point: np.ndarray, q_seed: np.ndarray) -> np.ndarray:
    """A configuration with the tool at ``point`` and the worst-conditioned Jacobian found.

    Holds one joint (six-joint arms) or two (redundant arms) at 0 or +-pi/2 or pi, which
    is where the axes of common arms line up, and keeps the best-conditioned-to-zero result.

    Raises:
        UnreachableError: no held combination reaches the point.
    """
    held_count = max(1, robot.nv - 5)
    best: tuple[float, np.ndarray] | None = None
    for joints in itertools.combinations(range(robot.nv), held_count):
        choices = [
            [v for v in _CANDIDATE_VALUES_RAD if robot.dof_q_min[j] <= v <= robot.dof_q_max[j]]
            for j in joints
        ]
        for values in itertools.product(*choices):
            q = _position_ik(robot, point, q_seed, dict(zip(joints, values, strict=True)))
            if q is None:
                continue
            ratio = conditioning(robot, q)
            if best is None or ratio < best[0]:
                best = (ratio, q)
    if best is None:
        raise UnreachableError(f"no singular configuration of {robot.name} reaches {point}")
    return best[1]


def outside_limits_start(
    robot: Robot, point: np.ndarray, q_seed: np.ndarray, joint: int | None, beyond_rad: float
) -> np.ndarray:
    """A configuration with the tool at ``point`` and ``joint`` ``beyond_rad`` past a limit.

    Args:
        joint: the joint to put out of its limits (None: the one nearest a limit at q_seed).
        beyond_rad: how far past the nearer limit [rad], > 0.

    Raises:
        ConfigError: ``joint`` is not a joint index of the robot, or has no position limits.
        UnreachableError: the other joints cannot bring the tool to the point.
    """
    position = robot.dof_positions(q_seed)  # per velocity dof; continuous: no limits (inf)
    margin_low, margin_high = position - robot.dof_q_min, robot.dof_q_max - position
    if joint is None:
        joint = int(np.argmin(np.minimum(margin_low, margin_high)))
    elif not 0 <= joint < robot.nv:
        raise ConfigError("faults.start_joint", joint, f"{robot.name} has joints 0..{robot.nv - 1}")
    if not (np.isfinite(robot.dof_q_min[joint]) and np.isfinite(robot.dof_q_max[joint])):
        raise ConfigError(
            "faults.start_joint", joint, f"joint {robot.joint_names[joint]!r} has no limits"
        )
    if margin_low[joint] < margin_high[joint]:
        value = robot.dof_q_min[joint] - beyond_rad
    else:
        value = robot.dof_q_max[joint] + beyond_rad
    q = _position_ik(robot, point, q_seed, {joint: value})
    if q is None:
        raise UnreachableError(
            f"{robot.name} cannot reach {point} with joint {joint} held at {value:.3f} rad"
        )
    return q
