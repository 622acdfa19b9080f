"""The kinematic world: an ideal arm, the truss plant it pushes, and the sensors.

The arm is a joint-velocity source (``q`` integrates the commanded ``v`` exactly); its
tool position is the command position Pc in force. The grasp is a spring of stiffness
``fp`` (and ``k_rot`` in rotation) between the tool and the point of action Pt, which the
truss plant moves along its true path under the force. The sensors report Pt (with the
sensor's noise and faults), the grasp orientation, the force and torque applied over the
last cycle, and the latch and end-stop switches. The plant's state is the world's truth:
for metrics and checks, never for the controller.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from predforce.control.onboard import SensorSample
from predforce.robots.arm import Robot
from predforce.worlds.clearance import ClearanceMonitor
from predforce.worlds.sensor import PointSensor
from predforce.worlds.truss import PlantState, TrussPlant


class KinematicWorld:
    """The arm, the grasp spring and the truss plant, one cycle at a time.

    Args:
        robot: the arm.
        plant: the truss plant on its true path.
        sensor: the point-of-action sensor (noise and faults).
        q0: the arm's joints at the start (the tool at the path's start).
        grasp_rotation: the grasp orientation at ``s = 0`` (the tool's, at zero torque).
        stiffness_n_per_m: ``fp`` of the grasp spring [N/m].
        rotational_stiffness_n_m_per_rad: ``k_rot`` of the grasp spring [N m/rad].
        clearance: the monitor of the arm's true clearance from the scene, or None (then
            ``clearance_m`` stays NaN).
    """

    name = "kinematic"

    def __init__(
        self,
        robot: Robot,
        plant: TrussPlant,
        sensor: PointSensor,
        q0: np.ndarray,
        grasp_rotation: np.ndarray,
        stiffness_n_per_m: float,
        rotational_stiffness_n_m_per_rad: float,
        clearance: ClearanceMonitor | None = None,
    ) -> None:
        self.robot = robot
        self.plant = plant
        self.sensor = sensor
        self.grasp_rotation = grasp_rotation
        self.stiffness_n_per_m = stiffness_n_per_m
        self.rotational_stiffness = rotational_stiffness_n_m_per_rad
        self._data = robot.model.createData()
        self.q = q0.copy()
        self.force_n = np.zeros(3)
        self.torque_n_m = np.zeros(3)
        self.state: PlantState = plant.state
        self._grasp_now = self.state.rotation @ grasp_rotation
        tool = self._tool()
        self.p_tool, self.rotation_tool = tool.translation.copy(), tool.rotation.copy()
        self.clearance = clearance
        self.clearance_m = float("nan")
        """The arm's smallest distance from the scene or itself after the last step [m]."""
        self.clearance_pair = ""
        """The pair that gave it (``link-body``)."""
        self._update_clearance()

    def _tool(self) -> pin.SE3:
        """The tool's placement at ``q`` (the tool frame alone: the other frames unused)."""
        pin.forwardKinematics(self.robot.model, self._data, self.q)
        return pin.updateFramePlacement(self.robot.model, self._data, self.robot.tool_frame_id)

    @property
    def q_drawn(self) -> np.ndarray:
        """The joints a viewer draws: the ideal arm is where it is commanded."""
        return self.q

    def grasp_rotation_now(self) -> np.ndarray:
        """The grasp orientation the structure imposes now (truth)."""
        return self.state.rotation @ self.grasp_rotation

    def measure(self, t_s: float) -> SensorSample:
        """The sensors' sample at ``t_s`` (Pt through the sensor model)."""
        self.state = state = self.plant.state
        # The grasp orientation now: sensed here, and the grasp spring's rest in step().
        self._grasp_now = state.rotation @ self.grasp_rotation
        t_meas_s, p_raw = self.sensor.read(t_s, state.point)
        return SensorSample(
            t_meas_s,
            p_raw,
            self._grasp_now,
            self.force_n,
            self.torque_n_m,
            state.latched,
            state.at_end,
        )

    def step(self, v: np.ndarray, dt_s: float) -> None:
        """Move the arm by ``v`` over the cycle; the grasp spring's force drives the plant."""
        self.q = pin.integrate(self.robot.model, self.q, v * dt_s)
        tool = self._tool()
        self.p_tool, self.rotation_tool = tool.translation, tool.rotation
        state = self.state
        self._update_clearance()
        self.force_n = self.stiffness_n_per_m * (self.p_tool - state.point)
        self.torque_n_m = self.rotational_stiffness * pin.log3(tool.rotation @ self._grasp_now.T)

    def _update_clearance(self) -> None:
        """The true clearance at the arm's joints and the structure's arc length now."""
        if self.clearance is not None:
            self.clearance_m, self.clearance_pair = self.clearance.clearance(self.q, self.state.s_m)

    def advance(self, dt_s: float) -> None:
        """The plant moves under the cycle's force and torque."""
        self.plant.step(self.force_n, self.torque_n_m, dt_s)
