"""The on-board loop: what runs next to the arm, every control cycle.

Stages, in order (each written once, here):

1. **measurement guard**: reject a sample that is malformed, non-finite, out of range,
   late, repeated, frozen or a jump; the stream turns *stale* when nothing fresh arrives;
2. **point filter**: an alpha-beta filter smooths the accepted Pt;
3. **command source** (when the generator is placed on board): the predictive-force
   generator aims from the filtered Pt; a stale stream holds the command. Under shared
   control (a command with ``along_m``) the local loop (:mod:`predforce.control.shared`)
   aims ``Pt + a T`` from the filtered Pt with the ground's ``a`` along the path;
4. **rate limit**: the arm's command moves toward the received (or on-board) command by at
   most the rate limit per cycle, so a lossy uplink cannot make it jump;
5. **supervisor** (optional): force, torque, joint margin, QP outcome and the stop button
   are checked; RELAX goes to zero force, HOLD and STOP keep the command (rate-limited);
6. **joint-velocity QP**: the joint velocities that move the tool toward the command
   (toward its position alone once the supervisor released the grasp orientation: a relax
   with a joint at its limit, see :mod:`predforce.control.supervisor`).

A user loop calls :meth:`OnboardLoop.step` with the joints and the sensor sample and
applies the returned joint velocities. When a ground station computes the command, the
cycle is split in two: :meth:`OnboardLoop.sense` (stages 1-2, the telemetry to send down)
and :meth:`OnboardLoop.act` (stages 3-6, with the command that came up).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from predforce.control.delay import SentCommand, Telemetry
from predforce.control.filtering import PointFilter
from predforce.control.measurement_guard import MeasurementGuard
from predforce.control.modes import (
    CommandGenerator,
    CommandTarget,
    Measurement,
    PredictiveForceGenerator,
)
from predforce.control.qp import ArmController
from predforce.control.rule import RateLimit, step_toward, turn_toward
from predforce.control.shared import SharedLocalLoop
from predforce.control.supervisor import (
    CAUSES,
    Action,
    OrientationRelease,
    SafetySupervisor,
    SupervisorInput,
    reaction_target,
    supervisor_limits,
)
from predforce.control.tangent import make_estimator
from predforce.errors import ConfigError, RuntimeFaultError, check_unit_vector, check_vector
from predforce.robots.arm import Robot

_F64 = np.dtype(np.float64)


class SensorSample(NamedTuple):
    """What the arm's sensors report in one cycle.

    Attributes:
        t_s: the time the sample was taken [s].
        p_act: measured point of action Pt, world frame (3,) [m].
        rotation_act: measured grasp orientation, world frame (3x3).
        force_n: measured force the tool applies to the object, world frame (3,) [N].
        torque_n_m: measured torque the tool applies, world frame (3,) [N m].
        latched: the latch sensor reports a latch holding the structure.
        at_end: the end-stop sensor reports the end of travel.
    """

    t_s: float
    p_act: np.ndarray
    rotation_act: np.ndarray
    force_n: np.ndarray
    torque_n_m: np.ndarray
    latched: bool = False
    at_end: bool = False


class OnboardOutput(NamedTuple):
    """What one on-board cycle produced.

    Attributes:
        v: joint velocities to apply over the cycle (nv,) [rad/s].
        p_cmd: the arm's command position after rate limit and supervisor (3,) [m].
        rotation_cmd: the arm's command orientation (3x3).
        target: the command source's target this cycle (on board), else the last one.
        action: the supervisor's action (``Action.NONE`` without a supervisor).
        event_code: the supervisor trigger that began this cycle (0: none, else
            ``CAUSES.index(cause) + 1``).
        reason: that trigger's description ("" when none).
        qp_ok: the QP succeeded (``v`` is zero when it failed).
        stale_hold: the on-board source held its command for a stale measurement.
    """

    v: np.ndarray
    p_cmd: np.ndarray
    rotation_cmd: np.ndarray
    target: CommandTarget
    action: Action
    event_code: int
    reason: str
    qp_ok: bool
    stale_hold: bool


class SenseResult(NamedTuple):
    """The guard's verdict on one sample and, if accepted, the telemetry to send down."""

    rejected: str | None
    telemetry: Telemetry | None


class OnboardLoop:
    """The per-cycle controller next to the arm (see the module doc).

    Args:
        arm: the joint-velocity QP on the arm's model.
        rate: the command's rate limit.
        dt_s: the control period [s].
        guard: the measurement guard of the Pt stream.
        point_filter: the filter of the accepted Pt.
        generator: the command source placed on board, or None when the command comes up
            the link from a ground station.
        supervisor: the arm-side safety supervisor, or None (unsupervised).
        initial_tangent: the tangent reported before the generator's first target (3,).
        shared: the local loop of shared control, applied to commands that carry
            ``along_m`` (None: such commands are refused).
    """

    def __init__(
        self,
        arm: ArmController,
        rate: RateLimit,
        dt_s: float,
        guard: MeasurementGuard,
        point_filter: PointFilter,
        generator: CommandGenerator | None = None,
        supervisor: SafetySupervisor | None = None,
        initial_tangent: np.ndarray | None = None,
        shared: SharedLocalLoop | None = None,
    ) -> None:
        self.arm = arm
        self._home_posture = arm.q_home
        self.shared = shared
        self.dt_s = dt_s
        self.max_step_m = rate.max_step_m(dt_s)
        self.max_turn_rad = rate.max_turn_rad(dt_s)
        self.guard = guard
        self.point_filter = point_filter
        self.generator = generator
        self.supervisor = supervisor
        self.initial_tangent = (
            np.array([1.0, 0.0, 0.0]) if initial_tangent is None else np.array(initial_tangent)
        )
        self.stale_cycles = 0
        self.qp_failures = 0
        self.events: list[str] = []
        """Changes of the stale state of the on-board source, as text lines."""
        self._was_stale = False
        self._ready = False

    def reset(
        self,
        q: np.ndarray,
        grasp_point: np.ndarray | None = None,
        grasp_rotation: np.ndarray | None = None,
    ) -> None:
        """Start from joints ``q`` holding the object at the grasp pose (default: the tool
        pose at ``q``), at zero force: the command is the tool pose, the guard is anchored
        at the grasp point so a first outlier is caught."""
        robot = self.arm.robot
        q = check_vector("q", q, (robot.nq,))
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q)
        tool = data.oMf[robot.tool_frame_id]
        p_tool, rotation_tool = tool.translation.copy(), tool.rotation.copy()
        point = p_tool if grasp_point is None else np.array(grasp_point, dtype=float)
        rotation = rotation_tool if grasp_rotation is None else np.array(grasp_rotation, float)
        self._p_sent, self._rotation_sent = p_tool.copy(), rotation_tool.copy()
        self._p_arm, self._rotation_arm = p_tool.copy(), rotation_tool.copy()
        self._measured = Measurement(0.0, point, rotation)
        self._target = CommandTarget(p_tool, rotation_tool, self.initial_tangent, False)
        self._force, self._torque = np.zeros(3), np.zeros(3)
        self._qp_ok = True
        self._supervised: tuple[int, str] = (0, "")  # last action and its trigger, sent down
        self.arm.reset_motion()  # the arm starts at rest
        self._arm_follows = True  # the arm's command is the on-board source's (no action)
        self.arm.q_home = self._home_posture  # a stop of the last run held another
        self._posture_held: np.ndarray | None = None
        # The command in force (echoed in telemetry): its stamp, position and orientation.
        self._command_in_force = SentCommand(-self.dt_s, p_tool.copy(), rotation_tool.copy())
        self.guard.anchor(-self.dt_s, point)
        self.stale_cycles = self.qp_failures = 0
        self.events = []
        if self.arm.collision is not None:
            self.arm.collision.reset()
        self._was_stale = False
        self._ready = True

    @property
    def measured(self) -> Measurement:
        """The newest accepted, filtered measurement (time, Pt, grasp orientation)."""
        return self._measured

    def sense(self, sample: SensorSample, q: np.ndarray | None = None) -> SenseResult:
        """Stages 1-2: guard and filter the sample; returns the verdict and the telemetry
        (with the command in force, the force, torque and joints ``q``, for the ground)."""
        rejected = self._accept(sample)
        if rejected is not None:
            return SenseResult(rejected, None)
        return SenseResult(None, self.telemetry(sample, self._measured.p_act, q))

    def _accept(self, sample: SensorSample) -> str | None:
        """Guard and filter the sample; None when accepted, else the guard's reason."""
        if not self._ready:
            raise RuntimeFaultError("OnboardLoop: call reset(q) before the first cycle")
        self._force = _wrench_part("sample.force_n", sample.force_n)
        self._torque = _wrench_part("sample.torque_n_m", sample.torque_n_m)
        rejected = self.guard.check(sample.t_s, sample.p_act)
        if rejected is None:
            p_meas = self.point_filter.update(sample.p_act)
            self._measured = Measurement(sample.t_s, p_meas, sample.rotation_act)
        return rejected

    def telemetry(
        self, sample: SensorSample, p_meas: np.ndarray, q: np.ndarray | None = None
    ) -> Telemetry:
        """The telemetry of a sample whose (filtered) Pt is ``p_meas``."""
        return Telemetry(
            sample.t_s,
            p_meas,
            sample.rotation_act,
            self._command_in_force.stamp_s,
            sample.latched,
            sample.at_end,
            self._command_in_force,
            sample.force_n,
            sample.torque_n_m,
            q,
            self._qp_ok,
            *self._supervised,
        )

    def act(
        self,
        t_s: float,
        q: np.ndarray,
        command: SentCommand | None = None,
        emergency_stop: bool = False,
    ) -> OnboardOutput:
        """Stages 3-6: the arm's command and the joint velocities for this cycle.

        Args:
            t_s: the current time [s].
            q: the measured joint positions (nq,).
            command: the command that came up the link (None: the on-board generator's).
            emergency_stop: the stop button is pressed.
        """
        stale_hold = False
        shared_along: float | None = None
        if command is None:
            stale_hold = self._aim_onboard(t_s)
            p_cmd, rotation_cmd = self._p_sent, self._rotation_sent
            self._command_in_force = SentCommand(t_s, p_cmd, rotation_cmd)
        elif command.along_m is not None:
            p_cmd, rotation_cmd, stale_hold = self._aim_shared(t_s, command.along_m)
            shared_along = self.shared.along_m if self.shared is not None else None
        else:
            p_cmd, rotation_cmd = command.p_cmd, command.rotation_cmd
            self._command_in_force = command
        p_arm, rotation_arm = self._p_arm, self._rotation_arm
        action, event_code, reason = Action.NONE, 0, ""
        if self.supervisor is not None:
            check = SupervisorInput(
                t_s, self._force, self._torque, q, self._qp_ok, t_s, False, True, emergency_stop
            )
            action, events = self.supervisor.check(check)
            if events:
                event_code, reason = CAUSES.index(events[0].cause) + 1, events[0].detail
            if action != Action.NONE or self._supervised[0]:
                why = f"{events[0].cause}: {reason}" if events else self._supervised[1]
                self._supervised = (int(action), why if action != Action.NONE else "")
        if action == Action.NONE:  # the common case, without building the alternatives
            p_goal, rotation_goal = p_cmd, rotation_cmd
        else:
            p_goal, rotation_goal = reaction_target(
                action,
                (p_arm, rotation_arm),
                (self._measured.p_act, self._measured.rotation_act),
                (p_cmd, rotation_cmd),
            )
        if command is None and action is Action.NONE and self._arm_follows:
            # The on-board command moved at most one rate-limit step from the arm's: no
            # second limit to apply.
            self._p_arm, self._rotation_arm = p_cmd, rotation_cmd
        else:
            self._p_arm = step_toward(p_arm, p_goal, self.max_step_m)
            self._rotation_arm = turn_toward(rotation_arm, rotation_goal, self.max_turn_rad)
            self._arm_follows = (
                command is None
                and self._rotation_arm is rotation_cmd
                and bool(np.array_equal(self._p_arm, p_cmd))
            )
        if shared_along is not None and command is not None:
            # Echo the arm's own command (the ground did not send a pose) with the stamp
            # and set point of the ground command it came from.
            self._command_in_force = SentCommand(
                command.stamp_s, self._p_arm.copy(), self._rotation_arm.copy(), shared_along
            )
        release = self._orientation_release(command)
        if release:
            # Position alone: the arm's whole redundancy goes to zero force, and the command
            # orientation is the tool's own. The stop that ends such a relax holds the
            # joints where it began (the posture's target): else the posture, free of the
            # orientation, turns the tool toward home's and twists the object (measured:
            # to the 25 N m torque limit within 1 s).
            if release == OrientationRelease.STOP and self._posture_held is None:
                self._posture_held = q.copy()
                self.arm.q_home = self._posture_held
            result = self.arm.step(q, self._p_arm, None, self.dt_s)
            self._rotation_arm = self.arm.configuration.tool_rotation.copy()
            self._arm_follows = False
        else:
            result = self.arm.step(q, self._p_arm, self._rotation_arm, self.dt_s)
        self._qp_ok = result.success
        if not result.success:
            self.qp_failures += 1
        if self.arm.collision is not None:
            hold = self.arm.collision.observe(result.v)
            if hold is not None:
                self.events.append(f"t={t_s:.3f} s: {hold}")
        return OnboardOutput(
            result.v,
            self._p_arm,
            self._rotation_arm,
            self._target,
            action,
            event_code,
            reason,
            result.success,
            stale_hold,
        )

    def _orientation_release(self, command: SentCommand | None) -> OrientationRelease:
        """The release of the grasp orientation this cycle (a relax with a joint at its
        limit): the on-board supervisor's, else the one the ground's command carries."""
        if self.supervisor is not None:
            return self.supervisor.orientation_release
        if command is not None and command.orientation_release:
            return OrientationRelease(command.orientation_release)
        return OrientationRelease.NONE

    def step(
        self, t_s: float, q: np.ndarray, sample: SensorSample, emergency_stop: bool = False
    ) -> OnboardOutput:
        """One whole cycle with the generator on board: sense, then act."""
        if self.generator is None:
            raise ConfigError(
                "generator", None, "step() needs an on-board generator; use sense() and act()"
            )
        self._accept(sample)  # no telemetry: nobody is on the other side of a link
        return self.act(t_s, q, None, emergency_stop)

    def _aim_shared(self, t_s: float, along_m: float) -> tuple[np.ndarray, np.ndarray, bool]:
        """The local loop's (position, orientation) for the ground's set point ``along_m``;
        while the measurement is stale, the arm's command is held (returns True then)."""
        if self.shared is None:
            raise RuntimeFaultError("a shared-control command came up; no local loop on board")
        if self.guard.stale(t_s):
            self.stale_cycles += 1
            return self._p_arm, self._rotation_arm, True
        self._target = self.shared.target(self._measured, along_m)
        return self._target.p_target, self._target.rotation_target, False

    def _aim_onboard(self, t_s: float) -> bool:
        """Move the on-board generator's command toward its target (rate-limited); it is
        held while the measurement is stale (returns True then)."""
        if self.generator is None:
            raise RuntimeFaultError("no command came up and no generator on board")
        stale = self.guard.stale(t_s)
        if stale != self._was_stale:
            self._was_stale = stale
            state = "measurement stale: command held" if stale else "measurement back"
            self.events.append(f"t={t_s:.3f} s: {state}")
        target = self._target
        if stale:
            self._target = CommandTarget(self._p_sent, self._rotation_sent, target.tangent, False)
            self.stale_cycles += 1
        else:
            self._target = self.generator.target(self._measured)
        self._p_sent = step_toward(self._p_sent, self._target.p_target, self.max_step_m)
        self._rotation_sent = turn_toward(
            self._rotation_sent, self._target.rotation_target, self.max_turn_rad
        )
        return stale


def _wrench_part(name: str, value: object) -> np.ndarray:
    """A force or torque reading as a float (3,) array; NaN is let through (the supervisor
    relaxes on it), a wrong shape or type is a ConfigError naming the field."""
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == (3,):
        return value
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(name, value, "must be a 3-vector of numbers") from None
    if array.shape != (3,):
        raise ConfigError(name, value, f"must have shape (3,), got {array.shape}")
    return array


def predictive_force_loop(
    robot: Robot,
    *,
    target_force_n: float,
    stiffness_n_per_m: float,
    initial_tangent: np.ndarray,
    dt_s: float = 0.001,
    estimator: str = "circle",
    noise_m: float = 0.0,
    max_command_speed_m_per_s: float = 0.25,
    max_command_rate_rad_per_s: float = 1.0,
    supervisor_profile: str | None = "lab-arm",
    solver: str = "daqp",
) -> OnboardLoop:
    """An on-board loop running the predictive-force rule on ``robot``, with defaults.

    Args:
        robot: the arm (``predforce.robots.arm.load_robot`` of a name, URDF or mapping).
        target_force_n: ``|Fd|``, the force wanted along the path [N].
        stiffness_n_per_m: ``fp`` of the arm's force control [N/m].
        initial_tangent: the direction to push before the path is known (3,).
        dt_s: the control period [s].
        estimator: the tangent estimator (``circle``, ``window``, ``displacement``).
        noise_m: the sensor's noise (standard deviation per axis) [m]; widens the guard.
        max_command_speed_m_per_s, max_command_rate_rad_per_s: the command's rate limit.
        supervisor_profile: the supervisor's limits (``lab-arm``, ``space-truss``), or None
            for none.
        solver: the QP back-end (``daqp``, ``osqp``, ``quadprog``, ``proxqp``, ...).
    """
    tangent = check_unit_vector("initial_tangent", initial_tangent)
    limits = None if supervisor_profile is None else supervisor_limits(supervisor_profile)
    generator = PredictiveForceGenerator(
        make_estimator(estimator, initial_tangent=tangent, noise_m=noise_m),
        target_force_n,
        stiffness_n_per_m,
        lead_s=0.0,
        dt_s=dt_s,
    )
    guard = MeasurementGuard.for_sensor(
        noise_m, stale_timeout_s=0.05 if limits is None else limits.stale_timeout_s
    )
    return OnboardLoop(
        ArmController(robot, solver=solver),
        RateLimit(max_command_speed_m_per_s, max_command_rate_rad_per_s),
        dt_s,
        guard,
        PointFilter(dt_s, noise_m),
        generator=generator,
        supervisor=None
        if limits is None
        else SafetySupervisor(limits, robot.q_min, robot.q_max, releases_orientation=True),
        initial_tangent=tangent,
    )
