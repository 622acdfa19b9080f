"""The truss as a jointed mechanism, generated from the scenario's path.

Each stage of the path is one joint chain in the MuJoCo scene:

* a hinge (a screw of zero pitch) is a hinge joint about ``sigma k`` through the foot
  of the start point on the axis, turning ``theta`` in ``[0, |sweep|]``;
* a screw is that hinge joint and, in a child body, a slide joint along ``k`` coupled
  to it by an equality, ``x = sigma b theta`` (``b = pitch / 2 pi``);
* a slide is a slide joint along the direction, ``x`` in ``[0, L]``;
* a compound chains its stages: stage ``k``'s bodies hang from stage ``k-1``'s last body,
  placed so that they are world-aligned at stage ``k``'s start when every earlier stage
  is at its end (the compound's stages keep their world geometry, translated).

The arc length of a stage is ``m_per_unit`` (``rho`` or 1) times its lead joint; ``s`` is
their sum (one stage moves at a time). The handle (the grasp) sits on the last body.
Damping ``b`` [N s/m] and friction ``f_c`` [N] along the path become, on a lead joint of
``m_per_unit`` metres per unit, ``b m^2`` and ``f_c m`` (rotary joints: N m s/rad, N m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from predforce.errors import ConfigError
from predforce.robots.paths.compound import CompoundPath
from predforce.robots.paths.path import ConstraintPath, FloatArray
from predforce.robots.paths.screw import ScrewPath
from predforce.robots.paths.slide import SlidePath

MECHANISM_TYPES = ("hinge", "slide", "screw", "compound")
"""The path types the MuJoCo world builds as a mechanism (a compound of the first three)."""


@dataclass(frozen=True)
class Stage:
    """One stage of the mechanism, in world at its start (earlier stages at their end).

    Attributes:
        kind: ``"hinge"`` (rotary lead joint, a screw when ``coupled_m_per_rad`` is not 0)
            or ``"slide"``.
        origin: the lead joint's anchor in world [m]: the axis foot (rotary) or the start.
        axis: the lead joint's unit axis in world (``sigma k`` for a rotary stage).
        travel: the lead joint's range ``[0, travel]`` [rad or m].
        m_per_unit: arc length per unit of the lead joint [m/rad or 1].
        coupled_axis: the screw's slide axis ``k`` in world (rotary stages).
        coupled_m_per_rad: the screw's slide per radian of the lead joint (0: a hinge).
    """

    kind: str
    origin: FloatArray
    axis: FloatArray
    travel: float
    m_per_unit: float
    coupled_axis: FloatArray
    coupled_m_per_rad: float

    @property
    def length_m(self) -> float:
        """Arc length of the stage [m]."""
        return self.travel * self.m_per_unit

    def motion(self, lead: float) -> pin.SE3:
        """The rigid motion (in world) of the stage's last body at lead joint ``lead``."""
        if self.kind == "slide":
            return pin.SE3(np.eye(3), lead * self.axis)
        rotation = pin.AngleAxis(lead, self.axis).matrix()
        shift = self.coupled_m_per_rad * lead * self.coupled_axis
        return pin.SE3(rotation, self.origin - rotation @ self.origin + shift)


@dataclass(frozen=True)
class Mechanism:
    """The stages of a path's mechanism and its handle.

    Attributes:
        stages: the stages in order.
        handle: the grasp point at ``s = 0`` in world [m].
        path: the path the mechanism realises (the true path).
    """

    stages: tuple[Stage, ...]
    handle: FloatArray
    path: ConstraintPath

    def s_of(self, leads: FloatArray) -> float:
        """The true arc length from the lead joints' values [m]."""
        return float(sum(st.m_per_unit * x for st, x in zip(self.stages, leads, strict=True)))

    def end_motion(self, k: int) -> pin.SE3:
        """The rigid motion of the mechanism when stages ``0..k-1`` are at their ends."""
        motion = pin.SE3.Identity()
        for st in self.stages[:k]:
            motion = st.motion(st.travel) * motion
        return motion


def mechanism_of(path: ConstraintPath, path_type: object) -> Mechanism:
    """The mechanism of a hinge, slide, screw or compound path.

    Raises:
        ConfigError: ``path`` (of type ``path_type``) is not a mechanism (polyline, spline).
    """
    stages: list[Stage] = []
    parts = path.stages if isinstance(path, CompoundPath) else (path,)
    end = parts[0].point(0.0)
    for part in parts:
        offset = end - part.point(0.0)
        stages.append(_stage(part, offset, path_type))
        end = part.point(part.length_m) + offset
    return Mechanism(tuple(stages), path.point(0.0), path)


def _stage(part: ConstraintPath, offset: FloatArray, path_type: object) -> Stage:
    if isinstance(part, ScrewPath):
        sigma = 1.0 if part.sweep_rad > 0 else -1.0
        k = part.axis_direction
        foot = part.axis_point + float(np.dot(part.start_point - part.axis_point, k)) * k
        b = part.pitch_m_per_rev / (2.0 * math.pi)
        return Stage(
            "hinge",
            foot + offset,
            sigma * k,
            abs(part.sweep_rad),
            math.hypot(part.radius_m, b),
            k,
            sigma * b,
        )
    if isinstance(part, SlidePath):
        zero = np.zeros(3)
        return Stage("slide", part.start + offset, part.direction, part.length_m, 1.0, zero, 0.0)
    raise ConfigError(
        "path",
        path_type,
        f"the mujoco world needs a mechanism; valid path types: {', '.join(MECHANISM_TYPES)}",
    )
