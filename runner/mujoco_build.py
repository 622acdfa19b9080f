"""From a scenario, the MuJoCo world (``world: mujoco``, docs/method.md 5.5).

Kept apart from :mod:`predforce.build` so that :mod:`mujoco`, an optional extra, is only
imported when a scenario asks for this world.
"""

from __future__ import annotations

import numpy as np

from predforce.build import RunSetup, build_clearance, build_point_sensor, robot_base_pose
from predforce.errors import ConfigError
from predforce.scenario import Scenario
from predforce.worlds.world import World

INSTALL_HINT = "the mujoco world needs MuJoCo: pip install 'predforce[mujoco]'"


def build_mujoco_world(scenario: Scenario, setup: RunSetup) -> World:
    """The MuJoCo world of a scenario: the scene from the arm's URDF and the true path,
    the arm's low-level control, the wrist sensor and the point sensor.

    Raises:
        ConfigError: MuJoCo is not installed (``world``: the install hint), the path is not
            a mechanism (``path``), or a fault this world does not model (``jam_at_s_m``).
    """
    try:
        import mujoco  # noqa: F401
    except ImportError:
        raise ConfigError("world", "mujoco", INSTALL_HINT) from None
    from predforce.worlds.mujoco.arm_control import DEFAULT_ARM_CONTROL, ArmServo, Gains
    from predforce.worlds.mujoco.mechanism import mechanism_of
    from predforce.worlds.mujoco.scene import build_scene
    from predforce.worlds.mujoco.world import MujocoWorld
    from predforce.worlds.mujoco.wrist_sensor import WristSensor

    if scenario.jam_at_s_m is not None:
        raise ConfigError("jam_at_s_m", scenario.jam_at_s_m, "the mujoco world has no jam fault")
    options = scenario.mujoco
    mechanism = mechanism_of(setup.true_path, scenario.path.get("type"))
    control = options.arm_control or DEFAULT_ARM_CONTROL
    gains = Gains(scenario.stiffness_n_per_m, scenario.rotational_stiffness_n_m_per_rad)
    scene = build_scene(
        setup.robot,
        robot_base_pose(scenario),
        mechanism,
        setup.q_start,
        velocity_servo_gain=None if control == "impedance" else gains.servo_gain_n_m_s_per_rad,
        physics_dt_s=scenario.dt_s / options.substeps,
        damping_n_s_per_m=scenario.damping_n_s_per_m,
        friction_n=scenario.friction_n,
        grasp_time_constant_s=options.grasp_time_constant_s,
    )
    wrist = WristSensor(
        scene.model,
        scene.flange_body,
        scene.ft_site,
        scene.force_adr,
        scene.torque_adr,
        options.force_noise_n,
        np.asarray(options.force_bias_n, dtype=float),
        np.random.default_rng([scenario.seed, 4]),
    )
    return MujocoWorld(
        setup.robot,
        scene,
        mechanism,
        ArmServo(setup.robot, gains, control),
        wrist,
        build_point_sensor(scenario),
        setup.q_start,
        setup.grasp_rotation0,
        options.substeps,
        scenario.latch_release_force_n,
        clearance=build_clearance(scenario, setup),
    )
