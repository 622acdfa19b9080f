"""The MuJoCo scene of a run: the arm from its URDF, the satellite bus, the truss mechanism,
the grasp, the wrist force/torque sensor and the arm's actuators.

* arm: :func:`~predforce.worlds.mujoco.urdf.mujoco_urdf_text` (kinematics and inertias of
  the file Pinocchio parsed), its root placed at the scenario's base pose;
* bus: a fixed box (:class:`~predforce.worlds.satellite.SatelliteGeometry`);
* truss: :mod:`~predforce.worlds.mujoco.mechanism`, gravity-offloaded (``gravcomp``, as
  deployables are tested on the ground);
* contacts are off: the bus box is display geometry (the stowed panel lies on it, under
  the grasp) and the Panda's primitive collision shapes overlap between links, so this
  world checks no whole-arm collision;
* grasp: a weld between the tool body and the handle body, soft by ``grasp_time_constant_s``
  (MuJoCo's ``solref``), its anchor at the grasp point;
* wrist sensor: MuJoCo ``force`` and ``torque`` sensors at a site at the origin of the
  flange body, the first jointless body between the last arm joint and the tool;
* actuators: per arm joint, a motor (torque-controlled arm: the impedance sets the
  torques) or a velocity servo (velocity-controlled arm: the admittance sets the joint
  velocities; MuJoCo integrates the servo's damping implicitly, so a stiff servo on a
  light wrist joint stays stable at the physics step).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from predforce.errors import ConfigError
from predforce.robots.arm import Robot
from predforce.worlds.mujoco.mechanism import Mechanism
from predforce.worlds.mujoco.urdf import mujoco_urdf_text
from predforce.worlds.satellite import SatelliteGeometry

ARMATURE_KG_M2 = 0.1
"""Reflected inertia of each arm joint's motor and gearbox [kg m^2] (not in the URDFs;
real arms' are of this order). Without it a light last link (the UR10's wrist, 1e-4 kg
m^2) turns the impedance's damping, applied once per 1 ms control period, unstable."""
END_STOP_TIME_CONSTANT_S = 0.05
"""Give of the truss joints' end stops (MuJoCo ``solref`` of their range limits) [s]: a
stage reaching its end (a latch) stops over tens of milliseconds, not in one step (with
MuJoCo's default 0.02 s the latch's impact read 20-23 N and tripped the 20 N limit)."""
TRUSS_BODY_MASS_KG = 0.5
"""Mass of each moving body of the truss [kg] (offloaded: it adds inertia, not weight)."""


@dataclass
class Scene:
    """The compiled model and the indices the world reads and writes.

    Attributes:
        model: the compiled MuJoCo model.
        arm_qpos: qpos addresses of the arm's joints, in the controller's order.
        arm_dof: dof addresses of the arm's joints.
        lead_qpos: qpos addresses of the stages' lead joints.
        lead_dof: dof addresses of the stages' lead joints.
        locks: equality ids holding each stage's lead joint (compound latches).
        weld: the grasp equality's id.
        flange_body: the body the wrist sensor measures (the flange and all it carries).
        tool_body: the body of the tool frame.
        force_adr, torque_adr: sensordata addresses of the wrist force and torque.
        ft_site: the sensor site's id.
    """

    model: mujoco.MjModel
    arm_qpos: np.ndarray
    arm_dof: np.ndarray
    lead_qpos: np.ndarray
    lead_dof: np.ndarray
    locks: tuple[int, ...]
    weld: int
    flange_body: int
    tool_body: int
    force_adr: int
    torque_adr: int
    ft_site: int


def build_scene(
    robot: Robot,
    base: pin.SE3,
    mechanism: Mechanism,
    q_start: np.ndarray,
    *,
    velocity_servo_gain: float | None,
    physics_dt_s: float,
    damping_n_s_per_m: float,
    friction_n: float,
    grasp_time_constant_s: float,
) -> Scene:
    """Build and compile the scene with the arm at ``q_start`` and the grasp closed there;
    ``velocity_servo_gain`` [N m s/rad]: velocity servos of that gain, None: motors."""
    spec = mujoco.MjSpec.from_string(mujoco_urdf_text(robot))
    spec.option.timestep = physics_dt_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    root = spec.worldbody.first_body()
    root.pos = base.translation
    root.quat = pin.Quaternion(base.rotation).coeffs()[[3, 0, 1, 2]]
    tool_name = robot.tool_frame_name
    if spec.body(tool_name) is None:
        raise ConfigError("robot", robot.name, f"tool frame {tool_name!r} is not a URDF link")
    flange = _flange_body(spec, tool_name)
    site = flange.add_site(name="wrist_ft")
    spec.add_sensor(name="wrist_force", type=mujoco.mjtSensor.mjSENS_FORCE,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="wrist_ft")  # fmt: skip
    spec.add_sensor(name="wrist_torque", type=mujoco.mjtSensor.mjSENS_TORQUE,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="wrist_ft")  # fmt: skip
    _add_bus(spec, mechanism)
    last = _add_truss(spec, mechanism, damping_n_s_per_m, friction_n, 2.0 * physics_dt_s)
    weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name="grasp", name1=tool_name,
                             name2=last.name, objtype=mujoco.mjtObj.mjOBJ_BODY)  # fmt: skip
    weld.solref = [grasp_time_constant_s, 1.0]
    joint_names = list(robot.model.names[1:])
    for name in joint_names:
        spec.joint(name).armature = ARMATURE_KG_M2
        actuator = spec.add_actuator(name=f"act_{name}", target=name,
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT)  # fmt: skip
        if velocity_servo_gain is not None:  # force = kv (ctrl - qd), integrated implicitly
            actuator.gainprm[0] = velocity_servo_gain
            actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            actuator.biasprm[:3] = [0.0, 0.0, -velocity_servo_gain]
    model = spec.compile()
    ids = [model.joint(name).id for name in joint_names]
    leads = [model.joint(f"truss_lead{k}").id for k in range(len(mechanism.stages))]
    scene = Scene(
        model,
        model.jnt_qposadr[ids].copy(),
        model.jnt_dofadr[ids].copy(),
        model.jnt_qposadr[leads].copy(),
        model.jnt_dofadr[leads].copy(),
        tuple(model.equality(f"truss_lock{k}").id for k in range(len(mechanism.stages))),
        model.equality("grasp").id,
        model.body(flange.name).id,
        model.body(tool_name).id,
        model.sensor_adr[model.sensor("wrist_force").id],
        model.sensor_adr[model.sensor("wrist_torque").id],
        model.site(site.name).id,
    )
    _close_grasp(scene, mechanism, q_start)
    return scene


def _flange_body(spec: mujoco.MjSpec, tool_name: str) -> mujoco.MjsBody:
    """The topmost jointless body on the way from the tool up to the last jointed body."""
    body = spec.body(tool_name)
    if body.first_joint() is not None:
        raise ConfigError("robot", tool_name, "the tool body must not carry a joint")
    while body.parent.name != "world" and body.parent.first_joint() is None:
        body = body.parent
    return body


def _add_bus(spec: mujoco.MjSpec, mechanism: Mechanism) -> None:
    geometry = SatelliteGeometry.for_path(mechanism.path)
    bus = spec.worldbody.add_body(name="satellite_bus", pos=geometry.bus_center,
                                  quat=_wxyz(geometry.bus_rotation))  # fmt: skip
    bus.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=0.5 * geometry.bus_size,
                 contype=0, conaffinity=0, rgba=[0.8, 0.7, 0.3, 1.0])  # fmt: skip


def _add_truss(
    spec: mujoco.MjSpec,
    mechanism: Mechanism,
    damping_n_s_per_m: float,
    friction_n: float,
    stiff_s: float,
) -> mujoco.MjsBody:
    """The stages' bodies and joints (module doc of mechanism); returns the last body. The
    screw couplings and the latch locks are as stiff as the physics step allows
    (``solref`` time constant ``stiff_s``): a soft coupling would let the handle leave
    the helix by millimetres under the push."""
    parent, parent_zero = spec.worldbody, pin.SE3.Identity()
    for k, stage in enumerate(mechanism.stages):
        zero = mechanism.end_motion(k).inverse() * pin.SE3(np.eye(3), stage.origin)
        body = _truss_body(parent, f"truss_stage{k}", parent_zero.inverse() * zero)
        kind = mujoco.mjtJoint.mjJNT_HINGE if stage.kind == "hinge" else mujoco.mjtJoint.mjJNT_SLIDE
        m = stage.m_per_unit
        body.add_joint(name=f"truss_lead{k}", type=kind, axis=stage.axis,
                       range=[0.0, stage.travel], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                       damping=damping_n_s_per_m * m * m, frictionloss=friction_n * m,
                       solref_limit=[END_STOP_TIME_CONSTANT_S, 1.0])  # fmt: skip
        if stage.coupled_m_per_rad != 0.0:
            body = _truss_body(body, f"truss_stage{k}_slide", pin.SE3.Identity())
            body.add_joint(name=f"truss_coupled{k}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                           axis=stage.coupled_axis)  # fmt: skip
            screw = spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name=f"truss_screw{k}",
                                      name1=f"truss_coupled{k}", name2=f"truss_lead{k}",
                                      objtype=mujoco.mjtObj.mjOBJ_JOINT)  # fmt: skip
            screw.data[:5] = [0.0, stage.coupled_m_per_rad, 0.0, 0.0, 0.0]
            screw.solref = [stiff_s, 1.0]
        lock = spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name=f"truss_lock{k}",
                                 name1=f"truss_lead{k}",
                                 objtype=mujoco.mjtObj.mjOBJ_JOINT)  # fmt: skip
        lock.active = k > 0  # a later stage waits behind its latch
        lock.solref = [stiff_s, 1.0]
        parent, parent_zero = body, zero
    handle = parent_zero.inverse().act(mechanism.handle)
    parent.add_site(name="truss_handle", pos=handle)
    parent.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=handle, size=[0.02, 0, 0],
                    contype=0, conaffinity=0, rgba=[0.6, 0.6, 0.7, 1.0])  # fmt: skip
    return parent


def _truss_body(parent: mujoco.MjsBody, name: str, placement: pin.SE3) -> mujoco.MjsBody:
    body = parent.add_body(name=name, pos=placement.translation, quat=_wxyz(placement.rotation),
                           gravcomp=1.0, mass=TRUSS_BODY_MASS_KG,
                           inertia=[1e-3, 1e-3, 1e-3], explicitinertial=True)  # fmt: skip
    return body


def _wxyz(rotation: np.ndarray) -> np.ndarray:
    return np.asarray(pin.Quaternion(rotation).coeffs())[[3, 0, 1, 2]]


def _close_grasp(scene: Scene, mechanism: Mechanism, q_start: np.ndarray) -> None:
    """Set the weld's relative pose (body2 in body1's frame) to the tool's pose at
    ``q_start`` on the handle at ``s = 0``, its anchor (in body1's frame) at the grasp point,
    so the run starts at zero grasp force."""
    model = scene.model
    data = mujoco.MjData(model)
    data.qpos[scene.arm_qpos] = q_start
    mujoco.mj_kinematics(model, data)
    tool = _pose(data, scene.tool_body)
    handle_body = model.eq_obj2id[scene.weld]
    handle = _pose(data, handle_body)
    relative = tool.inverse() * handle  # body2 in body1's frame
    eq = model.eq_data[scene.weld]
    eq[0:3] = tool.inverse().act(mechanism.handle)
    eq[3:6] = relative.translation
    eq[6:10] = _wxyz(relative.rotation)
    eq[10] = 1.0


def _pose(data: mujoco.MjData, body: int) -> pin.SE3:
    return pin.SE3(data.xmat[body].reshape(3, 3).copy(), data.xpos[body].copy())
