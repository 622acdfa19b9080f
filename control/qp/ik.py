"""Inverse kinematics by iterating the controller's QP (limits respected at every step)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from predforce.control.qp.controller import ArmController
from predforce.errors import ConfigError, UnreachableError
from predforce.robots.arm import Robot

_IK_DT_S = 1.0
"""Pseudo time step of one IK iteration [s]: speeds below are then steps per iteration."""
_IK_REGULARISATION = 1e-3 + 1e-6
"""Weight of the joint-velocity regularisation of the IK steps (the damping of the first
versions, which had a posture of weight 1e-3 on every joint and a damping of 1e-6)."""


def solve_ik(
    robot: Robot,
    position: np.ndarray,
    rotation: np.ndarray | None = None,
    q_start: np.ndarray | None = None,
    max_iterations: int = 200,
    tol_m: float = 1e-5,
    tol_rad: float = 1e-4,
    solver: str = "daqp",
    max_step_m: float = 0.1,
    max_step_rad: float = 0.3,
) -> np.ndarray:
    """Configuration that places the tool at ``position`` (and ``rotation``).

    Iterates ``q <- integrate(q, v dt)`` with ``v`` from :class:`ArmController` (damped
    Gauss-Newton steps capped at ``max_step_m`` / ``max_step_rad`` per iteration, inside
    the joint position and speed limits). The posture term acts as pure damping here
    (gain 0) so that it does not bias the converged pose. Starts from ``q_start`` (default
    ``robot.q_home``); if that does not converge, retries once from ``robot.q_home``.

    Args:
        robot: the arm.
        position: target tool position in the world (3,) [m].
        rotation: target tool orientation (3, 3), or None for position only.
        q_start: initial configuration (nq,) [rad].
        max_iterations: iteration cap per attempt, >= 1.
        tol_m: position tolerance [m], > 0.
        tol_rad: orientation tolerance [rad], > 0 (ignored when ``rotation`` is None).
        solver: QP back-end name.
        max_step_m: largest tool displacement per iteration [m].
        max_step_rad: largest tool rotation per iteration [rad].

    Returns:
        q (nq,) within the joint limits with the tool within tolerance of the target.

    Raises:
        ConfigError: bad arguments.
        UnreachableError: no convergence (the message names the target and the residual).
    """
    _check_settings(max_iterations, tol_m, tol_rad)
    controller = ArmController(
        robot,
        solver=solver,
        posture_weight=0.0,
        posture_gain_per_s=0.0,
        orientation_weight=1.0 if rotation is not None else 0.0,
        damping=_IK_REGULARISATION,
        configuration_limit_gain=0.5,
        max_tool_speed_m_per_s=max_step_m / _IK_DT_S,
        max_tool_rate_rad_per_s=max_step_rad / _IK_DT_S,
        derivative_limits=False,
    )
    # Validate the target once (raises ConfigError naming the field).
    controller.build_problem(robot.q_home, position, rotation, _IK_DT_S)
    position = np.asarray(position, dtype=np.float64)
    rotation = None if rotation is None else np.asarray(rotation, dtype=np.float64)
    starts = _starts(robot, q_start)
    best = (math.inf, math.inf)
    for q in starts:
        for _ in range(max_iterations):
            config = controller.configuration
            config.update(q)
            error_m, error_rad = _errors(
                config.tool_position, config.tool_rotation, position, rotation
            )
            if error_m <= tol_m and error_rad <= tol_rad:
                return q
            best = min(best, (error_m, error_rad))
            result = controller.step(q, position, rotation, _IK_DT_S)
            if not result.success:
                break
            q = np.clip(controller.integrate(q, result.v, _IK_DT_S), robot.q_min, robot.q_max)
    raise UnreachableError(
        f"{robot.name}: tool cannot reach position={position.tolist()}"
        + ("" if rotation is None else " with the requested rotation")
        + f" (best residual {best[0]:.3g} m, {best[1]:.3g} rad)"
    )


def _check_settings(max_iterations: object, tol_m: object, tol_rad: object) -> None:
    """ConfigError naming the first bad iteration cap or tolerance."""
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)):
        raise ConfigError("max_iterations", max_iterations, "must be an integer >= 1")
    if max_iterations < 1:
        raise ConfigError("max_iterations", max_iterations, "must be an integer >= 1")
    for name, value in (("tol_m", tol_m), ("tol_rad", tol_rad)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(name, value, "must be a positive number")
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(name, value, "must be a positive number")


def _starts(robot: Robot, q_start: np.ndarray | None) -> list[np.ndarray]:
    """The configurations to start from: ``q_start`` (clipped into the limits), then home."""
    starts = [robot.q_home.copy()]
    if q_start is not None:
        q0 = np.asarray(q_start, dtype=np.float64)
        if q0.shape != (robot.nq,) or not np.all(np.isfinite(q0)):
            raise ConfigError("q_start", q_start, f"must be a finite vector of length {robot.nq}")
        q0 = np.clip(q0, robot.q_min, robot.q_max)  # no bound on continuous joints (inf)
        if robot.nq != robot.nv:  # (cos, sin) pairs of continuous joints back on the circle
            q0 = pin.normalize(robot.model, q0)
        starts.insert(0, q0)
    return starts


def _errors(
    position: np.ndarray,
    rotation: np.ndarray,
    position_target: np.ndarray,
    rotation_target: np.ndarray | None,
) -> tuple[float, float]:
    error_m = float(np.linalg.norm(position_target - position))
    if rotation_target is None:
        return error_m, 0.0
    return error_m, float(np.linalg.norm(pin.log3(rotation_target @ rotation.T)))
