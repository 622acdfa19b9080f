"""Collision avoidance as QP rows: the velocity damper on the nearest pairs.

For a pair of bodies a (on the arm) and b (on the arm, or a fixed obstacle: ``J_b = 0``) at
signed distance ``d`` with nearest points ``p_a``, ``p_b`` and unit normal ``n`` from a to
b, the distance changes at ``d' = n^T (J_b(p_b) - J_a(p_a)) v``. Within the influence
distance ``d_i`` the damper bounds how fast the pair may close:

.. math::  n^\\top (J_a(p_a) - J_b(p_b))\\, v \\le \\xi \\frac{d - d_s}{d_i - d_s}

so the closing speed falls to zero at the security margin ``d_s``. Inside the margin (a
start that is already too close, a disturbance) the row asks no more than "no closer"
(``h = 0``), never a push apart: the arm holds a grasp, and a push would pull the tool off
it (measured: a start 43 mm deep, pushed out at the damper's rate, drew 46 N instead of
10). With every ``h >= 0``, ``v = 0`` satisfies every row, so the rows alone never make
the QP infeasible. ``J(p)`` is the point Jacobian ``J_lin - [p - o]_x J_ang`` of the
body's joint (origin ``o``), in world axes; the rows are built from the WORLD-frame joint
Jacobians that the controller's kinematics already holds (``data.J``).

The row count is fixed (``max_rows``, the nearest pairs within ``d_i``; the rest padded as
``G = 0, h = 1``), so a back-end sets up once. Defaults, measured on the Panda unfolding a
hinged panel under a boom (experiments/study_collision.py, docs/method.md "Collision
avoidance"): ``d_i = 0.04 m``, ``d_s = 0.005 m``, ``xi = 1 m/s``. A gentler damper (0.05 m,
0.5 m/s) slows a supervisor's RELAX next to the bus (the default start has link6 9.3 mm
from it: the force fell 0.40 N a cycle instead of the rate limit's 0.5); a stiffer one
(0.03 m, 1 m/s) lets a 1 m/s approach overshoot the 5 mm margin to 1.2 mm.

A fixed body the arm is already inside at the first cycle is drawn through the arm: none
of its pairs gets a row that run (rows against a scene that cannot be right would freeze
the task), and an event says so; a self pair inside at the start gets rows once it is out
past ``d_s``. A body the arm carries (the grasped structure, a box around what the tool
holds) is the controller's own conservative model: a pair inside it at the start keeps its
row, "no closer" (``h = 0``), so the link never goes deeper (measured: a Panda whose link2
started 13 mm inside the box, 3.7 mm from the true members, went 2.5 mm into them without
the truss's rows).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from predforce.errors import ConfigError, check_number
from predforce.robots.arm import Robot
from predforce.robots.collision_scene import CollisionScene
from predforce.robots.obstacles import Obstacle

INFLUENCE_DISTANCE_M: float = 0.04
"""``d_i``: pairs farther apart than this give no row [m]."""
SECURITY_MARGIN_M: float = 0.005
"""``d_s``: the distance at which a pair may close no further [m]."""
DAMPER_GAIN_M_PER_S: float = 1.0
"""``xi``: closing speed allowed at ``d_i`` (falling linearly to 0 at ``d_s``) [m/s]."""
MAX_ROWS: int = 8
"""Rows per cycle: the nearest pairs within ``d_i``."""
BINDING_TOLERANCE_M_PER_S: float = 1e-4
"""A row counts as binding when ``G v`` is this close to ``h`` [m/s]."""
HOLD_BAND_M: float = 0.005
"""A binding row of a pair closer than ``d_s`` plus this holds the arm back [m]."""
HOLD_RELEASE_CYCLES: int = 100
"""A hold ends after this many cycles without one (one event per hold)."""


class CollisionConstraint:
    """The damper rows of the arm against itself and fixed obstacles, ``max_rows`` a cycle.

    Args:
        robot: the arm.
        obstacles: fixed bodies in the world (the satellite bus, a scenario's fixed bodies).
        self_collision: rows for the arm's own non-adjacent pairs too.
        influence_distance_m: ``d_i`` > ``d_s``.
        security_margin_m: ``d_s`` >= 0.
        gain_m_per_s: ``xi`` > 0.
        max_rows: ``M`` >= 1.

    Raises:
        ConfigError: for a bad parameter.
    """

    def __init__(
        self,
        robot: Robot,
        obstacles: Sequence[Obstacle] = (),
        *,
        self_collision: bool = True,
        influence_distance_m: float = INFLUENCE_DISTANCE_M,
        security_margin_m: float = SECURITY_MARGIN_M,
        gain_m_per_s: float = DAMPER_GAIN_M_PER_S,
        max_rows: int = MAX_ROWS,
    ) -> None:
        self.influence_m = check_number("influence_distance_m", influence_distance_m, positive=True)
        self.security_m = check_number("security_margin_m", security_margin_m)
        if self.security_m >= self.influence_m:
            raise ConfigError(
                "security_margin_m", security_margin_m, "must be < influence_distance_m"
            )
        self.gain_m_per_s = check_number("gain_m_per_s", gain_m_per_s, positive=True)
        if isinstance(max_rows, bool) or not isinstance(max_rows, int) or max_rows < 1:
            raise ConfigError("max_rows", max_rows, "must be an integer >= 1")
        self.scene = CollisionScene(robot, obstacles, self_collision=self_collision)
        self.max_rows = max_rows
        self.model = robot.model
        self._slope = self.gain_m_per_s / (self.influence_m - self.security_m)
        # The dofs that move each joint's body (its support); none for the universe (0).
        self._support = np.zeros((robot.model.njoints, robot.nv))
        for joint in range(1, robot.model.njoints):
            for moving in robot.model.supports[joint][1:]:
                self._support[joint, int(robot.model.idx_vs[moving])] = 1.0
        # Per pair, the support of its first and of its second body's joint (P, nv).
        self._support_first = self._support[self.scene.pair_joints[:, 0]]
        self._support_second = self._support[self.scene.pair_joints[:, 1]]
        self._points, self._normals = np.zeros((2 * max_rows, 3)), np.zeros((2 * max_rows, 3))
        # numba (and the scipy it loads) come with the first constraint, not with the import
        from predforce.control.qp import kernels

        self._kernels = kernels
        self.G = np.zeros((max_rows, robot.nv))
        self.h = np.ones(max_rows)
        self.rows_pairs = np.full(max_rows, -1, dtype=np.intp)
        """The pair of each row at the last :meth:`rows` (-1: a padded row)."""
        self.row_distances_m = np.full(max_rows, np.inf)
        """The distance of each row's pair at the last :meth:`rows` [m] (inf: padded)."""
        self.row_count = 0
        """Rows in use at the last :meth:`rows` (the first ones; the rest are padded)."""
        self.nearest_m = float("inf")
        """The smallest pair distance at the last :meth:`rows` [m]."""
        self.holding = False
        """The rows hold the arm back near the margin (a hold began, not yet released)."""
        self.hold_cycles = 0
        """Cycles in which a row held the arm back near the margin."""
        self._free_cycles = 0
        self._inside = np.zeros(self.scene.count, dtype=bool)
        self._untrusted = np.zeros(self.scene.count, dtype=bool)
        carried = [k for k, obstacle in enumerate(self.scene.obstacles) if obstacle.joint != 0]
        self._carried_pairs = np.isin(self.scene.pair_obstacles, carried)
        """The pairs against a body the arm carries (the grasped structure)."""
        self._first, self._report_inside, self._any_inside = True, False, False

    def rows(self, data: pin.Data, reach_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(G (M, nv), h (M,)) at the joint placements and Jacobians of ``data``.

        Pairs within ``max(d_i, reach_m)`` get rows: an arm that needs room to brake asks
        for rows from farther away (their ``h`` is large there; the controller lowers it
        to the speed it can still brake from).

        ``data`` must hold ``pin.computeJointJacobians`` at the current ``q`` (the
        controller's :class:`Configuration` does that every cycle). The arrays are this
        object's own, rewritten at the next call.
        """
        G, h = self.G, self.h
        # Only the rows in use last time hold values: pad them again (the rest are padded).
        if self.row_count:
            used = self.row_count
            G[:used] = 0.0
            h[:used] = 1.0
            self.rows_pairs[:used] = -1
            self.row_distances_m[:used] = np.inf
            self.row_count = 0
        if not self.scene.count:
            return G, h
        if self._first or self._any_inside:
            distances = self.scene.update(data)
            self.nearest_m = float(distances.min())
        else:  # the common case: no pair within reach needs more than the nearest one
            self.nearest_m, _pair = self.scene.clearance(data)
            if self.nearest_m >= max(self.influence_m, reach_m):
                return G, h
            distances = self.scene.distances_m
        if self._first:  # pairs inside at the start: no rows, reported by observe()
            self._start_inside(distances)
        elif self._any_inside:  # a self pair inside at the start has rows once clear
            self._inside &= distances <= self.security_m
            self._inside |= self._untrusted
            self._any_inside = bool(self._inside.any())
        within = distances < max(self.influence_m, reach_m)
        if self._any_inside:
            within &= ~self._inside
        near = within.nonzero()[0]
        if near.size > self.max_rows:
            near = near[np.argpartition(distances[near], self.max_rows - 1)[: self.max_rows]]
        k = near.size
        if k == 0:
            return G, h
        # Witness points of a (first k) and of b (last k), and the normals (first k).
        points, normals = self._points[: 2 * k], self._normals[: 2 * k]
        self.scene.fill_witnesses(near, points, normals)
        near_m = distances.take(near)
        self._kernels.damper_rows(
            points,
            normals,
            data.J,
            self._support_first,
            self._support_second,
            near,
            near_m,
            self._slope,
            self.security_m,
            G,
            h,
        )
        self.rows_pairs[:k] = near
        self.row_distances_m[:k] = near_m
        self.row_count = k
        return G, h

    def _start_inside(self, distances: np.ndarray) -> None:
        """Mark the pairs inside at the first cycle. A fixed obstacle the arm starts inside
        is drawn through the arm: none of its pairs gets a row this run (it cannot be
        trusted); a self pair inside gets rows again once it is clear; a pair inside a
        carried body keeps its row ("no closer")."""
        self._first = False
        obstacle_pairs = self.scene.pair_obstacles
        carried = self._carried_pairs
        self._inside = (distances < 0.0) & ~carried
        untrusted = np.unique(obstacle_pairs[self._inside & (obstacle_pairs >= 0)])
        self._untrusted = np.isin(obstacle_pairs, untrusted) & (obstacle_pairs >= 0)
        self._inside |= self._untrusted
        self._any_inside = bool(self._inside.any())
        self._report_inside = bool((distances < 0.0).any())

    def binding(self, v: np.ndarray) -> int:
        """The pair whose row holds ``v`` at its limit (the nearest such), or -1."""
        k = self.row_count  # the rows in use come first
        if k == 0:
            return -1
        # In floats: the same comparisons as numpy's, without its calls on a few rows.
        speeds, h = (self.G[:k] @ v).tolist(), self.h[:k].tolist()
        tolerance = BINDING_TOLERANCE_M_PER_S
        rows = [row for row in range(k) if speeds[row] >= h[row] - tolerance]
        if not rows:
            return -1
        distances = self.scene.distances_m[self.rows_pairs[rows]]
        return int(self.rows_pairs[rows[int(np.argmin(distances))]])

    def observe(self, v: np.ndarray) -> str | None:
        """Note the cycle's solution ``v``; the report of a start inside (first cycle) or
        of a hold that begins, else None.

        A hold: a row binds for a pair within ``d_s + HOLD_BAND_M``: the commanded motion
        would bring the pair closer than the margin, and the QP stops it there (the tool
        lags its command instead of cutting in). It is reported, never silent.
        """
        if self._report_inside:
            self._report_inside = False
            inside = np.flatnonzero(self.scene.distances_m < 0.0)
            names = ", ".join(
                f"{self.scene.pair_names[p]} {self.scene.distances_m[p] * 1000:.0f} mm"
                for p in inside[np.argsort(self.scene.distances_m[inside])][:3]
            )
            bodies = sorted(
                {self.scene.obstacles[k].name for k in self.scene.pair_obstacles[self._untrusted]}
            )
            ignored = f"; no rows against {', '.join(bodies)} this run" if bodies else ""
            return f"collision: the arm starts inside ({names}){ignored}"
        pair = self.binding(v)
        if pair >= 0 and self.scene.distances_m[pair] < self.security_m + HOLD_BAND_M:
            self.hold_cycles += 1
            self._free_cycles = 0
            if not self.holding:
                self.holding = True
                return (
                    f"collision hold: {self.scene.pair_names[pair]} at "
                    f"{self.scene.distances_m[pair] * 1000:.1f} mm, the command would bring it "
                    f"closer than the {self.security_m * 1000:.0f} mm margin; the tool lags"
                )
            return None
        self._free_cycles += 1
        if self.holding and self._free_cycles >= HOLD_RELEASE_CYCLES:
            self.holding = False
        return None

    def reset(self) -> None:
        """Forget the holds (a new run)."""
        self.holding, self.hold_cycles, self._free_cycles = False, 0, 0
        self._first, self._report_inside = True, False
