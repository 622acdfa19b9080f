"""Whole-arm controller: one QP in the joint velocities per control cycle.

Every cycle ``step`` solves

.. math::

    \\min_v \\; \\tfrac12 \\|J v - \\xi_d\\|_W^2
          + \\tfrac12 (v - v_p)^\\top (w_q N + w_s I) (v - v_p) + \\tfrac12 \\lambda \\|v\\|^2
    \\quad \\text{s.t.} \\quad \\max(g\\tfrac{q_{min} - q}{dt}, -v_{max}) \\le v
                        \\le \\min(g\\tfrac{q_{max} - q}{dt}, v_{max})

==============  ==================================================================
symbol          meaning
==============  ==================================================================
J               tool Jacobian (6, nv), LOCAL_WORLD_ALIGNED, linear rows first
xi_d            desired tool twist reaching the target in one cycle, norm-capped
W               diag(w_p I3, w_o I3); w_o = 0 when no rotation target is given
w_q, k_q        posture weight and gain [1/s]: v_p = k_q (q_home - q) in the task's
                null space N = I - J^+ J; w_s a share of w_q on every joint (all of it
                near a singularity)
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
is ``pin.difference(q_home, q)``.

A joint with a finite acceleration limit ``a`` (``Robot.a_max``) gets, instead of the
fraction ``g`` of the distance ``d`` to a limit, the speed from which braking at ``a`` stops
it in time (:func:`~predforce.control.qp.limits.braking_speed`), and the box is narrowed to
``v_last +- a dt`` around the velocity it applied last cycle. The two always meet for an arm
that started inside its limits (braking from the last cycle's bound is still possible this
cycle), so the arm never asks for more than ``a``; where they do not meet (a start outside
the limits) the position box wins. A finite jerk limit ``j`` (``Robot.j_max``) narrows the
box further to ``2 v_last - v_prev +- j dt^2``, where that meets the box (else the nearest
edge: jerk gives way to position and acceleration). A failed solve brakes at ``a`` (``v``
one acceleration step toward zero) instead of stopping dead.

With a :class:`~predforce.control.qp.collision.CollisionConstraint`, its velocity-damper
rows ``G v <= h`` are added; for an arm with acceleration limits each row's ``h`` is lowered
to the closing speed from which the pair can still brake before the security margin, rows
are asked for from as far as the tool needs to brake, and a row the box cannot meet asks
no more than the box's best.

The solver is created once per controller (DAQP by default, exact; OSQP is set up on the
first cycle and only updated, warm started, afterwards). The arithmetic of a cycle (the two
damped pseudo-inverses, the twist, ``H``, ``c``, the box, the rows' braking) runs compiled,
one call per cycle (:mod:`predforce.control.qp.kernels`); this class keeps the state
between cycles and the checks of what comes in.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from predforce.control.qp.collision import BINDING_TOLERANCE_M_PER_S, CollisionConstraint
from predforce.control.qp.configuration import Configuration
from predforce.control.qp.limits import ConfigurationLimit, VelocityLimit, tool_acceleration_limit
from predforce.control.qp.problem import QPProblem
from predforce.control.qp.solvers import QPResult, make_solver
from predforce.control.qp.tasks import DampingTask, FrameTask, PostureTask
from predforce.errors import ConfigError, check_number, check_vector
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
        solver: QP back-end name: one of ``SOLVER_NAMES`` or ``qpsolvers:<name>``; DAQP
            (exact) by default.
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
        derivative_limits: apply the arm's acceleration and jerk limits (off for inverse
            kinematics, whose iterations are not a motion in time).
        collision: the collision-avoidance rows ``G v <= h`` (velocity damper against the
            arm itself and fixed obstacles), or None for a box QP.

    The weights, gains, caps and limits are fixed at construction: the compiled cycle reads
    a copy of them (build a new controller to change one); ``q_home`` is read every cycle.

    Raises:
        ConfigError: for any invalid parameter.
    """

    def __init__(
        self,
        robot: Robot,
        solver: str = "daqp",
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
        derivative_limits: bool = True,
        collision: CollisionConstraint | None = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise ConfigError("robot", robot, "must be a predforce.robots.arm.Robot")
        # numba (and the scipy it loads) come with the first controller, not with the import
        from predforce.control.qp import kernels

        self._kernels = kernels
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
        n = robot.nv
        self._n = n
        # Position limits per velocity dof: +-inf for a joint without (continuous joints).
        self._vector_space = robot.nq == robot.nv
        if robot.dof_q_min.shape == (n,):
            q_limits = (robot.dof_q_min, robot.dof_q_max)
            self._dof_index = np.maximum(robot.dof_q_index, 0)
        elif self._vector_space:  # a Robot built by hand, without the per-dof arrays
            q_limits = (robot.q_min, robot.q_max)
            self._dof_index = np.arange(n)
        else:
            raise ConfigError("robot", robot.name, "nq != nv needs the per-dof limit arrays")
        self._a_max = _per_dof(robot.a_max, n, derivative_limits)
        self._j_max = _per_dof(robot.j_max, n, derivative_limits)
        self._acceleration_limited = bool(np.isfinite(self._a_max).any())
        v_max = self.velocity_limit.v_max
        recovery_speed = np.minimum(
            check_number("recovery_speed_rad_per_s", recovery_speed_rad_per_s, positive=True), v_max
        )
        # What the compiled cycle reads (kernels.build_cycle): the per-joint limits, the
        # constant parameters (dt at index DT is set each cycle), the flags.
        limits = np.empty((kernels.LIMIT_ROWS, n))
        limits[kernels.Q_MIN], limits[kernels.Q_MAX] = q_limits
        limits[kernels.A_MAX], limits[kernels.J_MAX] = self._a_max, self._j_max
        limits[kernels.V_MAX], limits[kernels.RECOVERY_SPEED] = v_max, recovery_speed
        self._limits = limits
        params = np.zeros(kernels.PARAM_COUNT)
        params[kernels.DAMPING] = self.damping_task.weight
        params[kernels.POSTURE_WEIGHT] = self.posture_task.weight
        params[kernels.POSTURE_GAIN] = self.posture_task.gain
        params[kernels.MAX_SPEED] = self.max_tool_speed_m_per_s
        params[kernels.MAX_RATE] = self.max_tool_rate_rad_per_s
        params[kernels.LIMIT_GAIN] = self.configuration_limit.gain
        params[kernels.RECOVERY_WEIGHT] = check_number(
            "recovery_weight", recovery_weight, positive=True
        )
        params[kernels.SECURITY] = 0.0 if collision is None else collision.security_m
        self._params = params
        self._flags = np.zeros(kernels.FLAG_COUNT, dtype=np.bool_)
        self._flags[kernels.ACCELERATION_LIMITED] = self._acceleration_limited
        self._flags[kernels.JERK_LIMITED] = bool(np.isfinite(self._j_max).any())
        self._task_weights = self.frame_task.weights()
        self._task_weights_position_only = self.frame_task.weights(with_orientation=False)
        self._v_last = np.zeros(n)
        self._v_before_last = np.zeros(n)
        self._p_target_last: np.ndarray | None = None
        self._rotation_target_last: np.ndarray | None = None
        self._twist = np.zeros(6)
        self._null_space_inverse = np.zeros((n, 6))
        self._capability = np.zeros((n, 6))
        self._no_rotation = np.eye(3)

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
        config, kernels = self.configuration, self._kernels
        config._update_unchecked(q)
        # The target's motion since last cycle is fed forward and the lag behind last
        # cycle's target closed (an arm without acceleration limits closes the whole lag
        # to this target: "last" is this one).
        limited = self._acceleration_limited
        p_last = p_target_world
        if limited:
            if self._p_target_last is not None:
                p_last = self._p_target_last
            self._p_target_last = p_target_world.copy()
        with_rotation = rotation_target_world is not None
        rotation_target = rotation_last = self._no_rotation  # read only with a rotation
        if rotation_target_world is not None:
            rotation_target = rotation_last = rotation_target_world
            if limited:
                if self._rotation_target_last is not None:
                    rotation_last = self._rotation_target_last
                self._rotation_target_last = rotation_target_world.copy()
        else:
            self._rotation_target_last = None
        if self._vector_space:
            posture_error, q_dof = q - self.q_home, q
        else:  # continuous joints: the posture error lives in the tangent space (nv,)
            posture_error = pin.difference(self.robot.model, self.q_home, q)
            q_dof = q[self._dof_index]
        self._params[kernels.DT] = dt_s
        self._flags[kernels.WITH_ROTATION] = with_rotation
        n = self._n
        H, c, bounds = np.empty((n, n)), np.empty(n), np.empty((2, n))
        _singularity, reach_m, finite = kernels.build_cycle(
            config.tool_jacobian,
            config.tool_position,
            p_target_world,
            p_last,
            config.tool_rotation,
            rotation_target,
            rotation_last,
            posture_error,
            q_dof,
            self._v_last,
            self._v_before_last,
            self._limits,
            self._task_weights if with_rotation else self._task_weights_position_only,
            self._params,
            self._flags,
            H,
            c,
            bounds,
            self._twist,
            self._null_space_inverse,
            self._capability,
        )
        # One finiteness check of c covers every input: a NaN or inf anywhere in q, the
        # target or the rotation propagates into the Jacobian or the twist, hence into c.
        if not finite:
            self._raise_non_finite(q, p_target_world, rotation_target_world)
        if self.collision is None:
            return QPProblem(H, c, bounds[0], bounds[1])
        if limited:  # rows from as far ahead as the tool needs to brake, h within braking
            G, h = self.collision.rows(config.data, reach_m)
        else:
            G, h = self.collision.rows(config.data)
        if limited and self.collision.row_count:  # (no rows in use: all padded, h = 1)
            h = h.copy()
            kernels.brake_before_contact(
                G,
                h,
                self.collision.row_count,
                self.collision.row_distances_m,
                self.collision.security_m,
                self._a_max,
                bounds,
                dt_s,
            )
        return QPProblem(H, c, bounds[0], bounds[1], G, h)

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
            if not result.success:  # brake within the limits rather than stop dead
                result = result._replace(v=self.braking_velocity(dt_s))
            self._v_before_last = self._v_last
            self._v_last = np.array(result.v, dtype=np.float64)
            # A binding row leaves the redundancy, not the task's J^+, to get around it.
            self._flags[self._kernels.ROWS_HELD] = (
                problem.G is not None
                and problem.h is not None
                and self.collision is not None
                and self.collision.row_count > 0  # padded rows (G = 0, h = 1) never bind
                and self._kernels.any_row_binding(
                    problem.G, problem.h, self._v_last, BINDING_TOLERANCE_M_PER_S
                )
            )
        return result

    def braking_velocity(self, dt_s: float) -> np.ndarray:
        """The velocity one acceleration step from the last one toward zero (nv,) [rad/s]:
        what the arm can do instead of stopping dead (zero where no limit binds)."""
        reach = self._a_max * dt_s
        return np.clip(0.0, self._v_last - reach, self._v_last + reach)

    def reset_motion(self, v: np.ndarray | None = None) -> None:
        """Start the acceleration and jerk limits from rest, or from velocity ``v`` (nv,)."""
        v_now = np.zeros(self._n) if v is None else check_vector("v", v, (self._n,)).copy()
        self._v_last, self._v_before_last = v_now, v_now.copy()
        self._p_target_last = self._rotation_target_last = None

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


def tool_acceleration_capability(robot: Robot, q: np.ndarray, direction: np.ndarray) -> float:
    """The tool's linear acceleration along ``direction`` (3,) the controller counts on at
    ``q`` with the tool orientation held: the joint limits' share ``CAPABILITY_MARGIN``
    [m/s^2] (+inf for an arm without acceleration limits). For checks of how fast the
    arm can react (a relax, a stop), from the log alone."""
    direction = check_vector("direction", direction, (3,))
    norm = float(np.linalg.norm(direction))
    if not norm > 0.0:
        raise ConfigError("direction", direction, "must be a non-zero vector")
    from predforce.control.qp import kernels  # numba only where a capability is asked

    a_max = _per_dof(robot.a_max, robot.nv, True)
    configuration = Configuration(robot)
    configuration.update(q)
    pseudo_inverse = np.zeros((robot.nv, 6))
    kernels.damped_pseudo_inverse(
        configuration.tool_jacobian, 6, kernels.CAPABILITY_DAMPING, pseudo_inverse
    )
    return kernels.CAPABILITY_MARGIN * tool_acceleration_limit(
        pseudo_inverse[:, :3], a_max, direction / norm
    )


def _per_dof(limit: np.ndarray, n: int, applied: bool) -> np.ndarray:
    """A limit per velocity dof (n,), +inf where none (or when not ``applied``)."""
    if not applied or limit.shape != (n,):
        return np.full(n, np.inf)
    return np.array(limit, dtype=np.float64)
