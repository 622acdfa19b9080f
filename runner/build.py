"""From a scenario, the parts of a run: robot and paths, the controller's objects on board
and on the ground, the world, the link and the operator.

Each builder reads the scenario's fields for one part; :mod:`predforce.simulation` wires
them into the closed loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from predforce.control.assist import AssistStation, DeviceMapping
from predforce.control.delay import CommandHistory
from predforce.control.devices.base import InputSource
from predforce.control.filtering import PointFilter
from predforce.control.ground import CUE_LOG_EVERY, GroundStation
from predforce.control.hybrid import HybridCommander
from predforce.control.measurement_guard import MeasurementGuard
from predforce.control.modes import (
    AdaptiveDirectionGenerator,
    CommandGenerator,
    EquilibriumPointGenerator,
    ForceAccommodationGenerator,
    ModelBasedGenerator,
    PredictiveForceGenerator,
)
from predforce.control.modes.manual import RateControl
from predforce.control.onboard import OnboardLoop
from predforce.control.qp import ArmController, solve_ik
from predforce.control.qp.collision import CollisionConstraint
from predforce.control.rule import RateLimit
from predforce.control.shared import MAX_FORCE_RATIO, SharedLocalLoop
from predforce.control.supervisor import SafetySupervisor, SupervisorLimits, supervisor_limits
from predforce.control.switch import CommandSwitch, SwitchParams
from predforce.control.tangent import TangentEstimator, make_estimator
from predforce.errors import ConfigError, UnreachableError
from predforce.robots.arm import Robot, load_robot
from predforce.robots.obstacles import Obstacle, obstacles_from_spec
from predforce.robots.paths import ConstraintPath
from predforce.robots.placement import base_pose
from predforce.scenario import Scenario, shared_control_active
from predforce.worlds.clearance import ClearanceMonitor, bus_obstacle, grasped_body
from predforce.worlds.faulty_device import DisconnectingSource
from predforce.worlds.kinematic import KinematicWorld
from predforce.worlds.link import Link
from predforce.worlds.model_error import designed_and_true_paths
from predforce.worlds.operators import (
    OPERATOR_MODELS,
    AssistedOperator,
    OperatorParams,
    UnassistedOperator,
)
from predforce.worlds.satellite import SatelliteGeometry
from predforce.worlds.scripted_operator import HybridOperator
from predforce.worlds.sensor import PointSensor
from predforce.worlds.start_configs import outside_limits_start, singular_start
from predforce.worlds.truss import TrussPlant
from predforce.worlds.world import World

REACH_CHECK_SAMPLES = 9
REACH_CHECK_SPACING_M = 0.02
"""The reach check solves the IK at >= REACH_CHECK_SAMPLES points, at most this far apart."""
TORQUE_TOLERANCE_ARM_M = 0.1
"""Torque tolerance of the assist = force tolerance times this lever arm [m]."""


@dataclass
class RunSetup:
    robot: Robot
    nominal_path: ConstraintPath
    true_path: ConstraintPath
    q_start: np.ndarray
    grasp_rotation0: np.ndarray


def robot_base_pose(scenario: Scenario) -> pin.SE3:
    """The robot base's placement in the world from the scenario."""
    return base_pose(scenario.robot_base_position_m, scenario.robot_base_rpy_deg)


def build_paths(scenario: Scenario) -> tuple[ConstraintPath, ConstraintPath]:
    """(nominal path as designed, true path the plant follows)."""
    error = scenario.model_error
    return designed_and_true_paths(
        scenario.path, error.axis_tilt_deg, error.radius_error_ratio, error.offset_m
    )


def build_plant(scenario: Scenario, true_path: ConstraintPath) -> TrussPlant:
    """The truss plant of a scenario on its true path."""
    return TrussPlant(
        true_path,
        damping_n_s_per_m=scenario.damping_n_s_per_m,
        friction_n=scenario.friction_n,
        latch_release_force_n=scenario.latch_release_force_n,
        jam_at_s_m=scenario.jam_at_s_m,
    )


def setup_run(scenario: Scenario) -> RunSetup:
    """The robot, the paths and the start: the IK from home to the path's start (or a
    faulty start), with a reach check along the whole path."""
    robot = load_robot(scenario.robot, base_pose=robot_base_pose(scenario))
    nominal, true_path = build_paths(scenario)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_home)
    grasp_rotation0 = data.oMf[robot.tool_frame_id].rotation.copy()
    s = 0.0
    try:
        q = solve_ik(robot, true_path.point(0.0), grasp_rotation0, q_start=robot.q_home)
        q_start, grasp_rotation0 = _faulty_start(scenario, robot, true_path, q, grasp_rotation0)
        count = max(REACH_CHECK_SAMPLES, math.ceil(true_path.length_m / REACH_CHECK_SPACING_M) + 1)
        # From s = 0 when a faulty start changed the grasp orientation (an IK that turns on the
        # spot first), else from the first step.
        for s in np.linspace(0.0, true_path.length_m, count)[scenario.faults.start == "ik" :]:
            q = solve_ik(
                robot, true_path.point(s), true_path.rotation(s) @ grasp_rotation0, q_start=q
            )
    except UnreachableError as error:
        raise ConfigError(
            "path",
            scenario.path.get("type"),
            f"out of reach of robot {robot.name!r} at s={s:.3f} m: {error}",
        ) from None
    return RunSetup(robot, nominal, true_path, q_start, grasp_rotation0)


def _faulty_start(
    scenario: Scenario,
    robot: Robot,
    true_path: ConstraintPath,
    q_ik: np.ndarray,
    grasp_rotation0: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(start configuration, grasp orientation) for ``faults.start``; the IK start by default.

    A faulty start keeps the tool on the path start and grasps with the orientation the
    start configuration gives, so the run starts at zero force and torque.
    """
    faults = scenario.faults
    if faults.start == "ik":
        return q_ik, grasp_rotation0
    point = true_path.point(0.0)
    if faults.start == "singular":
        q = singular_start(robot, point, q_ik)
    else:
        q = outside_limits_start(robot, point, q_ik, faults.start_joint, faults.start_beyond_rad)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return q, data.oMf[robot.tool_frame_id].rotation.copy()


def initial_tangent(scenario: Scenario, setup: RunSetup) -> np.ndarray:
    initial_tangent = (
        np.asarray(scenario.initial_tangent, float)
        if scenario.initial_tangent is not None
        else setup.nominal_path.tangent(0.0)
    )
    return initial_tangent / np.linalg.norm(initial_tangent)


def build_estimator(scenario: Scenario, setup: RunSetup) -> TangentEstimator:
    params = {"noise_m": scenario.measurement_noise_m, **scenario.estimator_params}
    return make_estimator(
        scenario.estimator, initial_tangent=initial_tangent(scenario, setup), **params
    )


def build_generator(scenario: Scenario, setup: RunSetup) -> CommandGenerator | None:
    """The automatic, baseline or peer source (None in manual mode).

    The automatic generator aims from the measurement it gets (lead 0): on board that is
    the undelayed Pt; on the ground with compensation the station's prediction replaces it.
    """
    tangent0 = initial_tangent(scenario, setup)
    if scenario.mode == "manual":
        return None
    if scenario.mode in ("auto", "hybrid"):
        return PredictiveForceGenerator(
            build_estimator(scenario, setup),
            scenario.target_force_n,
            scenario.stiffness_n_per_m,
            lead_s=0.0,
            dt_s=scenario.dt_s,
        )
    if scenario.mode == "model-based":
        return ModelBasedGenerator(
            setup.nominal_path,
            setup.grasp_rotation0,
            scenario.target_force_n,
            scenario.stiffness_n_per_m,
        )
    if scenario.mode == "force-accommodation":
        return ForceAccommodationGenerator(
            scenario.target_force_n * tangent0, scenario.stiffness_n_per_m
        )
    if scenario.mode == "karayiannidis":
        gains = scenario.karayiannidis
        return AdaptiveDirectionGenerator(
            tangent0,
            scenario.stiffness_n_per_m,
            speed_m_per_s=gains.speed_m_per_s,
            force_gain_m_per_s_per_n=gains.force_gain_m_per_s_per_n,
            force_integral_gain_m_per_s2_per_n=gains.force_integral_gain_m_per_s2_per_n,
            adaptation_gain_per_m=gains.adaptation_gain_per_m,
            dt_s=scenario.dt_s,
        )
    if scenario.mode == "epc":
        options = scenario.epc
        return EquilibriumPointGenerator(
            tangent0,
            scenario.stiffness_n_per_m,
            speed_m_per_s=options.speed_m_per_s,
            force_limit_n=options.force_limit_n,
            cross_time_constant_s=options.cross_time_constant_s,
            line_radius_m=options.line_radius_m,
        )
    raise ConfigError("mode", scenario.mode, "not a mode of this runner")


def device_mapping(scenario: Scenario) -> DeviceMapping:
    """The device -> command mapping of the scenario (view-device misalignment)."""
    return DeviceMapping(
        np.asarray(scenario.device_rotation_axis, float),
        math.radians(scenario.device_rotation_deg),
        math.radians(scenario.device_rotation_rate_deg_per_s),
    )


def make_source(scenario: Scenario, rng: np.random.Generator) -> InputSource:
    """The manual input source named by ``scenario.operator``.

    Raises:
        DeviceUnavailableError: a real device (or its library) is missing.
    """
    rate = scenario.max_command_rate_rad_per_s
    # The delay in the operator's own loop: under shared control the drive mark shows the
    # set point as it will be applied (no round trip to wait for), else the round trip.
    loop_delay_s = 0.0 if shared_control_active(scenario) else 2.0 * scenario.delay_s
    if scenario.operator in OPERATOR_MODELS:
        params = OperatorParams()
        if scenario.operator == "assisted":
            return AssistedOperator(
                params,
                scenario.dt_s,
                scenario.manual_max_speed_m_per_s,
                rate,
                rng,
                loop_delay_s,
            )
        return UnassistedOperator(
            params,
            scenario.dt_s,
            scenario.manual_max_speed_m_per_s,
            rate,
            rng,
            np.asarray(scenario.device_rotation_axis, float),
            math.radians(scenario.device_rotation_deg),
            scenario.target_force_n / scenario.stiffness_n_per_m,
            loop_delay_s,
        )
    from predforce.control.devices import open_device

    return open_device(scenario.operator, scenario.stiffness_n_per_m)


def supervisor_limits_of(scenario: Scenario) -> SupervisorLimits:
    """The supervisor limits of the scenario's profile and override fields."""
    return supervisor_limits(
        scenario.supervisor_profile,
        force_limit_n=scenario.force_limit_n,
        torque_limit_n_m=scenario.torque_limit_n_m,
        stale_timeout_s=scenario.stale_timeout_s,
    )


def build_measurement_guard(scenario: Scenario) -> MeasurementGuard:
    """The guard of the sensor samples; its stale timeout is the supervisor profile's (or
    ``stale_timeout_s``)."""
    return MeasurementGuard.for_sensor(
        scenario.measurement_noise_m,
        gate_m=scenario.measurement_gate_m,
        max_point_speed_m_per_s=scenario.max_point_speed_m_per_s,
        stale_timeout_s=supervisor_limits_of(scenario).stale_timeout_s,
    )


def build_hybrid_commander(
    scenario: Scenario,
    generator: CommandGenerator | None,
    robot: Robot,
    q0: np.ndarray,
    source: InputSource | None,
) -> HybridCommander:
    """The switch, generator and supervisor of a hybrid run."""
    if not isinstance(generator, PredictiveForceGenerator):
        raise ConfigError("mode", scenario.mode, "hybrid needs the predictive-force generator")
    params = SwitchParams(
        dead_band=scenario.hybrid_dead_band,
        handover_time_s=scenario.handover_time_s,
        min_travel_m=scenario.switch_min_travel_m,
        reengage_travel_m=scenario.switch_min_travel_m,
        kink_rate_deg_per_s=scenario.switch_kink_rate_deg_per_s,
    )
    limits = supervisor_limits_of(scenario)
    return HybridCommander(
        CommandSwitch(params, scenario.target_force_n, scenario.dt_s),
        generator,
        SafetySupervisor(limits, robot.q_min, robot.q_max, releases_orientation=True),
        scenario.stiffness_n_per_m,
        q0.copy(),
        notify=getattr(source, "observe_switch", None),
        shared=shared_control_active(scenario),
    )


def build_onboard(scenario: Scenario, setup: RunSetup) -> OnboardLoop:
    """The on-board loop: guard, filter, the generator if placed on board, the arm's
    supervisor (auto and manual, unless ``supervised: false``) and the QP."""
    onboard_generator = (
        build_generator(scenario, setup)
        if scenario.generator_placement == "onboard" and scenario.mode not in ("manual", "hybrid")
        else None
    )
    supervisor = (
        SafetySupervisor(
            supervisor_limits_of(scenario),
            setup.robot.q_min,
            setup.robot.q_max,
            releases_orientation=True,  # next to the arm's QP
        )
        if scenario.supervised and scenario.mode in ("auto", "manual")
        else None
    )
    return OnboardLoop(
        ArmController(
            setup.robot,
            solver=scenario.solver,
            posture_weight=scenario.posture_weight,
            collision=build_collision(scenario, setup),
        ),
        command_rate(scenario),
        scenario.dt_s,
        build_measurement_guard(scenario),
        PointFilter(scenario.dt_s, scenario.measurement_noise_m),
        generator=onboard_generator,
        supervisor=supervisor,
        initial_tangent=initial_tangent(scenario, setup),
        shared=build_shared_loop(scenario, setup) if shared_control_active(scenario) else None,
    )


def build_shared_loop(scenario: Scenario, setup: RunSetup) -> SharedLocalLoop:
    """The on-board local loop of shared control, with its own tangent estimator."""
    fp = scenario.stiffness_n_per_m
    rule = PredictiveForceGenerator(
        build_estimator(scenario, setup), 0.0, fp, lead_s=0.0, dt_s=scenario.dt_s
    )
    return SharedLocalLoop(rule, MAX_FORCE_RATIO * scenario.target_force_n / fp)


def known_obstacles(scenario: Scenario, setup: RunSetup) -> list[Obstacle]:
    """The bodies the controller knows: the bus drawn for the designed path (the structure
    as designed, which is what the controller may know), ``fixed_bodies``, and the grasped
    truss less its handle, carried by the tool from the grasp at the start configuration
    (what a real system knows: the design and its own arm's kinematics)."""
    geometry = SatelliteGeometry.for_path(setup.nominal_path)
    truss = grasped_body(geometry, setup.robot, setup.q_start)
    return [bus_obstacle(geometry), *obstacles_from_spec(list(scenario.fixed_bodies)), truss]


def build_collision(scenario: Scenario, setup: RunSetup) -> CollisionConstraint | None:
    """The QP's collision rows (arm, bus, fixed bodies), or None with
    ``collision_avoidance: false``."""
    if not scenario.collision_avoidance:
        return None
    return CollisionConstraint(setup.robot, known_obstacles(scenario, setup))


def command_rate(scenario: Scenario) -> RateLimit:
    """The command's rate limit (the same on the ground and on board)."""
    return RateLimit(scenario.max_command_speed_m_per_s, scenario.max_command_rate_rad_per_s)


def build_ground(
    scenario: Scenario, setup: RunSetup, source: InputSource | None, watched: bool
) -> GroundStation:
    """The ground station: the assist, the operator's device, and the command source that
    runs on the ground (manual, hybrid, auto on the ground). ``watched``: a viewer shows
    the marks, so they are refreshed every cycle."""
    mode, delay_s = scenario.mode, scenario.delay_s
    onboard = scenario.generator_placement == "onboard" and mode not in ("manual", "hybrid")
    generator = None if onboard else build_generator(scenario, setup)
    history = CommandHistory(4.0 * (delay_s + scenario.delay_jitter_s) + 1.0)
    compensated = mode == "auto" and not onboard and scenario.delay_compensation and delay_s > 0
    operated = mode in ("manual", "hybrid")
    commander = (
        build_hybrid_commander(scenario, generator, setup.robot, setup.q_start, source)
        if mode == "hybrid"
        else None
    )
    return GroundStation(
        build_station(scenario, setup, history),
        command_rate(scenario),
        scenario.dt_s,
        supervisor_limits_of(scenario).stale_timeout_s,
        generator=generator,
        source=source,
        commander=commander,
        rate_control=RateControl(
            min(scenario.manual_max_speed_m_per_s, scenario.max_command_speed_m_per_s),
            scenario.max_command_rate_rad_per_s,
        ),
        compensated_target=compensated,
        sends_commands=not onboard,
        cue_every=1 if (operated or compensated or delay_s > 0 or watched) else CUE_LOG_EVERY,
        shared=shared_control_active(scenario),
    )


def build_station(scenario: Scenario, setup: RunSetup, history: CommandHistory) -> AssistStation:
    """The assist station with its own tangent estimator on the telemetry."""
    target_force_n = scenario.target_force_n
    return AssistStation(
        build_estimator(scenario, setup),
        device_mapping(scenario),
        history,
        target_force_n=target_force_n,
        stiffness_n_per_m=scenario.stiffness_n_per_m,
        rotational_stiffness_n_m_per_rad=scenario.rotational_stiffness_n_m_per_rad,
        compensate=scenario.delay_compensation,
        shared=shared_control_active(scenario),
        uplink_delay_s=scenario.delay_s,
        force_tolerance_n=scenario.assist_tolerance_ratio * target_force_n,
        torque_tolerance_n_m=scenario.assist_tolerance_ratio
        * TORQUE_TOLERANCE_ARM_M
        * target_force_n,
    )


def build_source(scenario: Scenario, source: InputSource | None) -> InputSource | None:
    """The operator's input source of a manual or hybrid run (the given one, else from
    ``scenario.operator``), unplugged and replugged as the faults say."""
    if scenario.mode not in ("manual", "hybrid"):
        return None
    if source is None:
        source = make_source(scenario, np.random.default_rng([scenario.seed, 2]))
        if scenario.mode == "hybrid" and isinstance(source, (AssistedOperator, UnassistedOperator)):
            source = HybridOperator(source, scenario.target_force_n / scenario.stiffness_n_per_m)
    disconnect_at_s = scenario.faults.device_disconnect_at_s
    if disconnect_at_s is not None:
        source = DisconnectingSource(source, disconnect_at_s, scenario.faults.device_reconnect_at_s)
    return source


def build_point_sensor(scenario: Scenario) -> PointSensor:
    """The seeded point-of-action sensor (noise and faults) of every world."""
    return PointSensor(
        scenario.measurement_noise_m,
        scenario.faults,
        np.random.default_rng(scenario.seed),
        np.random.default_rng([scenario.seed, 3]),
    )


def build_world(scenario: Scenario, setup: RunSetup) -> World:
    """The scenario's world (``world``): the kinematic one, or the MuJoCo one
    (:func:`predforce.mujoco_build.build_mujoco_world`)."""
    if scenario.world == "mujoco":
        from predforce.mujoco_build import build_mujoco_world

        return build_mujoco_world(scenario, setup)
    if scenario.world != "kinematic":
        raise ConfigError("world", scenario.world, "valid values: kinematic, mujoco")
    return build_kinematic_world(scenario, setup)


def build_kinematic_world(scenario: Scenario, setup: RunSetup) -> KinematicWorld:
    """The kinematic world: the arm at its start, the truss plant, the seeded sensor."""
    sensor = build_point_sensor(scenario)
    return KinematicWorld(
        setup.robot,
        build_plant(scenario, setup.true_path),
        sensor,
        setup.q_start,
        setup.grasp_rotation0,
        scenario.stiffness_n_per_m,
        scenario.rotational_stiffness_n_m_per_rad,
        clearance=build_clearance(scenario, setup),
    )


def build_clearance(scenario: Scenario, setup: RunSetup) -> ClearanceMonitor:
    """The world's clearance monitor: the designed bus, the true truss, the fixed bodies."""
    return ClearanceMonitor(
        setup.robot,
        SatelliteGeometry.for_path(setup.nominal_path),
        SatelliteGeometry.for_path(setup.true_path),
        obstacles_from_spec(list(scenario.fixed_bodies)),
    )


def build_links(scenario: Scenario, initial_down: object, initial_up: object) -> tuple[Link, Link]:
    """(downlink, uplink) with the scenario's delay, jitter and loss (one seeded stream)."""
    rng = np.random.default_rng([scenario.seed, 1])
    options = {"jitter_s": scenario.delay_jitter_s, "loss": scenario.packet_loss, "rng": rng}
    return (
        Link(scenario.delay_s, initial_down, **options),  # type: ignore[arg-type]
        Link(scenario.delay_s, initial_up, **options),  # type: ignore[arg-type]
    )
