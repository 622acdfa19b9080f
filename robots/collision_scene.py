"""The arm's capsules with the bodies around it, and the distances of every pair that counts.

One ``pin.GeometryModel`` holds the arm's capsules (:mod:`predforce.robots.collision_geometry`)
and the obstacles (attached to the universe, or carried by an arm joint: a grasped
structure moves with the tool); its collision pairs are the arm's self pairs and every
capsule that moves relative to an obstacle against it (less the exempt ones: the grasping
capsules against the structure they hold). :meth:`CollisionScene.update` places the
capsules from the joint placements of a ``pin.Data`` that forward kinematics has filled
and computes every pair's signed distance with coal (negative: penetration depth).

Both the controller (the velocity-damper rows) and the simulated world (the logged
clearance) use it. The world's truss members move every cycle: they ride on a joint of
their own that the world adds to a copy of the arm's model (``model``), so one joint
placement moves them all and pinocchio places them in C++ (:mod:`predforce.worlds.clearance`).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence

import numpy as np
import pinocchio as pin

from predforce.robots.arm import Robot
from predforce.robots.collision_geometry import ArmCollisionModel, arm_collision_model
from predforce.robots.obstacles import Obstacle


class CollisionScene:
    """The arm and its obstacles; pair distances at the last :meth:`update`.

    Args:
        robot: the arm.
        obstacles: bodies fixed in the world (or moved with :meth:`move_obstacle`).
        self_collision: check the arm's own non-adjacent pairs too.
        exempt: per obstacle index, the arm capsule indices not checked against it.
        fixed_links: also pair capsules on the universe (the base) with obstacles; no
            joint moves them, so a controller leaves them out, a clearance check keeps them.
        arm: the arm's collision model (default :func:`arm_collision_model`).
        model: the kinematic model whose joints carry the bodies (default the arm's): the
            arm's model, extended with joints of its own that carry moving obstacles; the
            ``data`` given to :meth:`update` and :meth:`clearance` is of this model.
    """

    def __init__(
        self,
        robot: Robot,
        obstacles: Sequence[Obstacle] = (),
        *,
        self_collision: bool = True,
        exempt: Mapping[int, Collection[int]] | None = None,
        fixed_links: bool = False,
        arm: ArmCollisionModel | None = None,
        model: pin.Model | None = None,
    ) -> None:
        self.robot = robot
        self.model = robot.model if model is None else model
        self.arm = arm if arm is not None else arm_collision_model(robot)
        self.obstacles = tuple(obstacles)
        geometry = self.arm.copy()
        n_arm = self.arm.count
        for obstacle in self.obstacles:
            geometry.addGeometryObject(
                pin.GeometryObject(
                    f"obstacle_{obstacle.name}",
                    obstacle.joint,
                    0,
                    obstacle.placement,
                    obstacle.shape,
                )
            )
        pairs = list(self.arm.self_pairs) if self_collision else []
        exempt = exempt or {}
        joints = [int(o.parentJoint) for o in geometry.geometryObjects]
        for k, obstacle in enumerate(self.obstacles):
            skip = set(exempt.get(k, ()))
            pairs += [
                (i, n_arm + k)
                for i in range(n_arm)
                if i not in skip
                and joints[i] != obstacle.joint  # a carried body and its carrier: rigid
                and (fixed_links or joints[i] != 0 or obstacle.joint != 0)
            ]
        for i, j in pairs:
            geometry.addCollisionPair(pin.CollisionPair(i, j))
        self.geometry_model = geometry
        self.geometry_data = pin.GeometryData(geometry)
        for request in self.geometry_data.distanceRequests:
            request.enable_signed_distance = True
        self.pairs: tuple[tuple[int, int], ...] = tuple(pairs)
        self.pair_obstacles = np.array(
            [j - n_arm if j >= n_arm else -1 for _, j in pairs], dtype=np.intp
        )
        """The obstacle index of each pair (-1: a self pair)."""
        self.pair_joints = np.array(
            [(joints[i], joints[j]) for i, j in pairs], dtype=np.intp
        ).reshape(-1, 2)
        names = list(self.arm.link_names) + [o.name for o in self.obstacles]
        self.pair_names: tuple[str, ...] = tuple(f"{names[i]}-{names[j]}" for i, j in pairs)
        self._distances_m = np.full(len(pairs), np.inf)
        self._distances_read = True
        # Wrappers of the results, taken once: reading them is then ~0.1 us a pair.
        self._results = list(self.geometry_data.distanceResults)
        self._n_arm = n_arm

    @property
    def count(self) -> int:
        """Number of pairs."""
        return len(self.pairs)

    def move_obstacle(self, index: int, placement: pin.SE3) -> None:
        """Place obstacle ``index`` at ``placement`` from the next :meth:`update` on."""
        self.geometry_model.geometryObjects[self._n_arm + index].placement = placement

    def update(self, data: pin.Data) -> np.ndarray:
        """Every pair's signed distance [m] (P,) at the joint placements ``data.oMi``.

        ``data`` must hold forward kinematics of the arm (``pin.forwardKinematics`` or
        ``pin.computeJointJacobians``) at the configuration of interest.
        """
        pin.updateGeometryPlacements(self.model, data, self.geometry_model, self.geometry_data)
        if self.pairs:
            pin.computeDistances(self.geometry_model, self.geometry_data)
            self._distances_read = False
        return self.distances_m

    @property
    def distances_m(self) -> np.ndarray:
        """Every pair's signed distance [m] (P,) at the last :meth:`update` or
        :meth:`clearance` (read from coal's results when first asked for)."""
        if not self._distances_read:
            self._distances_m[:] = [result.min_distance for result in self._results]
            self._distances_read = True
        return self._distances_m

    def witness(self, pair: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(nearest point on the first body, on the second, unit normal from the first to
        the second) of ``pair`` at the last :meth:`update`, in the world [m]."""
        result = self._results[pair]
        return (
            np.array(result.getNearestPoint1()),
            np.array(result.getNearestPoint2()),
            np.array(result.normal),
        )

    def fill_witnesses(self, pairs: np.ndarray, points: np.ndarray, normals: np.ndarray) -> None:
        """:meth:`witness` of ``k`` pairs into arrays (the hot path's form): ``points[i]``
        and ``points[k + i]`` the nearest points of pair ``pairs[i]`` on its first and
        second body, ``normals[i]`` its normal, each in the first 3 columns [m]."""
        k, results = len(pairs), self._results
        for row, pair in enumerate(pairs):
            result = results[pair]
            points[row, :3] = result.getNearestPoint1()
            points[k + row, :3] = result.getNearestPoint2()
            normals[row, :3] = result.normal

    def clearance(self, data: pin.Data) -> tuple[float, int]:
        """(smallest distance [m], its pair index: the first of equals) at the joint
        placements ``data.oMi``, which must be finite; (inf, -1) without pairs.

        Reads the nearest pair's result only (pinocchio finds it while it computes them
        all; reading every result costs 0.1 us a pair); :attr:`distances_m` reads the rest
        when asked. At non-finite placements use :meth:`update`: coal answers some pairs
        with 0 there and pinocchio's search passes over the NaN ones."""
        if not self.pairs:
            return float("inf"), -1
        pin.updateGeometryPlacements(self.model, data, self.geometry_model, self.geometry_data)
        pair = pin.computeDistances(self.geometry_model, self.geometry_data)
        self._distances_read = False
        return self._results[pair].min_distance, pair
