"""The MuJoCo world: a dynamic arm grasping the truss mechanism, with real sensors.

Per control cycle ``dt_s`` (docs/method.md 5.5):

* :meth:`MujocoWorld.measure`: the encoders give ``q``; Pt and the grasp orientation are
  the tool frame's forward kinematics on the controller's model, through the point
  sensor (noise, faults); the force and torque are the wrist sensor's
  (:mod:`~predforce.worlds.mujoco.wrist_sensor`) of the last step;
* :meth:`MujocoWorld.step`: the QP's joint velocities move the arm's reference joints
  ``q_ref`` (their tool pose is Pc, logged as ``pc_*``);
* :meth:`MujocoWorld.advance`: the arm's low-level control
  (:mod:`~predforce.worlds.mujoco.arm_control`) sets the actuators, held over
  ``substeps`` physics steps; the latches update; the truth (``s`` from the mechanism's
  joints) is read back.

``q`` is the reference joints the QP works on (the controller's side, as in the
kinematic world); ``q_measured`` is the encoders'.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin

from predforce.control.onboard import SensorSample
from predforce.robots.arm import Robot
from predforce.worlds.clearance import ClearanceMonitor
from predforce.worlds.mujoco.arm_control import ArmServo
from predforce.worlds.mujoco.latch import LatchSequence
from predforce.worlds.mujoco.mechanism import Mechanism
from predforce.worlds.mujoco.scene import Scene
from predforce.worlds.mujoco.wrist_sensor import WristSensor
from predforce.worlds.sensor import PointSensor
from predforce.worlds.truss import PlantState


class MujocoWorld:
    """The arm, its low-level control, the grasp and the mechanism in MuJoCo.

    Args:
        robot: the controller's model of the arm.
        scene: the compiled scene.
        mechanism: the truss mechanism (its path is the true path).
        servo: the arm's low-level control.
        wrist: the wrist force/torque sensor.
        sensor: the point-of-action sensor (noise and faults on the FK point).
        q0: the arm's joints at the start.
        grasp_rotation: the grasp orientation at ``s = 0``.
        substeps: physics steps per control cycle.
        latch_release_force_n: the latch release force of a compound [N].
        clearance: the monitor of the arm's true clearance (at the encoders' joints and the
            mechanism's ``s``), or None (then ``clearance_m`` stays NaN).
    """

    name = "mujoco"

    def __init__(
        self,
        robot: Robot,
        scene: Scene,
        mechanism: Mechanism,
        servo: ArmServo,
        wrist: WristSensor,
        sensor: PointSensor,
        q0: np.ndarray,
        grasp_rotation: np.ndarray,
        substeps: int,
        latch_release_force_n: float,
        clearance: ClearanceMonitor | None = None,
    ) -> None:
        self.robot = robot
        self.scene = scene
        self.mechanism = mechanism
        self.path = mechanism.path
        self.servo = servo
        self.wrist = wrist
        self.sensor = sensor
        self.grasp_rotation = grasp_rotation
        self.substeps = substeps
        self.model = scene.model
        self.data = mujoco.MjData(scene.model)
        self.data.qpos[scene.arm_qpos] = q0
        self.latches = LatchSequence(
            mechanism, scene.locks, scene.lead_qpos, scene.lead_dof, latch_release_force_n
        )
        self.latches.start(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        self._pin_data = robot.model.createData()
        self.q = q0.copy()
        self._v = np.zeros(robot.model.nv)
        self.force_n = np.zeros(3)
        self.torque_n_m = np.zeros(3)
        self.p_tool, self.rotation_tool = self._fk(self.q)
        self._p_meas, self._rotation_meas = self.p_tool.copy(), self.rotation_tool.copy()
        self.state = self._read_state(0.0, 0.0)
        self.clearance = clearance
        self.clearance_m = float("nan")
        """The arm's smallest distance from the scene or itself after the last step [m]."""
        self.clearance_pair = ""
        """The pair that gave it (``link-body``)."""
        self._update_clearance()

    @property
    def q_measured(self) -> np.ndarray:
        """The encoders' joint positions (a copy)."""
        return self.data.qpos[self.scene.arm_qpos].copy()

    @property
    def q_drawn(self) -> np.ndarray:
        """The joints a viewer draws: the encoders' (where the dynamic arm is)."""
        return self.q_measured

    def _fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        data = self._pin_data
        pin.framesForwardKinematics(self.robot.model, data, q)
        tool = data.oMf[self.robot.tool_frame_id]
        return tool.translation.copy(), tool.rotation.copy()

    def grasp_rotation_now(self) -> np.ndarray:
        """The grasp orientation the structure imposes now (truth)."""
        return self.state.rotation @ self.grasp_rotation

    def measure(self, t_s: float) -> SensorSample:
        """The sensors' sample at ``t_s``: Pt and orientation from the encoders' FK, the
        wrist wrench of the last step, the latch and end switches."""
        t_meas_s, p_raw = self.sensor.read(t_s, self._p_meas)
        state = self.state
        return SensorSample(
            t_meas_s,
            p_raw,
            self._rotation_meas,
            self.force_n,
            self.torque_n_m,
            state.latched,
            state.at_end,
        )

    def step(self, v: np.ndarray, dt_s: float) -> None:
        """The reference joints move by the QP's ``v``; their tool pose is the new Pc."""
        self._v = v
        self.q = pin.integrate(self.robot.model, self.q, v * dt_s)
        self.p_tool, self.rotation_tool = self._fk(self.q)

    def advance(self, dt_s: float) -> None:
        """One control period of physics: the servo's torques over the substeps."""
        model, data, scene = self.model, self.data, self.scene
        s_before = self.state.s_m
        q = data.qpos[scene.arm_qpos]
        qd = data.qvel[scene.arm_dof]
        ctrl, feed_forward = self.servo.command(
            q, qd, self.q, self._v, self.p_tool, self.rotation_tool,
            self.force_n, self.torque_n_m, dt_s,
        )  # fmt: skip
        data.ctrl[:] = ctrl
        if feed_forward is not None:
            data.qfrc_applied[scene.arm_dof] = feed_forward
        for _ in range(self.substeps):
            mujoco.mj_step(model, data)
        self.latches.update(model, data)
        self._p_meas, self._rotation_meas = self._fk(data.qpos[scene.arm_qpos])
        self.force_n, self.torque_n_m = self.wrist.read(data, self._p_meas)
        self.state = self._read_state(s_before, dt_s)
        self._update_clearance()

    def _update_clearance(self) -> None:
        """The true clearance at the encoders' joints and the mechanism's arc length."""
        if self.clearance is not None:
            self.clearance_m, self.clearance_pair = self.clearance.clearance(
                self.data.qpos[self.scene.arm_qpos], self.state.s_m
            )

    def _read_state(self, s_before: float, dt_s: float) -> PlantState:
        """The mechanism's truth: ``s`` from its lead joints, the point on the true path
        (its generalized and normal forces are the wrist reading's, on the true tangent)."""
        leads = self.data.qpos[self.scene.lead_qpos]
        length = self.path.length_m
        s = min(max(self.mechanism.s_of(leads), 0.0), length)
        tangent = self.path.tangent(s)
        force = self.force_n
        along = float(force @ tangent)
        normal = force - along * tangent
        return PlantState(
            s_m=s,
            point=self.path.point(s),
            tangent=tangent,
            rotation=self.path.rotation(s),
            speed_m_per_s=(s - s_before) / dt_s if dt_s > 0 else 0.0,
            generalized_force_n=along,
            normal_force_n=math.sqrt(float(normal @ normal)),
            latched=self.latches.latched,
            at_end=s >= length - 1e-4,
        )
