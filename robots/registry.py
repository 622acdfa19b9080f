"""Robot arms known to predforce, loaded offline from example-robot-data.

Each robot is a fixed-base arm with a named tool frame, a home configuration and its joint
limits. The URDF is parsed once per process (``functools.lru_cache``); every call to
:func:`load_robot` hands out a fresh copy of the model, so callers may modify it (for example
its base placement) without affecting anyone else.

Home configurations ``q_home`` (tool pointing straight down, i.e. tool z axis = -world z,
every joint well inside its limits, Jacobian well conditioned, tool about 0.3-0.5 m in
front of the base at 0.3-0.5 m height):

=======  ==========================================================  ======================
robot    q_home [rad]                                                 tool position [m]
=======  ==========================================================  ======================
panda    [0, -0.785, 0, -2.356, 0, 1.571, 0.785] (Franka's "ready")   (0.307, 0.000, 0.487)
ur5      [-0.245, -1.685, 1.757, -1.643, -1.571, 0]                  (0.451, 0.000, 0.401)
ur10     [-0.334, -1.888, 2.183, -1.865, -1.571, 0]                  (0.500, 0.000, 0.450)
xarm7    [0, -0.075, 0, 1.085, 0, 1.16, 0]                           (0.451, 0.000, 0.400)
=======  ==========================================================  ======================

(Values are checked in ``tests/test_registry.py``, with IK reachability of
(0.45, 0, 0.35)..(0.65, 0, 0.55) tool down; xarm7 reaches only up to about (0.6, 0, 0.5).)
Velocity limits ``v_max`` come from the URDF ``velocity`` attribute; where the URDF gives 0,
a non-finite value or nothing, the documented default
:data:`DEFAULT_VELOCITY_LIMIT_RAD_PER_S` (1.0 rad/s) is used.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from predforce.errors import ConfigError

ROBOT_NAMES: tuple[str, ...] = ("panda", "ur5", "ur10", "xarm7")

DEFAULT_VELOCITY_LIMIT_RAD_PER_S: float = 1.0
"""Joint velocity limit used where the URDF gives none (0, inf or NaN) [rad/s]."""


@dataclass(frozen=True)
class _RobotSpec:
    """Static description of one robot: where its URDF is and how to set it up."""

    loader_name: str
    tool_frame_name: str
    q_home: tuple[float, ...]
    locked_joints: tuple[str, ...] = ()


_SPECS: dict[str, _RobotSpec] = {
    "panda": _RobotSpec(
        loader_name="panda",
        tool_frame_name="panda_hand_tcp",
        q_home=(0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
        locked_joints=("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "ur5": _RobotSpec(
        loader_name="ur5",
        tool_frame_name="tool0",
        q_home=(-0.245, -1.685, 1.757, -1.643, -1.571, 0.0),
    ),
    "ur10": _RobotSpec(
        loader_name="ur10",
        tool_frame_name="tool0",
        q_home=(-0.334, -1.888, 2.183, -1.865, -1.571, 0.0),
    ),
    "xarm7": _RobotSpec(
        loader_name="xarm7",
        tool_frame_name="link_eef",
        q_home=(0.0, -0.075, 0.0, 1.085, 0.0, 1.16, 0.0),
    ),
}


@dataclass
class Robot:
    """A loaded robot arm.

    Attributes:
        name: registry name, one of :data:`ROBOT_NAMES`.
        model: Pinocchio model (panda: fingers locked with ``pin.buildReducedModel``); the
            robot's own copy, with the base placed at ``base_pose``.
        data: Pinocchio data created from ``model``.
        tool_frame_name: name of the tool frame in ``model``.
        tool_frame_id: index of the tool frame in ``model.frames``.
        q_home: home configuration (nq,) [rad], tool pointing down (see module docstring).
        q_min: lower joint position limits (nq,) [rad], from the URDF.
        q_max: upper joint position limits (nq,) [rad], from the URDF.
        v_max: joint speed limits (nv,) [rad/s], URDF ``velocity`` or the default 1.0.
        nq: size of the configuration vector.
        nv: size of the velocity vector.
        base_pose: placement of the robot base in the world.
        urdf_path: the URDF file the model was parsed from (for visualisers).
        package_dir: directory that resolves the URDF's ``package://`` mesh paths.
    """

    name: str
    model: pin.Model
    data: pin.Data
    tool_frame_name: str
    tool_frame_id: int
    q_home: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    nq: int
    nv: int
    base_pose: pin.SE3 = field(default_factory=pin.SE3.Identity)
    urdf_path: str = ""
    package_dir: str = ""

    def tool_pose(self, q: np.ndarray) -> pin.SE3:
        """Tool frame placement in the world at configuration ``q`` (uses ``self.data``).

        Args:
            q: configuration (nq,) [rad].

        Returns:
            ``transform_tool_to_world`` (a copy).
        """
        q_checked = _as_configuration(q, self.nq, "q")
        pin.framesForwardKinematics(self.model, self.data, q_checked)
        return pin.SE3(self.data.oMf[self.tool_frame_id])

    def within_limits(self, q: np.ndarray, tol_rad: float = 0.0) -> bool:
        """Whether ``q_min - tol <= q <= q_max + tol`` holds for every joint.

        Raises:
            ConfigError: ``q`` not a finite vector of length ``nq``, ``tol_rad`` not a
                finite number >= 0.
        """
        q_checked = _as_configuration(q, self.nq, "q")
        if (
            isinstance(tol_rad, (bool, np.bool_))
            or not isinstance(tol_rad, (int, float, np.integer, np.floating))
            or not (np.isfinite(tol_rad) and tol_rad >= 0.0)
        ):
            raise ConfigError("tol_rad", tol_rad, "must be a finite number >= 0")
        return bool(
            np.all(q_checked >= self.q_min - tol_rad) and np.all(q_checked <= self.q_max + tol_rad)
        )


def _as_configuration(q: object, nq: int, field_name: str) -> np.ndarray:
    """Convert ``q`` to a finite float64 vector of length ``nq`` or raise ConfigError.

    Integers are fine; strings, bools, complex numbers and objects are not.
    """
    try:
        raw = q if isinstance(q, np.ndarray) else np.asarray(q)
    except (TypeError, ValueError) as exc:  # e.g. a ragged list
        raise ConfigError(field_name, q, f"must be a numeric vector of length {nq}") from exc
    if raw.dtype.kind not in "fiu":
        raise ConfigError(field_name, q, f"must be a numeric vector of length {nq}")
    arr = raw.astype(np.float64, copy=False)
    if arr.shape != (nq,):
        raise ConfigError(field_name, q, f"must have shape ({nq},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(field_name, q, "must be finite")
    return arr


def _urdf_location(loader_name: str) -> tuple[str, str]:
    """Path of the URDF shipped by example-robot-data and the matching package directory."""
    from example_robot_data.robots_loader import ROBOTS, getModelPath

    loader = ROBOTS[loader_name]
    models_dir = getModelPath(loader.path)
    urdf_path = os.path.join(models_dir, loader.path, loader.urdf_subpath, loader.urdf_filename)
    # Mesh paths read package://example-robot-data/robots/...: they resolve from the
    # folder that holds example-robot-data/ (``.../share``).
    return urdf_path, os.path.dirname(os.path.dirname(os.path.normpath(models_dir)))


@functools.cache
def _parsed_model(name: str) -> tuple[pin.Model, str, str]:
    """Parse (once per process) the URDF of ``name`` and lock the joints the spec asks for."""
    spec = _SPECS[name]
    urdf_path, package_dir = _urdf_location(spec.loader_name)
    model = pin.buildModelFromUrdf(urdf_path)
    if spec.locked_joints:
        joint_ids = [model.getJointId(joint) for joint in spec.locked_joints]
        model = pin.buildReducedModel(model, joint_ids, pin.neutral(model))
    return model, urdf_path, package_dir


def _place_base(model: pin.Model, base_pose: pin.SE3) -> None:
    """Premultiply every placement attached to the universe by ``base_pose``.

    The world placement of a body attached to the universe becomes
    ``base_pose * placement``, which moves the whole robot rigidly.
    """
    for joint_id in range(1, model.njoints):
        if model.parents[joint_id] == 0:
            model.jointPlacements[joint_id] = base_pose * model.jointPlacements[joint_id]
    for frame in model.frames:
        if frame.parentJoint == 0 and frame.name != "universe":
            frame.placement = base_pose * frame.placement


def _velocity_limits(model: pin.Model) -> np.ndarray:
    """URDF velocity limits, with the default where the URDF gives 0 or a non-finite value."""
    v_max = np.array(model.velocityLimit, dtype=np.float64)
    bad = ~np.isfinite(v_max) | (v_max <= 0.0)
    v_max[bad] = DEFAULT_VELOCITY_LIMIT_RAD_PER_S
    return v_max


def load_robot(name: str, base_pose: pin.SE3 | None = None) -> Robot:
    """Load a robot arm by name.

    Args:
        name: one of :data:`ROBOT_NAMES`.
        base_pose: placement of the robot base in the world (identity when ``None``).

    Returns:
        A :class:`Robot` that owns its own copy of the model and data.

    Raises:
        ConfigError: unknown ``name`` or a ``base_pose`` that is not a ``pin.SE3``.
    """
    if not isinstance(name, str) or name not in _SPECS:
        raise ConfigError("robot", name, f"valid: {', '.join(ROBOT_NAMES)}")
    if base_pose is None:
        base_pose = pin.SE3.Identity()
    elif not isinstance(base_pose, pin.SE3):
        raise ConfigError("base_pose", base_pose, "must be a pinocchio.SE3")
    elif not (
        np.all(np.isfinite(base_pose.translation)) and np.all(np.isfinite(base_pose.rotation))
    ):
        raise ConfigError("base_pose", base_pose, "must be finite")
    spec = _SPECS[name]
    cached_model, urdf_path, package_dir = _parsed_model(name)
    model = pin.Model(cached_model)
    if not base_pose.isIdentity():
        _place_base(model, base_pose)
    tool_frame_id = int(model.getFrameId(spec.tool_frame_name))
    q_home = np.array(spec.q_home, dtype=np.float64)
    return Robot(
        name=name,
        model=model,
        data=model.createData(),
        tool_frame_name=spec.tool_frame_name,
        tool_frame_id=tool_frame_id,
        q_home=q_home,
        q_min=np.array(model.lowerPositionLimit, dtype=np.float64),
        q_max=np.array(model.upperPositionLimit, dtype=np.float64),
        v_max=_velocity_limits(model),
        nq=int(model.nq),
        nv=int(model.nv),
        base_pose=pin.SE3(base_pose),
        urdf_path=urdf_path,
        package_dir=package_dir,
    )
