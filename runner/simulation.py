"""The closed loop in simulation: plant -> measurement -> command source -> QP -> arm.

One control cycle of length ``dt_s``, at time ``t = k dt_s``:

1. the truss plant gives the point of action Pt (and the grasp orientation); the
   measurement adds seeded noise and, stamped with the command in force, crosses the
   downlink (``delay_s`` late, plus jitter and loss: :class:`~predforce.control.delay.Link`);
2. the ground station pairs it with the Pc in force then and computes the assist marks;
   the mode's command source computes the target command Pd (manual: the operator or
   device drives Pc by rate control; auto on board: from the undelayed measurement);
3. the command moves from the last command toward Pd, rate-limited, and crosses the
   uplink (``delay_s`` late; not at all for the on-board generator);
4. the joint-velocity QP moves the arm toward the received command; q integrates and the
   tool position FK(q) is the command position Pc in force;
5. the applied force F = fp (Pc - Pt) and the torque k_rot log(R_tool R_grasp^T) are
   logged and drive the plant through the cycle.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from predforce.control.assist import AssistCues, AssistStation, DeviceMapping, StationView
from predforce.control.delay import CommandHistory, SentCommand, Telemetry
from predforce.control.devices.base import InputSource
from predforce.control.filtering import PointFilter
from predforce.control.hybrid import HybridCommander
from predforce.control.measurement_guard import FAULT_REASONS, MeasurementGuard
from predforce.control.modes import (
    CommandGenerator,
    CommandTarget,
    ForceAccommodationGenerator,
    Measurement,
    ModelBasedGenerator,
    PredictiveForceGenerator,
)
from predforce.control.modes.manual import RateControl
from predforce.control.qp import ArmController, solve_ik
from predforce.control.rule import RateLimit, step_toward, turn_toward
from predforce.control.supervisor import (
    CAUSES,
    Action,
    SafetySupervisor,
    SupervisorInput,
    SupervisorLimits,
    event_records,
    supervisor_limits,
)
from predforce.control.switch import CommandSwitch, SwitchParams
from predforce.control.tangent import TangentEstimator, make_estimator
from predforce.errors import ConfigError, UnreachableError
from predforce.metrics import compute_metrics
from predforce.robots.arm import Robot, load_robot
from predforce.robots.paths import ConstraintPath, path_from_spec
from predforce.run_record import RunRecord
from predforce.runlog import ASSIST_COLUMNS, HYBRID_COLUMNS, RunLog
from predforce.scenario import Scenario
from predforce.worlds.faulty_device import DisconnectingSource
from predforce.worlds.link import Link
from predforce.worlds.model_error import perturb_path_spec
from predforce.worlds.operators import (
    OPERATOR_MODELS,
    AssistedOperator,
    OperatorParams,
    UnassistedOperator,
)
from predforce.worlds.scripted_operator import HybridOperator
from predforce.worlds.sensor import PointSensor
from predforce.worlds.start_configs import outside_limits_start, singular_start
from predforce.worlds.truss import TrussPlant

REACH_CHECK_SAMPLES = 9
REACH_CHECK_SPACING_M = 0.02
"""The reach check solves the IK at >= REACH_CHECK_SAMPLES points, at most this far apart."""
TORQUE_TOLERANCE_ARM_M = 0.1
"""Torque tolerance of the assist = force tolerance times this lever arm [m]."""


@dataclass
class RunResult:
    """Everything a run produced: the metrics, the log and the objects that made them."""

    scenario: Scenario
    metrics: dict[str, Any]
    log: RunLog
    robot: Robot
    true_path: ConstraintPath
    nominal_path: ConstraintPath
    wall_time_s: float


class CycleState(NamedTuple):
    """What one control cycle produced, handed to an observer (e.g. a live viewer).

    Arrays are copies the observer may keep.
    """

    t_s: float
    s_m: float
    p_act: np.ndarray
    p_cmd: np.ndarray
    p_target: np.ndarray
    force_n: np.ndarray
    torque_n_m: np.ndarray
    tangent: np.ndarray
    q: np.ndarray
    mode: str
    cues: AssistCues | None = None
    """The assist marks (device frame) the ground station showed this cycle."""
    deflection: np.ndarray | None = None
    """The device deflections (6,) in manual mode, else None."""
    device_to_command: np.ndarray | None = None
    """The device -> command mapping R_dc (3x3) the marks were expressed with."""


@dataclass
class _Setup:
    robot: Robot
    nominal_path: ConstraintPath
    true_path: ConstraintPath
    q_start: np.ndarray
    grasp_rotation0: np.ndarray


def robot_base_pose(scenario: Scenario) -> pin.SE3:
    """The robot base's placement in the world from the scenario."""
    rpy = np.deg2rad(np.asarray(scenario.robot_base_rpy_deg, float))
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.asarray(scenario.robot_base_position_m, float))


def build_paths(scenario: Scenario) -> tuple[ConstraintPath, ConstraintPath]:
    """(nominal path as designed, true path the plant follows)."""
    nominal = path_from_spec(scenario.path)
    error = scenario.model_error
    if error.is_zero:
        return nominal, nominal
    true_spec = perturb_path_spec(
        scenario.path, error.axis_tilt_deg, error.radius_error_ratio, error.offset_m
    )
    return nominal, path_from_spec(true_spec, field="path (with model_error)")


def build_plant(scenario: Scenario, true_path: ConstraintPath) -> TrussPlant:
    """The truss plant of a scenario on its true path."""
    return TrussPlant(
        true_path,
        damping_n_s_per_m=scenario.damping_n_s_per_m,
        friction_n=scenario.friction_n,
        latch_release_force_n=scenario.latch_release_force_n,
        jam_at_s_m=scenario.jam_at_s_m,
    )


def _setup(scenario: Scenario) -> _Setup:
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
    return _Setup(robot, nominal, true_path, q_start, grasp_rotation0)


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


def _initial_tangent(scenario: Scenario, setup: _Setup) -> np.ndarray:
    initial_tangent = (
        np.asarray(scenario.initial_tangent, float)
        if scenario.initial_tangent is not None
        else setup.nominal_path.tangent(0.0)
    )
    return initial_tangent / np.linalg.norm(initial_tangent)


def _estimator(scenario: Scenario, setup: _Setup) -> TangentEstimator:
    params = {"noise_m": scenario.measurement_noise_m, **scenario.estimator_params}
    return make_estimator(
        scenario.estimator, initial_tangent=_initial_tangent(scenario, setup), **params
    )


def _generator(scenario: Scenario, setup: _Setup) -> CommandGenerator | None:
    """The automatic or baseline source (None in manual mode).

    The automatic generator aims from the measurement it gets (lead 0): on board that is
    the undelayed Pt; on the ground with compensation the station's prediction replaces it.
    """
    initial_tangent = _initial_tangent(scenario, setup)
    if scenario.mode == "manual":
        return None
    if scenario.mode in ("auto", "hybrid"):
        return PredictiveForceGenerator(
            _estimator(scenario, setup),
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
            scenario.target_force_n * initial_tangent, scenario.stiffness_n_per_m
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
    if scenario.operator in OPERATOR_MODELS:
        params = OperatorParams()
        if scenario.operator == "assisted":
            return AssistedOperator(
                params,
                scenario.dt_s,
                scenario.manual_max_speed_m_per_s,
                rate,
                rng,
                2.0 * scenario.delay_s,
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
            2.0 * scenario.delay_s,
        )
    from predforce.control.devices import open_device

    return open_device(scenario.operator)


_REJECT_CODES = {reason: i + 1 for i, reason in enumerate((*FAULT_REASONS, "duplicate"))}
GATE_NOISE_SIGMAS = 8.5
"""Jump gate allowance per noise sigma: the difference of two noisy samples has sigma
sqrt(2) per axis, so 8.5 sigmas are 6 of its sigmas (chi with 3 degrees of freedom)."""
FROZEN_AFTER_SAMPLES = 10
"""A noisy sensor repeating a bit-identical point this many times is taken as frozen."""

CUE_LOG_EVERY = 10
"""Cycles between refreshes of the logged assist cues when no operator or viewer uses them."""


def simulate(
    scenario: Scenario,
    out_dir: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    observer: Callable[[CycleState], None] | None = None,
    source: InputSource | None = None,
) -> RunResult:
    """Run one scenario in closed loop; write log.csv and metrics.json to ``out_dir`` if given.

    Args:
        scenario: a validated scenario.
        out_dir: folder for ``log.csv`` (streamed) and ``metrics.json`` (atomic).
        progress: called as ``progress(cycle, total_cycles)`` every 100 cycles.
        observer: called every cycle with a :class:`CycleState` (keep it cheap: it runs
            inside the control loop).
        source: the manual input source (default: from ``scenario.operator``); a live
            source (a person) paces the loop to the wall clock.
    """
    wall_start = time.perf_counter()
    setup = _setup(scenario)
    robot, true_path = setup.robot, setup.true_path
    dt_s = scenario.dt_s
    total_cycles = math.floor(scenario.duration_s / dt_s + 1e-9)
    rng = np.random.default_rng(scenario.seed)
    link_rng = np.random.default_rng([scenario.seed, 1])
    generator = _generator(scenario, setup)
    manual = scenario.mode == "manual"
    hybrid = scenario.mode == "hybrid"
    onboard = scenario.generator_placement == "onboard" and generator is not None
    if (manual or hybrid) and source is None:
        source = make_source(scenario, np.random.default_rng([scenario.seed, 2]))
        if hybrid and scenario.operator in OPERATOR_MODELS:
            source = HybridOperator(source, scenario.target_force_n / scenario.stiffness_n_per_m)
    disconnect_at_s = scenario.faults.device_disconnect_at_s
    if source is not None and disconnect_at_s is not None:
        source = DisconnectingSource(source, disconnect_at_s, scenario.faults.device_reconnect_at_s)
    rate_control = RateControl(
        min(scenario.manual_max_speed_m_per_s, scenario.max_command_speed_m_per_s),
        scenario.max_command_rate_rad_per_s,
    )
    controller = ArmController(robot, solver=scenario.solver)
    plant = build_plant(scenario, true_path)
    rate = RateLimit(scenario.max_command_speed_m_per_s, scenario.max_command_rate_rad_per_s)
    max_step_m, max_turn_rad = rate.max_step_m(dt_s), rate.max_turn_rad(dt_s)
    point_filter = PointFilter(dt_s, scenario.measurement_noise_m)
    sensor = PointSensor(
        scenario.measurement_noise_m,
        scenario.faults,
        rng,
        np.random.default_rng([scenario.seed, 3]),
    )
    sensor_guard = _measurement_guard(scenario)

    record = (  # writes scenario.json now and metrics.json as the run goes
        RunRecord(out_dir, scenario, robot.name, partial(_metrics, scenario, setup))
        if out_dir is not None
        else None
    )
    log = RunLog(
        robot.nq,
        path=None if record is None else record.log_path,
        on_flush=None if record is None else record.checkpoint,
    )
    model, data = robot.model, robot.model.createData()
    q = setup.q_start.copy()
    pin.framesForwardKinematics(model, data, q)
    p_sent = data.oMf[robot.tool_frame_id].translation.copy()
    rotation_sent = data.oMf[robot.tool_frame_id].rotation.copy()
    stiffness = scenario.stiffness_n_per_m
    k_rot = scenario.rotational_stiffness_n_m_per_rad
    length_m = true_path.length_m
    delay_s = scenario.delay_s
    history = CommandHistory(4.0 * (delay_s + scenario.delay_jitter_s) + 1.0)
    received = SentCommand(-dt_s, p_sent.copy(), rotation_sent.copy())
    history.append(received)
    first = plant.state
    link_options: dict[str, Any] = {
        "jitter_s": scenario.delay_jitter_s,
        "loss": scenario.packet_loss,
        "rng": link_rng,
    }
    downlink = Link(
        delay_s,
        Telemetry(0.0, first.point, first.rotation @ setup.grasp_rotation0, received.stamp_s),
        **link_options,
    )
    uplink = Link(delay_s, received, **link_options)
    station = AssistStation(
        _estimator(scenario, setup),
        device_mapping(scenario),
        history,
        target_force_n=scenario.target_force_n,
        stiffness_n_per_m=stiffness,
        rotational_stiffness_n_m_per_rad=k_rot,
        compensate=scenario.delay_compensation,
        force_tolerance_n=scenario.assist_tolerance_ratio * scenario.target_force_n,
        torque_tolerance_n_m=scenario.assist_tolerance_ratio
        * TORQUE_TOLERANCE_ARM_M
        * scenario.target_force_n,
    )
    station_target = (
        scenario.mode == "auto" and not onboard and scenario.delay_compensation and delay_s > 0
    )
    qp_failures = 0
    events: list[str] = []
    interrupted: str | None = None
    failure: BaseException | None = None
    row = np.empty(len(log.columns) - 1)
    nq = robot.nq
    a0 = 23 + nq  # first assist column
    deflection = np.zeros(6)
    # The assist station feeds the operator and the compensated ground generator, and its
    # pairing matters under delay: then it runs every cycle. Otherwise (no delay, no
    # operator, no viewer) its cues are only logged, refreshed every few cycles.
    cue_every = (
        1
        if (manual or hybrid or station_target or delay_s > 0 or observer is not None)
        else CUE_LOG_EVERY
    )
    h0 = a0 + len(ASSIST_COLUMNS)  # first hybrid column
    c0 = h0 + len(HYBRID_COLUMNS)  # first command column
    row[h0:] = 0.0
    commander = _hybrid_commander(scenario, generator, robot, q, source) if hybrid else None
    onboard_measured = (0.0, first.point, first.rotation @ setup.grasp_rotation0)
    target = CommandTarget(p_sent, rotation_sent, _initial_tangent(scenario, setup), False)
    sensor_guard.anchor(-dt_s, first.point)  # the grasp point is known at the start
    # The ground's stale clock starts when the first sample can arrive over the link.
    last_stamp_s, last_arrival_s = 0.0, delay_s + scenario.delay_jitter_s
    was_stale = False
    device_events = 0
    stale_cycles = 0
    supervisor = (
        SafetySupervisor(_supervisor_limits(scenario), robot.q_min, robot.q_max)
        if scenario.supervised and (scenario.mode in ("auto", "manual"))
        else None
    )
    force, torque, qp_ok = np.zeros(3), np.zeros(3), True
    p_arm, rotation_arm = p_sent.copy(), rotation_sent.copy()  # the arm's command
    loop_start = time.perf_counter()
    pace = source is not None and source.live
    try:
        for k in range(total_cycles):
            t_s = k * dt_s
            if pace:
                lag_s = loop_start + t_s - time.perf_counter()
                if lag_s > 0:
                    time.sleep(lag_s)
            state = plant.state
            p_act = state.point
            rotation_grasp = state.rotation @ setup.grasp_rotation0
            t_meas, p_raw = sensor.read(t_s, p_act)
            rejected = sensor_guard.check(t_meas, p_raw)
            row[c0 + 3] = 0 if rejected is None else _REJECT_CODES[rejected]
            if rejected is None:
                p_meas = point_filter.update(p_raw)
                onboard_measured = (t_meas, p_meas, rotation_grasp)
                downlink.send(t_s, Telemetry(t_meas, p_meas, rotation_grasp, received.stamp_s))
            telemetry = downlink.receive(t_s)
            if onboard:
                stale = sensor_guard.stale(t_s)
            else:  # the link delivers only guarded samples, newest first: watch arrivals
                if telemetry.t_s > last_stamp_s:
                    last_stamp_s, last_arrival_s = telemetry.t_s, t_s
                stale = t_s - last_arrival_s > sensor_guard.stale_timeout_s
            if stale != was_stale:
                was_stale = stale
                events.append(
                    f"t={t_s:.3f} s: "
                    + ("measurement stale: command held" if stale else "measurement back")
                )
            refresh_cues = k % cue_every == 0
            if refresh_cues:
                view = station.update(t_s, telemetry)
            device_ok = True
            if source is not None:
                reading = source.read_input(t_s, view)
                if reading.event is not None:
                    device_ok = False
                    device_events += 1
                    events.append(f"t={t_s:.3f} s: {reading.event}")
                deflection = reading.deflection
                p_manual, rotation_manual = rate_control.step(
                    p_sent, rotation_sent, reading, view.device_to_command, dt_s
                )
                if commander is not None:
                    measured = onboard_measured if onboard else telemetry[:3]
                    target = commander.target(
                        t_s,
                        p_sent,
                        rotation_sent,
                        (p_manual, rotation_manual),
                        reading,
                        Measurement(*measured),
                        view,
                        state.latched,
                        state.at_end,
                    )
                else:
                    target = CommandTarget(
                        p_manual, rotation_manual, view.tangent, view.tangent_valid
                    )
            elif stale:
                target = CommandTarget(p_sent, rotation_sent, target.tangent, False)
                stale_cycles += 1
            elif station_target:
                target = CommandTarget(
                    view.target_command(p_sent, scenario.target_force_n, stiffness),
                    view.rotation_ahead,
                    view.tangent,
                    view.tangent_valid,
                )
            else:
                measured = onboard_measured if onboard else telemetry[:3]
                target = generator.target(Measurement(*measured))
            p_sent = step_toward(p_sent, target.p_target, max_step_m)
            row[c0 + 4] = stale and source is None
            rotation_sent = turn_toward(rotation_sent, target.rotation_target, max_turn_rad)
            sent = SentCommand(t_s, p_sent, rotation_sent)
            history.append(sent)
            if onboard:
                received = sent
            else:
                uplink.send(t_s, sent)
                received = uplink.receive(t_s)
            # On board: the arm's own rate limit (a lossy uplink delivers jumps) and, in auto
            # and manual, the supervisor next to the arm, acting without the uplink's delay.
            p_arm_next = step_toward(p_arm, received.p_cmd, max_step_m)
            rotation_arm_next = turn_toward(rotation_arm, received.rotation_cmd, max_turn_rad)
            if supervisor is not None:
                stop = source is not None and reading.buttons.stop
                check = SupervisorInput(t_s, force, torque, q, qp_ok, t_s, False, True, stop)
                action, row[h0 + 3] = _supervise(supervisor, check, events)
                row[h0 + 2] = action
                if action == Action.RELAX:  # toward zero force and torque, rate-limited
                    p_arm_next = step_toward(p_arm, onboard_measured[1], max_step_m)
                    rotation_arm_next = turn_toward(rotation_arm, onboard_measured[2], max_turn_rad)
                elif action != Action.NONE:
                    p_arm_next, rotation_arm_next = p_arm, rotation_arm
            p_arm, rotation_arm = p_arm_next, rotation_arm_next
            row[c0 : c0 + 3] = p_arm
            result = controller.step(q, p_arm, rotation_arm, dt_s)
            qp_ok = result.success
            if not qp_ok:
                qp_failures += 1
            q = pin.integrate(model, q, result.v * dt_s)
            pin.framesForwardKinematics(model, data, q)
            tool = data.oMf[robot.tool_frame_id]
            p_cmd = tool.translation
            force = stiffness * (p_cmd - p_act)
            torque = k_rot * pin.log3(tool.rotation @ rotation_grasp.T)
            row[0] = t_s
            row[1] = state.s_m
            row[2:5] = p_act
            row[5:8] = p_cmd
            row[8:11] = target.p_target
            row[11:14] = force
            row[14 : 14 + nq] = q
            row[14 + nq : 17 + nq] = target.tangent
            row[17 + nq] = target.tangent_valid
            row[18 + nq] = result.success
            row[19 + nq] = state.latched
            row[20 + nq : a0] = torque
            if refresh_cues:
                _assist_row(row, a0, view, deflection, device_ok)
            if commander is not None:
                commander.observe(force, torque, q, result.success)
                row[h0:c0] = commander.log_values()
                log.append(commander.source.value, row)
            else:
                log.append(scenario.mode, row)
            if observer is not None:
                observer(
                    CycleState(
                        t_s,
                        state.s_m,
                        p_act.copy(),
                        p_cmd.copy(),
                        target.p_target.copy(),
                        force,
                        torque,
                        target.tangent.copy(),
                        q.copy(),
                        scenario.mode,
                        view.cues,
                        deflection.copy() if manual else None,
                        view.device_to_command,
                    )
                )
            if progress is not None and k % 100 == 0:
                progress(k, total_cycles)
            if scenario.stop_on_completion and (
                commander.finished(t_s) if commander is not None else state.s_m >= 0.99 * length_m
            ):
                break
            plant.step(force, torque, dt_s)
    except BaseException as error:
        failure = error
        interrupted = f"{type(error).__name__}: {error}".rstrip(": ")
    finally:
        loop_s = time.perf_counter() - loop_start
        log.close()
        if source is not None:
            source.close()
    metrics = _metrics(scenario, setup, log)
    metrics.update(
        {
            "mode": scenario.mode,
            "robot": robot.name,
            "scenario": scenario.name,
            "cycles": len(log),
            "qp_failures": qp_failures,
            "interrupted": interrupted is not None,
            "interrupt_reason": interrupted,
            "wall_time_s": time.perf_counter() - wall_start,
            "loop_cycles_per_s": len(log) / loop_s if loop_s > 0 else None,
            "operator": scenario.operator if manual or hybrid else None,
            "packets_lost": downlink.lost + uplink.lost,
            "device_events": device_events,
            "measurement_rejected": {
                reason: count
                for reason, count in sensor_guard.rejected.items()
                if reason in FAULT_REASONS
            },
            "stale_hold_cycles": stale_cycles,
            "events": events[:100],
            "checkpoint": False,
        }
    )
    if commander is not None:
        metrics.update(commander.summary())
    elif supervisor is not None:
        metrics["supervisor_events"] = event_records(supervisor.events)
    if record is not None:
        record.finish(metrics)
    result_obj = RunResult(
        scenario, metrics, log, robot, true_path, setup.nominal_path, metrics["wall_time_s"]
    )
    if failure is not None:
        raise failure
    return result_obj


def _supervisor_limits(scenario: Scenario) -> SupervisorLimits:
    """The supervisor limits of the scenario's profile and override fields."""
    return supervisor_limits(
        scenario.supervisor_profile,
        force_limit_n=scenario.force_limit_n,
        torque_limit_n_m=scenario.torque_limit_n_m,
        stale_timeout_s=scenario.stale_timeout_s,
    )


def _supervise(
    supervisor: SafetySupervisor, check: SupervisorInput, events: list[str]
) -> tuple[Action, int]:
    """The on-board supervisor's action this cycle and the ``sup_event`` log code.

    RELAX aims the arm's command at the measured Pt and grasp orientation (zero force and
    torque), HOLD and STOP keep it where it is (auto and manual modes).
    """
    action, new = supervisor.check(check)
    events.extend(str(event) for event in new)
    return action, CAUSES.index(new[0].cause) + 1 if new else 0


def _measurement_guard(scenario: Scenario) -> MeasurementGuard:
    """The guard of the sensor samples; its stale timeout is the supervisor profile's (or
    ``stale_timeout_s``)."""
    return MeasurementGuard(
        max_point_speed_m_per_s=scenario.max_point_speed_m_per_s,
        gate_m=scenario.measurement_gate_m + GATE_NOISE_SIGMAS * scenario.measurement_noise_m,
        stale_timeout_s=_supervisor_limits(scenario).stale_timeout_s,
        frozen_after=FROZEN_AFTER_SAMPLES if scenario.measurement_noise_m > 0 else 0,
    )


def _hybrid_commander(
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
    limits = _supervisor_limits(scenario)
    return HybridCommander(
        CommandSwitch(params, scenario.target_force_n, scenario.dt_s),
        generator,
        SafetySupervisor(limits, robot.q_min, robot.q_max),
        scenario.stiffness_n_per_m,
        q0.copy(),
        notify=getattr(source, "observe_switch", None),
    )


def _assist_row(
    row: np.ndarray, a0: int, view: StationView, deflection: np.ndarray, device_ok: bool
) -> None:
    """Fill the ASSIST_COLUMNS of a log row from the station view."""
    cues = view.cues
    row[a0] = view.t_meas_s
    row[a0 + 1 : a0 + 4] = view.d_paired
    row[a0 + 4 : a0 + 7] = cues.cancel.motion
    row[a0 + 7] = cues.cancel.satisfied
    row[a0 + 8 : a0 + 11] = cues.drive.direction
    row[a0 + 11] = cues.drive.amount
    row[a0 + 12] = cues.drive.satisfied
    row[a0 + 13 : a0 + 16] = cues.torque_cancel.motion
    row[a0 + 16] = cues.torque_cancel.satisfied
    row[a0 + 17 : a0 + 23] = deflection
    row[a0 + 23] = device_ok


def _metrics(scenario: Scenario, setup: _Setup, log: RunLog) -> dict[str, Any]:
    numeric = log.numeric
    nq = setup.robot.nq
    return compute_metrics(
        setup.true_path,
        t_s=numeric[:, 0],
        s_m=numeric[:, 1],
        force_n=numeric[:, 11:14],
        q=numeric[:, 14 : 14 + nq],
        q_min=setup.robot.q_min,
        q_max=setup.robot.q_max,
        target_force_n=scenario.target_force_n,
    )
