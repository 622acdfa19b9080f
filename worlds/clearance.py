"""The arm's true clearance from the scene, every cycle (the ``clearance_m`` log column).

The smallest signed distance between the arm's capsules (:mod:`predforce.robots.collision_geometry`)
and the scene, at the TRUE joints ``q`` and the mechanism's TRUE arc length ``s``:

* the satellite bus (the box drawn for the designed path: the bus does not move, the
  model error is in the mechanism),
* the truss members of the moving structure at ``s`` (of the true path, as capsules of
  :data:`TRUSS_MEMBER_RADIUS_M`, the radius the viewer draws), except against the
  grasping capsules (the tool's joint), which hold the handle, and except the handle
  itself: the members through the grasp point (the edge the arm holds; an arm without a
  gripper, as the UR5 here, holds it with its wrist next to it),
* the scenario's fixed bodies,
* and the arm's own non-adjacent pairs.

Negative means penetration (its depth). The base's capsules count too (no joint moves
them, but a fixed body placed through the base is a collision all the same).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from predforce.robots.arm import Robot
from predforce.robots.collision_geometry import arm_collision_model, fit_box
from predforce.robots.collision_scene import CollisionScene
from predforce.robots.obstacles import Obstacle, box_obstacle, capsule_obstacle
from predforce.worlds.satellite import SatelliteGeometry

TRUSS_MEMBER_RADIUS_M: float = 0.005
"""Radius of a truss member [m] (viz/scene.py draws them so)."""


HANDLE_TOLERANCE_M: float = 1e-6
"""A truss member within this of the grasp point at ``s = 0`` is part of the handle [m]."""


def _without_handle(truss: SatelliteGeometry) -> np.ndarray:
    """The truss members (M, 2, 3) at ``s = 0`` less those through the grasp point."""
    members = truss.members
    grasp = truss.path.point(0.0)
    a, b = members[:, 0], members[:, 1]
    along = np.einsum("ij,ij->i", grasp - a, b - a) / np.einsum("ij,ij->i", b - a, b - a)
    nearest = a + np.clip(along, 0.0, 1.0)[:, None] * (b - a)
    return members[np.linalg.norm(nearest - grasp, axis=1) > HANDLE_TOLERANCE_M]


GRASPED_BODY_NAME: str = "truss"
"""Name of the grasped structure's box in the controller's scene (pairs read link-truss)."""


def grasped_body(geometry: SatelliteGeometry, robot: Robot, q_grasp: np.ndarray) -> Obstacle:
    """The grasped structure as the controller may know it: the box around the designed
    truss members at ``s = 0`` less the handle (inflated by the member radius), carried by
    the tool's joint, placed relative to the tool as the design places it relative to the
    handle, from the arm's configuration ``q_grasp`` when the grasp closed.

    The gripper holds the handle rigidly, so the structure moves with the tool: its pose
    follows from the arm's own kinematics, never from the truss's true motion. One box (not
    the members) keeps the controller's pair count at one per arm capsule."""
    members = _without_handle(geometry).reshape(-1, 3)
    box = fit_box(members)
    size = box.size_m + 2.0 * TRUSS_MEMBER_RADIUS_M
    joint = int(robot.model.frames[robot.tool_frame_id].parentJoint)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q_grasp)
    tool = data.oMf[robot.tool_frame_id]
    designed_grasp = pin.SE3(tool.rotation, geometry.path.point(0.0))  # the design's handle
    in_grasp = designed_grasp.inverse() * pin.SE3(box.rotation, box.center_m)
    in_joint = data.oMi[joint].inverse() * tool * in_grasp
    return Obstacle(GRASPED_BODY_NAME, coal.Box(*size), in_joint, joint)


def bus_obstacle(geometry: SatelliteGeometry) -> Obstacle:
    """The satellite bus of ``geometry`` as a box obstacle."""
    return box_obstacle("bus", geometry.bus_center, geometry.bus_size, geometry.bus_rotation)


def _with_carrier(model: pin.Model) -> tuple[pin.Model, int]:
    """A copy of ``model`` with one more joint, on the universe, and its index: the body
    that carries the truss members. Its frame is written into ``data.oMi`` after forward
    kinematics (pinocchio's own product with the joint's motion at ``q = 0`` is not
    bit-exact), and pinocchio places every member in C++ at ``frame * member``, the
    product a per-member update makes."""
    extended = pin.Model(model)
    joint = extended.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "truss_motion")
    return extended, joint


class ClearanceMonitor:
    """The true clearance of the arm: bus, truss at ``s``, fixed bodies, itself.

    Args:
        robot: the arm.
        bus: the designed path's satellite geometry (its bus box), or None for no bus.
        truss: the true path's satellite geometry (its members move with ``s``), or None.
        fixed_bodies: the scenario's other fixed bodies.
    """

    def __init__(
        self,
        robot: Robot,
        bus: SatelliteGeometry | None,
        truss: SatelliteGeometry | None,
        fixed_bodies: Sequence[Obstacle] = (),
    ) -> None:
        self.robot = robot
        fixed = ([] if bus is None else [bus_obstacle(bus)]) + list(fixed_bodies)
        members = np.zeros((0, 2, 3)) if truss is None else _without_handle(truss)
        self._truss = truss if len(members) else None
        model, self._carrier = robot.model, 0
        if self._truss is not None:
            model, self._carrier = _with_carrier(robot.model)
        self._model = model
        self._data = model.createData()
        self._q = pin.neutral(model)  # the arm's joints, then the carrier's (held at 0)
        self._carried_at: tuple[float, pin.SE3] | None = None  # (s, the truss's motion)
        capsules = [capsule_obstacle("", a, b, TRUSS_MEMBER_RADIUS_M) for a, b in members]
        carried = [
            Obstacle(f"truss{i}", capsule.shape, capsule.placement, self._carrier)
            for i, capsule in enumerate(capsules)
        ]
        scene_obstacles = fixed + carried
        arm = arm_collision_model(robot)
        # The base's capsules are not paired with the members: as when the members were
        # bodies of the world, which the scene's pair rule does not pair with the base.
        capsules_of_arm = arm.geometry_model.geometryObjects
        on_base = {i for i, o in enumerate(capsules_of_arm) if o.parentJoint == 0}
        exempt = {len(fixed) + i: arm.grasping | on_base for i in range(len(carried))}
        self.scene = CollisionScene(
            robot, scene_obstacles, exempt=exempt, fixed_links=True, arm=arm, model=model
        )

    def clearance(self, q: np.ndarray, s_m: float) -> tuple[float, str]:
        """(smallest signed distance [m], the pair's name) at joints ``q`` and arc length
        ``s_m``; (inf, "") when nothing is checked."""
        q_all = self._q
        q_all[: q.shape[0]] = q
        pin.forwardKinematics(self._model, self._data, q_all)
        if self._truss is not None:
            if self._carried_at is None or self._carried_at[0] != s_m:  # at rest: as it was
                self._carried_at = (s_m, pin.SE3(*self._truss.path.rigid_transform(s_m)))
            self._data.oMi[self._carrier] = self._carried_at[1]
        scene = self.scene
        if not scene.count:
            return float("inf"), ""
        if math.isfinite(sum(q.tolist())):
            distance, pair = scene.clearance(self._data)
        else:  # NaN joints: every pair, the first NaN (coal answers some pairs with 0)
            distances = scene.update(self._data)
            pair = int(np.argmin(distances))
            distance = float(distances[pair])
        return distance, scene.pair_names[pair]
