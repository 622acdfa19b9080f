"""Differential-IK arm controller: one box QP in the joint velocities per control cycle.

Every cycle ``step`` solves

.. math::

    \\min_v \\; \\tfrac12 \\|J v - \\xi_d\\|_W^2
          + \\tfrac12 w_q \\|v - k_q (q_{home} - q)\\|^2 + \\tfrac12 \\lambda \\|v\\|^2
    \\quad \\text{s.t.} \\quad \\max(g\\tfrac{q_{min} - q}{dt}, -v_{max}) \\le v
                        \\le \\min(g\\tfrac{q_{max} - q}{dt}, v_{max})

==============  ==================================================================
symbol          meaning
==============  ==================================================================
J               tool Jacobian (6, nv), LOCAL_WORLD_ALIGNED, linear rows first
xi_d            desired tool twist reaching the target in one cycle, norm-capped
W               diag(w_p I3, w_o I3); w_o = 0 when no rotation target is given
w_q, k_q        posture weight and gain [1/s] (redundancy resolution toward q_home)
lambda          damping (keeps H positive definite near singularities)
g               configuration-limit gain (fraction of the distance to a limit per cycle)
v_max           joint speed limits [rad/s]
==============  ==================================================================

The bounds are the intersection of :class:`ConfigurationLimit` and :class:`VelocityLimit`,
computed as ``lower = clip(g (q_min - q)/dt, -v_max, 0)`` and ``upper = clip(g (q_max -
q)/dt, 0, v_max)``: identical inside the limits (where ``lower <= 0 <= upper``), and
always a non-empty box. A joint outside its limits (a start out of limits, which makes the
QP of a plain intersection infeasible) may not move farther out, and a recovery term
``w_r (v_j - v_r)^2`` pulls it back at the recovery speed ``v_r`` toward the inside: a soft
term, so that where the other joints cannot keep the tool on target while it moves, the
tool's target wins and the contact force stays as it is.

Position bounds act per velocity dof (``Robot.dof_q_min/dof_q_max``): a continuous joint
(two configuration coordinates, one dof) has none, only its speed limit; its posture error
is ``pin.difference(q_home, q)``. With finite ``Robot.a_max`` the box is also narrowed to
``v_last +- a_max dt`` around the last cycle's solution (the position box wins where the two
do not meet).

The solver is created once per controller; OSQP is set up on the first cycle and only
updated (warm started) afterwards.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from predforce.control.qp.collision import CollisionConstraint
from predforce.control.qp.configuration import Configuration
from predforce.control.qp.limits import ConfigurationLimit, VelocityLimit
from predforce.control.qp.problem import QPProblem
from predforce.control.qp.solvers import QPResult, make_solver
from predforce.control.qp.tasks import DampingTask, FrameTask, PostureTask
from predforce.errors import ConfigError, check_number
from predforce.robots.arm import Robot


def _array(value: object, shape: tuple[int, ...], field: str) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (no copy when it already is one).

    Finiteness is checked later, once, on the assembled problem (see ``build_problem``).
    """
    if not (isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == shape):
        try:
            value = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ConfigError(field, value, f"must be a numeric array of shape {shape}") from exc
        if value.shape != shape:
            raise ConfigError(field, value, f"must have shape {shape}, got {value.shape}")
    return value


class ArmController:
    """Joint-velocity controller that drives the tool toward a target pose.

    Args:
        robot: the arm (its ``data`` is used as the kinematics workspace).
        solver: QP back-end name, one of ``SOLVER_NAMES`` ("osqp", "daqp", "quadprog").
        position_weight: ``w_p`` of the frame task.
        orientation_weight: ``w_o`` of the frame task.
        posture_weight: ``w_q`` of the posture task.
        posture_gain_per_s: ``k_q`` of the posture task [1/s].
        damping: ``lambda``, > 0.
        configuration_limit_gain: ``g`` in (0, 1].
        max_tool_speed_m_per_s: cap of the desired tool linear speed [m/s].
        max_tool_rate_rad_per_s: cap of the desired tool angular speed [rad/s]. Both caps
            sit above the command's rate limits (0.25 m/s, 1 rad/s by default) to leave room
            to catch up a lag: measured, caps at those limits leave a UR5 started in its
            wrist singularity stuck there, and their ratio matters (2 rad per m escapes,
            4 does not).
        recovery_speed_rad_per_s: ``v_r``, the speed at which a joint outside its limits
            is brought back (capped at its ``v_max``) [rad/s].
        recovery_weight: ``w_r`` of the recovery term.
        solver_options: passed to :func:`make_solver` (OSQP tolerances, ...).
        collision: the collision-avoidance rows ``G v <= h`` (velocity damper against the
            arm itself and fixed obstacles), or None for a box QP.

    Raises:
        ConfigError: for any invalid parameter.
    """

    def __init__(
        self,
        robot: Robot,
        solver: str = "osqp",
        position_weight: float = 1.0,
        orientation_weight: float = 0.1,
        posture_weight: float = 1e-3,
        posture_gain_per_s: float = 1.0,
        damping: float = 1e-6,
        configuration_limit_gain: float = 0.5,
        max_tool_speed_m_per_s: float = 1.0,
        max_tool_rate_rad_per_s: float = 2.0,
        recovery_speed_rad_per_s: float = 0.2,
        recovery_weight: float = 0.01,
        solver_options: dict | None = None,
        collision: CollisionConstraint | None = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise ConfigError("robot", robot, "must be a predforce.robots.arm.Robot")
        if collision is not None and not (
            isinstance(collision, CollisionConstraint) and collision.model is robot.model
        ):
            raise ConfigError("collision", collision, "must be a CollisionConstraint of this robot")
        self.collision = collision
        self.robot = robot
        self.configuration = Configuration(robot)
        self.frame_task = FrameTask(position_weight, orientation_weight)
        self.posture_task = PostureTask(posture_weight, posture_gain_per_s)
        self.damping_task = DampingTask(check_number("damping", damping, positive=True))
        self.configuration_limit = ConfigurationLimit(configuration_limit_gain)
        self.velocity_limit = VelocityLimit(robot.v_max)
        self.max_tool_speed_m_per_s = check_number(
            "max_tool_speed_m_per_s", max_tool_speed_m_per_s, positive=True
        )
        self.max_tool_rate_rad_per_s = check_number(
            "max_tool_rate_rad_per_s", max_tool_rate_rad_per_s, positive=True
        )
        self.solver_name = solver
        self.solver = make_solver(solver, robot.nv, **(solver_options or {}))
        self.q_home = np.array(robot.q_home, dtype=np.float64)
        # Precomputed pieces of the hot path.
        n = robot.nv
        self._n = n
        self._regularisation = self.posture_task.weight + self.damping_task.weight
        self._posture_scale = self.posture_task.weight * self.posture_task.gain
        self._regularisation_eye = np.eye(n) * self._regularisation
        self._task_weights = self.frame_task.weights()[:, None]
        self._task_weights_position_only = self.frame_task.weights(with_orientation=False)[:, None]
        # Position limits per velocity dof: +-inf for a joint without (continuous joints).
        self._vector_space = robot.nq == robot.nv
        if robot.dof_q_min.shape == (n,):
            self._q_limits = np.stack((robot.dof_q_min, robot.dof_q_max))
            self._dof_index = np.maximum(robot.dof_q_index, 0)
        elif self._vector_space:  # a Robot built by hand, without the per-dof arrays
            self._q_limits = np.stack((robot.q_min, robot.q_max))
            self._dof_index = np.arange(n)
        else:
            raise ConfigError("robot", robot.name, "nq != nv needs the per-dof limit arrays")
        a_max = robot.a_max if robot.a_max.shape == (n,) else np.full(n, np.inf)
        self._a_max = np.array(a_max, dtype=np.float64)
        self._acceleration_limited = bool(np.isfinite(self._a_max).any())
        self._v_last = np.zeros(n)
        v_max = self.velocity_limit.v_max
        self._recovery_speed = np.minimum(
            check_number("recovery_speed_rad_per_s", recovery_speed_rad_per_s, positive=True), v_max
        )
        self._recovery_weight = check_number("recovery_weight", recovery_weight, positive=True)
        # Clip rows (lower, upper): lower in [-v_max, 0], upper in [0, v_max].
        zero = np.zeros_like(v_max)
        self._bounds_floor = np.stack((-v_max, zero))
        self._bounds_ceiling = np.stack((zero, v_max))
        self._twist = np.zeros(6)

    def build_problem(
        self,
        q: np.ndarray,
        p_target_world: np.ndarray,
        rotation_target_world: np.ndarray | None,
        dt_s: float,
    ) -> QPProblem:
        """Update the kinematics at ``q`` and assemble this cycle's QP (see module docstring).

        Args:
            q: current configuration (nq,) [rad].
            p_target_world: target tool position (3,) [m].
            rotation_target_world: target tool orientation (3, 3), or None to leave the
                orientation free (``w_o = 0`` this cycle).
            dt_s: cycle time [s], > 0.

        Raises:
            ConfigError: bad shapes, non-finite values or ``dt_s <= 0``.
        """
        q = _array(q, (self.robot.nq,), "q")
        p_target_world = _array(p_target_world, (3,), "p_target_world")
        if rotation_target_world is not None:
            rotation_target_world = _array(rotation_target_world, (3, 3), "rotation_target_world")
        if isinstance(dt_s, bool) or not isinstance(dt_s, (int, float)):
            raise ConfigError("dt_s", dt_s, "must be a number")
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ConfigError("dt_s", dt_s, "must be finite and > 0")
        config = self.configuration
        config._update_unchecked(q)
        inv_dt = 1.0 / dt_s
        twist = self._twist
        twist[:3] = p_target_world - config.tool_position
        twist[:3] *= inv_dt
        speed = math.sqrt(twist[:3].dot(twist[:3]))
        if speed > self.max_tool_speed_m_per_s:
            twist[:3] *= self.max_tool_speed_m_per_s / speed
        if rotation_target_world is not None:
            twist[3:] = pin.log3(rotation_target_world.dot(config.tool_rotation.T))
            twist[3:] *= inv_dt
            rate = math.sqrt(twist[3:].dot(twist[3:]))
            if rate > self.max_tool_rate_rad_per_s:
                twist[3:] *= self.max_tool_rate_rad_per_s / rate
            weights = self._task_weights
        else:
            twist[3:] = 0.0
            weights = self._task_weights_position_only
        # H = J^T W J + (w_q + lambda) I,  c = w_q k_q (q - q_home) - J^T W xi_d.
        J = config.tool_jacobian
        WJ = J * weights
        H = J.T.dot(WJ)
        H += self._regularisation_eye
        if self._vector_space:
            c = (q - self.q_home) * self._posture_scale
        else:  # continuous joints: the posture error lives in the tangent space (nv,)
            c = pin.difference(self.robot.model, self.q_home, q) * self._posture_scale
        c -= twist.dot(WJ)
        # One finiteness check of c covers every input: a NaN or inf anywhere in q, the
        # target or the rotation propagates into the Jacobian or the twist, hence into c
        # (0 * NaN is NaN, so zero weights do not hide it). H comes from J alone.
        if not math.isfinite(c @ c):
            self._raise_non_finite(q, p_target_world, rotation_target_world)
        # Both bounds at once: rows (lower, upper) = clip(g (q_lim - q) / dt, floor, ceiling).
        bounds = self._q_limits - (q if self._vector_space else q[self._dof_index])
        bounds *= self.configuration_limit.gain * inv_dt
        if bounds[0].max() > 0.0 or bounds[1].min() < 0.0:  # a joint outside its limits
            below, above = bounds[0] > 0.0, bounds[1] < 0.0
            outside = below | above
            H[outside, outside] += self._recovery_weight
            c -= self._recovery_weight * self._recovery_speed * (below.astype(float) - above)
        np.maximum(bounds, self._bounds_floor, out=bounds)
        np.minimum(bounds, self._bounds_ceiling, out=bounds)
        if self._acceleration_limited:
            self._limit_acceleration(bounds, dt_s)
        if self.collision is not None:  # the damper rows, from this cycle's kinematics
            G, h = self.collision.rows(config.data)
            return QPProblem(H, c, bounds[0], bounds[1], G, h)
        return QPProblem(H, c, bounds[0], bounds[1])

    def _limit_acceleration(self, bounds: np.ndarray, dt_s: float) -> None:
        """Narrow ``bounds`` (2, nv) to ``v_last +- a_max dt`` (in place), the position and
        speed box first: where the two do not meet, the nearest edge of the box wins."""
        reach = self._a_max * dt_s
        lower = np.minimum(np.maximum(bounds[0], self._v_last - reach), bounds[1])
        upper = np.maximum(np.minimum(bounds[1], self._v_last + reach), lower)
        bounds[0], bounds[1] = lower, upper

    def step(
        self,
        q: np.ndarray,
        p_target_world: np.ndarray,
        rotation_target_world: np.ndarray | None = None,
        dt_s: float = 1e-3,
    ) -> QPResult:
        """Joint velocity that moves the tool toward the target over one cycle.

        Args: see :meth:`build_problem`.

        Returns:
            ``QPResult(v (nv,) [rad/s], status, success, problem)``; ``v`` is zero when the
            solve failed. Integrate with :meth:`integrate`.
        """
        problem = self.build_problem(q, p_target_world, rotation_target_world, dt_s)
        result = self.solver.solve_finite(problem)
        if self._acceleration_limited:
            self._v_last = np.array(result.v, dtype=np.float64)
        return result

    @staticmethod
    def _raise_non_finite(
        q: np.ndarray, p_target_world: np.ndarray, rotation_target_world: np.ndarray | None
    ) -> None:
        for field, value in (
            ("q", q),
            ("p_target_world", p_target_world),
            ("rotation_target_world", rotation_target_world),
        ):
            if value is not None and not np.all(np.isfinite(value)):
                raise ConfigError(field, value, "must be finite")
        raise ConfigError("q", q, "gives a non-finite Jacobian or error (values too large)")

    def integrate(self, q: np.ndarray, v: np.ndarray, dt_s: float) -> np.ndarray:
        """``q_next = pin.integrate(model, q, v dt)`` (nq,) [rad]."""
        return pin.integrate(self.robot.model, np.asarray(q, np.float64), np.asarray(v) * dt_s)
