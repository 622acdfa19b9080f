"""The arm's own low-level control in the MuJoCo world: what makes ``fp`` real.

The on-board loop's QP returns joint velocities ``v``; integrated, they are the arm's
reference joints ``q_ref`` and its tool pose ``(Pc, Rc) = FK(q_ref)``, as in the
kinematic world. Below that, the arm runs at the control rate on its encoders ``(q, qd)``
and its own model (the controller's Pinocchio model, the same URDF as the scene):

* torque-controlled arms (the Panda; the default for every arm): a Cartesian impedance of
  stiffness ``fp`` (and ``k_rot``) around ``(Pc, Rc)``, damped relative to the
  reference's velocity ``(xd_ref, w_ref)`` (the rate of ``(Pc, Rc)``, low-passed over
  ``reference_filter_s``: the QP's solution may jump in the joint space), plus the
  model's gravity and Coriolis torques, the URDF's joint damping and friction, and a
  null-space posture term toward ``q_ref``:

      tau = J^T [fp (Pc - x) + d (xd_ref - xd) ;  k_rot log(Rc R^T) + d_r (w_ref - w)]
            + nle(q, qd) + D qd + f tanh(qd / 0.01 rad/s)
            + N (k_n (q_ref - q) - d_n qd),        N = I - J^T (J J^T)^-1 J

* velocity-controlled arms (UR, xArm in reality): an admittance of stiffness ``fp``
  around ``Pc`` driven by the measured wrench ``F``: the reference offset ``delta`` obeys
  ``D_a delta' + fp delta = -F``, so at rest ``F = fp (Pc - x_ref)``; the joints' velocity
  servos (MuJoCo velocity actuators, ``k_v (qd_ref - qd)``, with the model's gravity
  torques as feed-forward) track ``x_ref = Pc + delta`` and the orientation likewise:

      qd_ref = v + J^+ [k_p (x_ref - x) ; k_p log(R_ref R^T)]

  acceleration-limited (a velocity-controlled arm's speed command is). There is no
  feed-through of ``delta'``: against the welded mechanism the servo is stiff, and a
  force-proportional velocity command oscillated at the control rate. The servo's
  stiffness adds in series with ``fp``; the admittance completes the sliding mast at a
  slow command but does not settle at the default one (README, The MuJoCo world).

:meth:`ArmServo.command` returns the actuators' controls and the feed-forward torques.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from predforce.robots.arm import Robot

ARM_CONTROLS = ("impedance", "admittance")
DEFAULT_ARM_CONTROL = "impedance"
"""The arm's control in the MuJoCo world for every arm. The Panda is torque-controlled;
the UR and xArm arms are velocity-controlled in reality, but the admittance does not yet
settle against the welded mechanism at the default command speed (README: The MuJoCo
world), so their impedance figures here are optimistic."""

NULL_SPACE_INERTIA_KG_M2 = 0.1
"""The joint inertia the null-space posture term's damping is matched to [kg m^2]."""
FRICTION_VELOCITY_RAD_PER_S = 0.01
"""Joint speed over which the compensation of the URDF's Coulomb friction reaches its
full value (a smooth sign) [rad/s]."""

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class Gains:
    """The low-level gains.

    Attributes:
        stiffness_n_per_m: ``fp`` [N/m].
        rotational_stiffness_n_m_per_rad: ``k_rot`` [N m/rad].
        damping_ratio: of the impedance's and the admittance's damping (1: critical).
        effective_mass_kg: the mass the impedance damping is matched to [kg].
        effective_inertia_kg_m2: the rotational one [kg m^2].
        null_stiffness_n_m_per_rad: ``k_n`` [N m/rad].
        servo_gain_n_m_s_per_rad: ``k_v`` of the velocity servos [N m s/rad].
        tracking_gain_per_s: ``k_p`` of the servo's pose tracking [1/s].
        admittance_time_constant_s: ``D_a / fp`` [s].
        servo_acceleration_rad_per_s2: the velocity servos' reference changes by at most
            this per second (a velocity-controlled arm's acceleration limit) [rad/s^2].
        reference_filter_s: time constant of the low-pass on the reference's velocity the
            impedance damps against [s] (the QP's solution may jump in joint space).
    """

    stiffness_n_per_m: float
    rotational_stiffness_n_m_per_rad: float
    damping_ratio: float = 1.0
    effective_mass_kg: float = 2.0
    effective_inertia_kg_m2: float = 0.02
    null_stiffness_n_m_per_rad: float = 10.0
    servo_gain_n_m_s_per_rad: float = 100.0
    tracking_gain_per_s: float = 100.0
    admittance_time_constant_s: float = 0.1
    reference_filter_s: float = 0.005
    servo_acceleration_rad_per_s2: float = 2.0


class ArmServo:
    """The arm's low-level controller (module doc): joint torques from the encoders.

    Args:
        robot: the controller's model of the arm.
        gains: the gains.
        mode: ``impedance`` or ``admittance``.
    """

    def __init__(self, robot: Robot, gains: Gains, mode: str) -> None:
        self.robot = robot
        self.gains = gains
        self.mode = mode
        self._model = robot.model
        self._data = robot.model.createData()
        self._fid = robot.tool_frame_id
        fp, k_rot = gains.stiffness_n_per_m, gains.rotational_stiffness_n_m_per_rad
        zeta = gains.damping_ratio
        self._d_lin = 2.0 * zeta * math.sqrt(fp * gains.effective_mass_kg)
        self._d_ang = 2.0 * zeta * math.sqrt(k_rot * gains.effective_inertia_kg_m2)
        self._d_null = 2.0 * zeta * math.sqrt(
            gains.null_stiffness_n_m_per_rad * NULL_SPACE_INERTIA_KG_M2
        )
        self._joint_friction = bool(np.any(robot.model.damping) or np.any(robot.model.friction))
        self._p_ref_last: np.ndarray | None = None
        self._qd_ref = np.zeros(robot.model.nv)
        self._ref_twist = np.zeros(6)
        self._rotation_ref_last = np.eye(3)
        self.offset_m = np.zeros(3)
        """The admittance's reference offset ``delta`` [m]."""
        self.offset_rad = np.zeros(3)
        """The admittance's rotational offset (rotation vector, world) [rad]."""

    def command(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        q_ref: np.ndarray,
        v: np.ndarray,
        p_ref: np.ndarray,
        rotation_ref: np.ndarray,
        force_n: np.ndarray,
        torque_n_m: np.ndarray,
        dt_s: float,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(the actuators' controls, feed-forward joint torques or None) for one control
        period ``dt_s``: torques (impedance) or joint velocities (admittance).

        Args:
            q, qd: the encoders' joint positions and velocities.
            q_ref, v: the reference joints and the QP's joint velocities.
            p_ref, rotation_ref: the tool reference ``(Pc, Rc) = FK(q_ref)``.
            force_n, torque_n_m: the measured wrench the tool applies (admittance only).
            dt_s: the control period [s].
        """
        model, data = self._model, self._data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, self._fid)
        J = pin.getFrameJacobian(model, data, self._fid, _LWA)
        tool = data.oMf[self._fid]
        x, rotation = tool.translation, tool.rotation
        if self._p_ref_last is None:  # the first period: the reference at rest
            self._p_ref_last, self._rotation_ref_last = p_ref, rotation_ref
        if self.mode == "impedance":
            return self._impedance(q, qd, q_ref, J, x, rotation, p_ref, rotation_ref, dt_s), None
        qd_ref = self._admittance(v, J, x, rotation, p_ref, rotation_ref,
                                  force_n, torque_n_m, dt_s)  # fmt: skip
        return qd_ref, pin.computeGeneralizedGravity(model, data, q)

    def _impedance(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        q_ref: np.ndarray,
        J: np.ndarray,
        x: np.ndarray,
        rotation: np.ndarray,
        p_ref: np.ndarray,
        rotation_ref: np.ndarray,
        dt_s: float,
    ) -> np.ndarray:
        g = self.gains
        rate = np.empty(6)
        rate[:3] = (p_ref - self._p_ref_last) / dt_s
        rate[3:] = pin.log3(rotation_ref @ self._rotation_ref_last.T) / dt_s
        self._p_ref_last, self._rotation_ref_last = p_ref, rotation_ref
        alpha = dt_s / (dt_s + g.reference_filter_s)
        self._ref_twist += alpha * (rate - self._ref_twist)
        velocity_error = self._ref_twist - J @ qd
        wrench = np.empty(6)
        wrench[:3] = g.stiffness_n_per_m * (p_ref - x) + self._d_lin * velocity_error[:3]
        wrench[3:] = (
            g.rotational_stiffness_n_m_per_rad * pin.log3(rotation_ref @ rotation.T)
            + self._d_ang * velocity_error[3:]
        )
        tau = J.T @ wrench + pin.nonLinearEffects(self._model, self._data, q, qd)
        if self._joint_friction:  # the URDF's joint damping and friction, compensated
            tau += self._model.damping * qd + self._model.friction * np.tanh(
                qd / FRICTION_VELOCITY_RAD_PER_S
            )
        if J.shape[1] > 6:
            posture = g.null_stiffness_n_m_per_rad * (q_ref - q) - self._d_null * qd
            JJt = J @ J.T + 1e-6 * np.eye(6)
            tau += posture - J.T @ np.linalg.solve(JJt, J @ posture)
        return tau

    def _admittance(
        self,
        v: np.ndarray,
        J: np.ndarray,
        x: np.ndarray,
        rotation: np.ndarray,
        p_ref: np.ndarray,
        rotation_ref: np.ndarray,
        force_n: np.ndarray,
        torque_n_m: np.ndarray,
        dt_s: float,
    ) -> np.ndarray:
        g = self.gains
        tau_a = g.admittance_time_constant_s
        fp, k_rot = g.stiffness_n_per_m, g.rotational_stiffness_n_m_per_rad
        rate_m = (-force_n / fp - self.offset_m) / tau_a
        rate_rad = (-torque_n_m / k_rot - self.offset_rad) / tau_a if k_rot > 0 else np.zeros(3)
        self.offset_m = self.offset_m + rate_m * dt_s
        self.offset_rad = self.offset_rad + rate_rad * dt_s
        twist = np.empty(6)
        twist[:3] = g.tracking_gain_per_s * (p_ref + self.offset_m - x)
        rotation_target = pin.exp3(self.offset_rad) @ rotation_ref
        twist[3:] = g.tracking_gain_per_s * pin.log3(rotation_target @ rotation.T)
        qd_ref = v + np.linalg.lstsq(J, twist, rcond=1e-4)[0]
        step = g.servo_acceleration_rad_per_s2 * dt_s
        self._qd_ref = self._qd_ref + np.clip(qd_ref - self._qd_ref, -step, step)
        return self._qd_ref
