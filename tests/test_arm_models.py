"""Tests of robots/arm.py: any arm (example-robot-data, URDF, pin.Model), presets, errors,
continuous joints through the QP, metrics and invariants, the scenario's robot field and
closed-loop runs on example-robot-data arms."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from predforce.control.qp import ArmController, solve_ik
from predforce.errors import ConfigError
from predforce.metrics import outside_limits
from predforce.robots.arm import (
    DEFAULT_VELOCITY_LIMIT_RAD_PER_S,
    PRESETS,
    ROBOT_NAMES,
    ArmSpec,
    arm_spec,
    load_robot,
    robot_urdf,
)
from predforce.run_record import RunRecord
from predforce.scenario import load_scenario, scenario_from_dict, scenario_to_dict

# The table of the robots/arm.py docstring (as it was in robots/registry.py).
UR_TCP = "robotiq_2f85_tcp"
"""The UR presets carry a Robotiq 2F-85; the point of action is its TCP."""
PRESET_TABLE: dict[str, tuple[tuple[float, ...], tuple[float, float, float], str, int]] = {
    "panda": ((0, -0.785, 0, -2.356, 0, 1.571, 0.785), (0.307, 0.000, 0.487), "panda_hand_tcp", 7),
    "ur5": ((-0.245, -1.685, 1.757, -1.643, -1.571, 0), (0.451, 0.000, 0.251), UR_TCP, 6),
    "ur10": ((-0.334, -1.888, 2.183, -1.865, -1.571, 0), (0.500, 0.000, 0.300), UR_TCP, 6),
    "xarm7": ((0, -0.075, 0, 1.085, 0, 1.16, 0), (0.451, 0.000, 0.400), "link_eef", 7),
}

# Example-robot-data arms with 6 or 7 joints: tool frame, locked joints and a home
# configuration (tool well inside reach, Jacobian well conditioned, joints >= 0.4 rad
# inside their limits), found by a search over configurations then checked closed loop.
ARMS: dict[str, dict[str, Any]] = {
    "ur3_limited": {
        "example_robot_data": "ur3_limited",
        "tool_frame": "tool0",
        "q_home": {
            "shoulder_pan_joint": 1.08,
            "shoulder_lift_joint": 1.35,
            "elbow_joint": 2.0,
            "wrist_1_joint": -1.63,
            "wrist_2_joint": -1.48,
            "wrist_3_joint": -0.74,
        },
    },
    "z1": {
        "example_robot_data": "z1",
        "tool_frame": "gripperStator",
        "locked_joints": ["jointGripper"],
        "q_home": {
            "joint1": -0.96,
            "joint2": 2.22,
            "joint3": -0.95,
            "joint4": 0.35,
            "joint5": -0.07,
            "joint6": -0.05,
        },
    },
    "kinova": {  # joints 1, 4 and 6 are continuous
        "example_robot_data": "kinova",
        "tool_frame": "j2s6s200_end_effector",
        "q_home": {
            "j2s6s200_joint_1": 1.24,
            "j2s6s200_joint_2": 2.54,
            "j2s6s200_joint_3": 5.05,
            "j2s6s200_joint_4": -0.15,
            "j2s6s200_joint_5": 2.52,
            "j2s6s200_joint_6": -2.97,
        },
    },
    "bravo7_no_ee": {  # joints 1, 4 and 6 are continuous, without velocity limits
        "example_robot_data": "bravo7_no_ee",
        "tool_frame": "contact_point",
        "q_home": {
            "joint1": 2.98,
            "joint2": 2.61,
            "joint3": 1.51,
            "joint4": 0.16,
            "joint5": 2.03,
            "joint6": 0.84,
        },
    },
    "talos_arm": {
        "example_robot_data": "talos_arm",
        "tool_frame": "gripper_left_base_link",
        "locked_joints": ["gripper_left_joint"],
        "q_home": {
            "arm_left_2_joint": 0.71,
            "arm_left_3_joint": 1.63,
            "arm_left_4_joint": -1.93,
            "arm_left_5_joint": 1.14,
            "arm_left_6_joint": 0.47,
            "arm_left_7_joint": 0.08,
        },
    },
}
RATIO_BOUND = 0.015
"""normal_force_ratio bound of the closed-loop runs: about 2x the measured 0.0070-0.0073
(panda on the same hinge: 0.0070)."""


def hinge_at_home(robot_field: Any, radius_m: float = 0.1) -> dict[str, Any]:
    """A vertical hinge of ``radius_m`` whose start is the tool position at q_home, the
    axis toward the base (so the arc stays in reach)."""
    robot = load_robot(robot_field)
    start = robot.tool_pose(robot.q_home).translation
    toward = -start[:2] / np.linalg.norm(start[:2])
    axis = start + radius_m * np.array([toward[0], toward[1], 0.0])
    return {
        "type": "hinge",
        "axis_point": axis.round(4).tolist(),
        "axis_direction": [0.0, 0.0, 1.0],
        "start_point": start.round(4).tolist(),
        "sweep_deg": 90.0,
    }


def continuous_model() -> pin.Model:
    """A 4-dof arm built in Python: revolute z (limited), continuous y, revolute y
    (limited), continuous z; a tool OP frame 0.1 m past the last joint."""
    model = pin.Model()
    model.name = "toy"
    parent = 0
    joints = [
        ("base_yaw", pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1]))),
        ("shoulder", pin.JointModelRUBY(), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1]))),
        ("elbow", pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3]))),
        ("wrist", pin.JointModelRUBZ(), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3]))),
    ]
    for name, joint, placement in joints:
        parent = model.addJoint(parent, joint, placement, name)
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"{name}_link", parent, pin.SE3.Identity(), pin.FrameType.BODY))
    model.addFrame(
        pin.Frame(
            "tool",
            parent,
            pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1])),
            pin.FrameType.OP_FRAME,
        )
    )
    # Limits of the revolute joints; the continuous ones get Pinocchio's defaults.
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for name, lo, hi in (("base_yaw", -1.5, 1.5), ("elbow", 0.2, 2.5)):
        index = model.idx_qs[model.getJointId(name)]
        lower[index], upper[index] = lo, hi
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper
    model.velocityLimit = np.array([2.0, 0.0, math.inf, 1.5])  # 0 and inf: no limit given
    return model


# ----------------------------------------------------------------------------- presets


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_presets_match_the_table(name: str) -> None:
    q_home, tool_position, tool_frame, nq = PRESET_TABLE[name]
    robot = load_robot(name)
    assert robot.name == name and robot.tool_frame_name == tool_frame
    assert robot.nq == robot.nv == nq
    assert robot.q_home.tolist() == [float(v) for v in q_home]
    assert np.allclose(robot.tool_pose(robot.q_home).translation, tool_position, atol=6e-4)
    model = robot.model
    assert np.array_equal(robot.q_min, model.lowerPositionLimit)
    assert np.array_equal(robot.q_max, model.upperPositionLimit)
    assert np.array_equal(robot.dof_q_min, robot.q_min)
    assert np.array_equal(robot.dof_q_index, np.arange(nq))
    acceleration, jerk = DATA_SHEET_LIMITS[name]
    assert robot.a_max == pytest.approx(acceleration, rel=1e-12)
    assert robot.j_max == pytest.approx(jerk, rel=1e-12)


DATA_SHEET_LIMITS = {
    # Franka's FCI limits of ddq and dddq per joint.
    "panda": (
        [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
        [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0],
    ),
    # UR's own MoveIt figure; no jerk figure published.
    "ur5": ([5.0] * 6, [np.inf] * 6),
    "ur10": ([5.0] * 6, [np.inf] * 6),
    # UFACTORY: 1146 deg/s^2 (its jerk figure is its trajectory generator's, not applied).
    "xarm7": ([1146.0 * np.pi / 180.0] * 7, [np.inf] * 7),
}


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_preset_equals_its_mapping_form(name: str) -> None:
    """The mapping form of a preset gives the very same model and home (bit for bit)."""
    preset = load_robot(name)
    mapping = PRESETS[name].to_dict()
    assert mapping["example_robot_data"] == name
    again = load_robot(mapping)
    assert again.name == name
    for key in ("q_home", "q_min", "q_max", "v_max"):
        assert np.array_equal(getattr(preset, key), getattr(again, key))
    assert preset.tool_frame_id == again.tool_frame_id
    assert np.array_equal(
        preset.tool_pose(preset.q_home).homogeneous, again.tool_pose(again.q_home).homogeneous
    )


def test_panda_fingers_are_locked_at_their_home_value() -> None:
    spec = PRESETS["panda"].to_dict()
    closed = load_robot(spec)
    opened = load_robot({**spec, "q_home": {**spec["q_home"], "panda_finger_joint1": 0.04}})
    names = [frame.name for frame in closed.model.frames]
    finger = names.index("panda_leftfinger")
    assert closed.nq == opened.nq == 7
    assert not np.allclose(
        closed.model.frames[finger].placement.translation,
        opened.model.frames[finger].placement.translation,
    )


# ----------------------------------------------------------------------------- errors


def _error(robot: Any) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_robot(robot)
    return info.value


def test_wrong_tool_frame_lists_the_frames() -> None:
    error = _error({"example_robot_data": "ur5", "tool_frame": "flange"})
    assert error.field == "robot.tool_frame" and error.value == "flange"
    assert "tool0" in error.reason and "wrist_3_link" in error.reason


@pytest.mark.parametrize(
    ("key", "value", "field"),
    [
        ("locked_joints", ["elbow"], "robot.locked_joints"),
        ("q_home", {"elbow": 1.0}, "robot.q_home"),
        ("velocity_limit_rad_per_s", {"elbow": 1.0}, "robot.velocity_limit_rad_per_s"),
        ("acceleration_limit_rad_per_s2", {"elbow": 1.0}, "robot.acceleration_limit_rad_per_s2"),
    ],
)
def test_wrong_joint_names_list_the_joints(key: str, value: Any, field: str) -> None:
    error = _error({"example_robot_data": "ur5", key: value})
    assert error.field == field and error.value == "elbow"
    assert "elbow_joint" in error.reason and "shoulder_pan_joint" in error.reason


def test_a_limit_of_a_locked_joint_is_an_error() -> None:
    spec = {**PRESETS["panda"].to_dict(), "velocity_limit_rad_per_s": {"panda_finger_joint1": 1}}
    error = _error(spec)
    assert error.field == "robot.velocity_limit_rad_per_s"
    assert error.value == "panda_finger_joint1"


def test_unknown_example_robot_data_name_lists_the_names() -> None:
    error = _error({"example_robot_data": "ur42"})
    assert error.field == "robot.example_robot_data" and error.value == "ur42"
    assert "ur3_limited" in error.reason and "z1" in error.reason


def test_unknown_robot_string_lists_presets_and_forms() -> None:
    error = _error("r2d2")
    assert error.field == "robot"
    assert "panda" in error.reason and ".urdf" in error.reason and "ur3_limited" in error.reason


def test_missing_urdf_and_package_dir(tmp_path: Path) -> None:
    error = _error({"urdf": str(tmp_path / "arm.urdf")})
    assert error.field == "robot.urdf"
    assert _error(str(tmp_path / "arm.urdf")).field == "robot.urdf"
    urdf, _ = _ur5_urdf()
    error = _error({"urdf": urdf, "package_dirs": [str(tmp_path / "nowhere")]})
    assert error.field == "robot.package_dirs"


def test_q_home_outside_limits_names_the_joint() -> None:
    error = _error({"example_robot_data": "ur3_limited", "q_home": {"elbow_joint": 3.5}})
    assert error.field == "robot.q_home.elbow_joint" and error.value == 3.5
    # kinova's joint 2 has limits [0.82, 5.46]: its neutral 0 is outside, so it must be given.
    error = _error({"example_robot_data": "kinova"})
    assert error.field.startswith("robot.q_home.j2s6s200_joint_")
    assert "give a home value" in error.reason


@pytest.mark.parametrize(
    ("mapping", "field"),
    [
        ({"example_robot_data": "ur5", "colour": "red"}, "robot.colour"),
        ({"example_robot_data": "ur5", "urdf": "a.urdf"}, "robot"),
        ({}, "robot"),
        ({"example_robot_data": "ur5", "q_home": {"elbow_joint": "1"}}, "robot.q_home.elbow_joint"),
        ({"example_robot_data": "ur5", "locked_joints": "elbow_joint"}, "robot.locked_joints"),
        (
            {"example_robot_data": "ur5", "velocity_limit_rad_per_s": 0},
            "robot.velocity_limit_rad_per_s",
        ),
        ({"example_robot_data": "ur5", "package_dirs": ["."]}, "robot.package_dirs"),
        ({"example_robot_data": "ur5", "tool_frame": 3}, "robot.tool_frame"),
    ],
)
def test_bad_mappings_name_the_field(mapping: dict[str, Any], field: str) -> None:
    assert _error(mapping).field == field


def test_scenario_rejects_a_bad_robot_at_load() -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario().with_overrides(robot={"example_robot_data": "ur5", "tool_frame": "x"})
    assert info.value.field == "robot.tool_frame"


# ----------------------------------------------------------------------------- sources


def _ur5_urdf() -> tuple[str, str]:
    robot = load_robot("ur5")
    return robot.urdf_path, robot.package_dir


def test_urdf_path_with_package_dirs_gives_the_same_arm() -> None:
    urdf, package_dir = _ur5_urdf()
    spec = PRESETS["ur5"].to_dict()
    del spec["example_robot_data"], spec["name"]
    robot = load_robot({**spec, "urdf": urdf, "package_dirs": [package_dir]})
    preset = load_robot("ur5")
    assert robot.name == "ur5_robot" and Path(robot.urdf_path).samefile(urdf)
    assert robot.package_dirs == (package_dir,)
    for key in ("q_home", "q_min", "q_max", "v_max"):
        assert np.array_equal(getattr(preset, key), getattr(robot, key))
    geometry = pin.buildGeomFromUrdf(
        robot.model, robot.urdf_path, pin.GeometryType.VISUAL, package_dirs=[package_dir]
    )
    assert geometry.ngeoms > 0  # the meshes resolve from package_dirs
    # A bare .urdf path is a robot name too (the CLI's --robot), tool frame by default.
    assert load_robot(urdf).tool_frame_name == "tool0"


def test_example_robot_data_ur3_is_a_ur5() -> None:
    """example-robot-data 5.0's ``ur3`` loads the UR5 URDF: the run records say so."""
    assert Path(robot_urdf("ur3")).name == "ur5_robot.urdf"
    assert Path(robot_urdf("ur3_limited")).name == "ur3_joint_limited_robot.urdf"
    assert Path(robot_urdf("ur3_gripper")).name.startswith("ur3")


def test_run_record_names_the_urdf(tmp_path: Path) -> None:
    scenario = load_scenario().with_overrides(robot=ARMS["ur3_limited"])
    record = RunRecord(tmp_path, scenario, "ur3_limited", lambda log: {})
    record.finish({"robot": "ur3_limited"})
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["robot_urdf"].endswith("ur3_joint_limited_robot.urdf")
    saved = json.loads((tmp_path / "scenario.json").read_text())
    assert saved["robot"] == scenario.robot


def test_scenario_round_trip_keeps_the_mapping() -> None:
    scenario = load_scenario().with_overrides(robot=ARMS["z1"])
    assert isinstance(scenario.robot, dict)
    assert scenario.robot["locked_joints"] == ["jointGripper"]
    data = json.loads(json.dumps(scenario_to_dict(scenario)))
    again = scenario_from_dict(data)
    assert again.robot == scenario.robot
    assert arm_spec(again.robot) == arm_spec(ARMS["z1"])
    assert load_scenario().with_overrides(robot="ur3_limited").robot == "ur3_limited"


def test_pin_model_with_continuous_joints() -> None:
    model = continuous_model()
    robot = load_robot(ArmSpec(model=model, tool_frame="tool", q_home={"elbow": 1.0}))
    assert robot.name == "toy" and (robot.nq, robot.nv) == (6, 4)
    assert robot.joint_names == ("base_yaw", "shoulder", "elbow", "wrist")
    assert robot.continuous.tolist() == [False, True, False, True]
    assert robot.dof_q_min.tolist() == [-1.5, -math.inf, 0.2, -math.inf]
    assert np.all(np.isinf(robot.q_min[[1, 2, 4, 5]])) and np.all(np.isfinite(robot.q_min[[0, 3]]))
    assert robot.v_max.tolist() == [2.0, DEFAULT_VELOCITY_LIMIT_RAD_PER_S, 1.0, 1.5]
    assert robot.urdf_path == "" and robot.within_limits(robot.q_home)
    assert np.array_equal(model.velocityLimit, [2.0, 0.0, math.inf, 1.5])  # not modified
    overridden = load_robot(
        ArmSpec(model=model, q_home={"elbow": 1.0}, velocity_limit_rad_per_s={"shoulder": 0.3})
    )
    assert overridden.v_max[1] == 0.3 and overridden.tool_frame_name == "tool"


# ----------------------------------------------------------------------------- continuous


def _toy_robot() -> Any:
    return load_robot(ArmSpec(model=continuous_model(), tool_frame="tool", q_home={"elbow": 1.0}))


def test_qp_step_on_continuous_joints_respects_limits() -> None:
    """Drive the toy arm around a target far away: no NaN, the limited joints stay inside,
    every speed within its limit, the continuous joints cross +-pi freely."""
    robot = _toy_robot()
    controller = ArmController(robot, solver="daqp")
    q = robot.with_dof(robot.q_home, 1, 3.0)  # shoulder near +pi
    dt_s = 0.01
    angles = []
    for k in range(600):
        target = np.array([0.4 * math.cos(k / 60), 0.4 * math.sin(k / 60), 0.3])
        result = controller.step(q, target, None, dt_s)
        assert result.success and np.all(np.isfinite(result.v))
        problem = result.problem
        assert np.all(problem.lower <= problem.upper) and np.all(np.isfinite(problem.lower))
        assert np.all(np.abs(result.v) <= robot.v_max + 1e-9)
        q = controller.integrate(q, result.v, dt_s)
        assert np.all(np.isfinite(q)) and robot.within_limits(q, 1e-9)
        angles.append(robot.dof_positions(q))
    angles = np.array(angles)
    limited = ~robot.continuous
    assert np.all(angles[:, limited] >= robot.dof_q_min[limited] - 1e-9)
    assert np.all(angles[:, limited] <= robot.dof_q_max[limited] + 1e-9)
    steps = robot.dof_steps(np.array([robot.with_dof(q, 1, a) for a in (3.1, -3.1)]))
    assert steps[0, 1] == pytest.approx(2 * math.pi - 6.2)  # wrapped across +-pi


def test_ik_and_posture_on_a_continuous_arm() -> None:
    robot = load_robot(ARMS["kinova"])
    assert robot.nq == 9 and robot.nv == 6
    assert np.all(np.isinf(robot.q_min[:2]))  # joint 1's (cos, sin): no limit
    pose = robot.tool_pose(robot.q_home)
    target = pose.translation + np.array([0.03, -0.02, 0.02])
    q = solve_ik(robot, target, pose.rotation)
    assert np.linalg.norm(robot.tool_pose(q).translation - target) < 1e-5
    assert robot.within_limits(q)
    # The posture term uses pin.difference: at q_home with the tool on target, v = 0.
    result = ArmController(robot, solver="daqp").step(robot.q_home, pose.translation, None)
    assert np.allclose(result.v, 0.0, atol=1e-9)


def test_acceleration_limit_bounds_the_change_of_speed() -> None:
    spec = {**ARMS["ur3_limited"], "acceleration_limit_rad_per_s2": 5.0}
    robot = load_robot(spec)
    controller = ArmController(robot, solver="daqp")
    q, dt_s = robot.q_home.copy(), 1e-3
    target = robot.tool_pose(q).translation + np.array([0.05, 0.0, 0.0])
    previous = np.zeros(robot.nv)
    for _ in range(50):
        result = controller.step(q, target, None, dt_s)
        assert np.all(np.abs(result.v - previous) <= 5.0 * dt_s + 1e-9)
        previous = result.v
        q = controller.integrate(q, result.v, dt_s)
    assert np.abs(previous).max() > 0.1  # it does speed up


def test_unlimited_joints_never_violate() -> None:
    q = np.array([[0.0, 5.0, -1e300], [2.0, 0.0, 0.0]])
    lower = np.array([-1.0, -np.inf, -1.79e308])
    upper = np.array([1.0, np.nan, 1.79e308])
    assert outside_limits(q, lower, upper).tolist() == [False, True]


# ----------------------------------------------------------------------------- closed loop


def _closed_loop(name: str, collision_avoidance: bool = False) -> dict[str, Any]:
    """The default hinge moved to the arm's home tool point. The QP's collision rows are
    off by default here: the bus drawn for such a path is a guess (worlds/satellite.py)
    that some of these arms' links must cut (measured, rows on: ur3_limited's upper arm
    held at 7 mm from the bus for the rest of the run, where the box QP cuts 32 mm in;
    bravo7's link3-link5 held at the margin, normal_force_ratio 0.026); the hold is the
    reported outcome (``test_a_path_through_the_drawn_bus_is_held_and_reported``)."""
    from predforce.invariants import check_invariants
    from predforce.simulation import simulate

    field = ARMS[name]
    scenario = load_scenario().with_overrides(
        robot=field, path=hinge_at_home(field), collision_avoidance=collision_avoidance
    )
    result = simulate(scenario)
    # Clearance is not judged here: with the rows off these arms pass through the scene
    # guessed for a moved path (the presets start clear of the built-ins' scenes and keep
    # clear, tests/test_start_clearance.py and the whole-arm study).
    violations = [v for v in check_invariants(result) if v.invariant != "clearance"]
    assert violations == []
    return result.metrics


def test_a_start_inside_the_drawn_scene_is_reported_and_the_arm_held() -> None:
    """ur3_limited (no gripper) on the hinge moved to its home starts with its wrist 47 mm
    inside the box the controller knows around the grasped panel (the scene is a guess for
    a moved path): reported, and the box's rows (the grasped structure's, kept "no closer"
    for a pair inside at the start) hold the wrist where it started rather than let it go
    deeper. (Before, with no rows against that box, the self rows held the arm at
    base_link-wrist_1_link instead.)"""
    metrics = _closed_loop("ur3_limited", collision_avoidance=True)
    assert any("the arm starts inside (wrist_2_link-truss -47 mm" in e for e in metrics["events"])
    assert not any("no rows against truss" in e for e in metrics["events"])
    holds = [e for e in metrics["events"] if "collision hold: wrist_2_link-truss" in e]
    assert holds and metrics["collision_hold_cycles"] > 10_000  # held, not cut
    # Measured: -46.7 mm at the deepest, the start's -47.4 mm: never deeper.
    assert metrics["min_clearance_m"] > -0.0475
    assert not metrics["completed"]


@pytest.mark.parametrize("name", sorted(ARMS))
def test_closed_loop_on_example_robot_data_arms(name: str) -> None:
    """Measured normal_force_ratio (all complete in 3.47 s): ur3_limited 0.0071, z1 0.0071,
    kinova 0.0070, bravo7_no_ee 0.0073, talos_arm 0.0070 (panda on the same hinge: 0.0070).
    Under a second each, so not marked slow."""
    metrics = _closed_loop(name)
    assert metrics["completed"] is True
    assert metrics["normal_force_ratio"] < RATIO_BOUND
    assert metrics["joint_limit_violations"] == 0
    assert metrics["robot"] == name
