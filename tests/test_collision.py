"""Collision avoidance: the arm's capsules, the pair list, the damper rows against finite
differences, an arm driven at a wall stopping clear, the logged clearance against a direct
query, the clearance invariant, and bad obstacle specs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from predforce.build import build_clearance, known_obstacles, setup_run
from predforce.control.qp import ArmController
from predforce.control.qp.collision import CollisionConstraint
from predforce.errors import ConfigError
from predforce.invariants import check_invariants, check_log
from predforce.logschema import LogTable, log_columns
from predforce.robots.arm import ROBOT_NAMES, load_robot
from predforce.robots.collision_geometry import arm_collision_model, fit_capsule
from predforce.robots.collision_scene import CollisionScene
from predforce.robots.obstacles import (
    Obstacle,
    box_obstacle,
    capsule_obstacle,
    obstacles_from_spec,
)
from predforce.scenario import load_scenario, scenario_from_dict
from predforce.simulation import simulate
from predforce.worlds.clearance import TRUSS_MEMBER_RADIUS_M, _without_handle, bus_obstacle
from predforce.worlds.satellite import SatelliteGeometry

PANDA = load_robot("panda")
TOOL_HOME = PANDA.tool_pose(PANDA.q_home).translation
NEAR_BOOM = Path(__file__).parent.parent / "experiments" / "scenarios" / "hinge-near-boom.yaml"


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    t = np.clip((points - a) @ (b - a) / max((b - a) @ (b - a), 1e-300), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * (b - a)), axis=1)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_a_fitted_capsule_holds_every_point(seed: int) -> None:
    rng = np.random.default_rng(seed)
    scale = rng.uniform(0.01, 0.3, 3)
    points = rng.normal(size=(200, 3)) * scale @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
    capsule = fit_capsule(points)
    inside = _segment_distance(points, capsule.a_m, capsule.b_m)
    assert (inside <= capsule.radius_m * (1 + 1e-9)).all()
    assert capsule.radius_m <= np.linalg.norm(points - points.mean(axis=0), axis=1).max()


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_self_pairs_exclude_one_body_adjacent_links_and_contacts_at_home(name: str) -> None:
    robot = load_robot(name)
    model = arm_collision_model(robot)
    joints = [int(o.parentJoint) for o in model.geometry_model.geometryObjects]
    assert model.self_pairs, "an arm of 6-7 joints has non-adjacent links"
    for i, j in model.self_pairs:
        a, b = joints[i], joints[j]
        assert a != b and robot.model.parents[a] != b and robot.model.parents[b] != a
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.q_home)
    scene = CollisionScene(robot, arm=model)
    assert scene.update(data).min() > 0.0  # nothing touches at home
    tool_joint = robot.model.frames[robot.tool_frame_id].parentJoint
    assert model.grasping == {i for i, j in enumerate(joints) if j == tool_joint}


def test_the_panda_srdf_disables_its_listed_pairs() -> None:
    model = arm_collision_model(PANDA)
    names = {frozenset((model.link_names[i], model.link_names[j])) for i, j in model.self_pairs}
    # panda.srdf disables link5-link7 (never in reach of each other); link0-link5 stays.
    assert frozenset(("panda_link5", "panda_link7")) not in names
    assert frozenset(("panda_link0", "panda_link5")) in names


def _rows_at(
    constraint: CollisionConstraint, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(G, the pair of each row, every pair's distance) of ``constraint`` at ``q``."""
    data = PANDA.model.createData()
    pin.computeJointJacobians(PANDA.model, data, q)
    G, _ = constraint.rows(data)
    return G.copy(), constraint.rows_pairs.copy(), constraint.scene.distances_m.copy()


def _distance_rates(
    constraint: CollisionConstraint, q: np.ndarray, v: np.ndarray, before: np.ndarray
) -> list[np.ndarray]:
    """The pairs' distance rates along ``v`` from ``q``, one-sided forward and backward."""
    eps = 1e-7
    moved = PANDA.model.createData()
    rates = []
    for sign in (1.0, -1.0):
        pin.forwardKinematics(PANDA.model, moved, pin.integrate(PANDA.model, q, sign * v * eps))
        rates.append(sign * (constraint.scene.update(moved) - before) / eps)
    return rates


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_damper_rows_match_finite_differences_of_the_distance(seed: int) -> None:
    rng = np.random.default_rng(seed)
    wall = box_obstacle("wall", [0.55, 0.0, 0.3], [0.1, 0.5, 0.4], np.eye(3))
    constraint = CollisionConstraint(PANDA, [wall], influence_distance_m=5.0, max_rows=64)
    q = np.clip(PANDA.q_home + rng.normal(0.0, 0.4, PANDA.nq), PANDA.q_min, PANDA.q_max)
    G, rows, before = _rows_at(constraint, q)
    assume((before > 0.0).all())  # (an arm inside the wall gets no rows against it)
    v = rng.normal(0.0, 1.0, PANDA.nv)
    rates = _distance_rates(constraint, q, v, before)
    used = rows >= 0
    assert used.sum() == min(constraint.scene.count, 64)
    # Where the distance is smooth (both one-sided rates agree: not where two faces or two
    # ends of a capsule are equally near; agreeing to within the tolerance checked: a pair
    # where they differ by 1.4e-5 failed at seed 1130707), d' = -G v: the row bounds the
    # closing speed.
    smooth = (np.abs(rates[0] - rates[1]) < 1e-5)[rows[used]] & (before[rows[used]] > 1e-3)
    assert smooth.mean() > 0.8
    np.testing.assert_allclose(-G[used][smooth] @ v, rates[0][rows[used]][smooth], atol=1e-5)


@pytest.mark.parametrize("solver", ["daqp", "quadprog", "osqp"])
def test_a_link_driven_at_a_wall_stops_clear_of_it(solver: str) -> None:
    wall = box_obstacle("wall", TOOL_HOME + np.array([0.25, 0.0, 0.0]), [0.1, 0.6, 0.6], np.eye(3))
    constraint = CollisionConstraint(PANDA, [wall])
    controller = ArmController(PANDA, solver=solver, collision=constraint)
    q, target = (
        PANDA.q_home.copy(),
        TOOL_HOME + np.array([0.4, 0.0, 0.0]),
    )  # the target is past the wall
    data = PANDA.model.createData()
    clearance = []
    for _ in range(2000):
        result = controller.step(q, target, None, 1e-3)
        q = controller.integrate(q, result.v, 1e-3)
        pin.forwardKinematics(PANDA.model, data, q)
        clearance.append(constraint.scene.update(data).min())
    assert min(clearance) >= 0.0
    # It got there: to the margin, or (braking within the Panda's acceleration limits from
    # up to 1 m/s) a little inside it: measured 2.9-3.4 mm of the 5 mm margin.
    assert 0.002 < clearance[-1] <= constraint.security_m + 1e-3
    assert controller.robot.tool_pose(q).translation[0] - TOOL_HOME[0] > 0.1  # and moved
    unconstrained = ArmController(PANDA, solver=solver)
    q = PANDA.q_home.copy()
    for _ in range(2000):
        q = unconstrained.integrate(q, unconstrained.step(q, target, None, 1e-3).v, 1e-3)
    pin.forwardKinematics(PANDA.model, data, q)
    assert constraint.scene.update(data).min() < -0.05  # without the rows it goes through


def test_a_hold_at_the_margin_is_reported() -> None:
    wall = box_obstacle("wall", TOOL_HOME + np.array([0.25, 0.0, 0.0]), [0.1, 0.6, 0.6], np.eye(3))
    constraint = CollisionConstraint(PANDA, [wall])
    controller = ArmController(PANDA, solver="daqp", collision=constraint)
    q, target = PANDA.q_home.copy(), TOOL_HOME + np.array([0.4, 0.0, 0.0])
    reports = []
    for _ in range(1500):
        result = controller.step(q, target, None, 1e-3)
        reports.append(constraint.observe(result.v))
        q = controller.integrate(q, result.v, 1e-3)
    messages = [r for r in reports if r is not None]
    assert len(messages) == 1 and "-wall at" in messages[0] and constraint.holding
    assert constraint.hold_cycles > 100


def test_the_logged_clearance_is_the_direct_distance() -> None:
    result = simulate(load_scenario(NEAR_BOOM).with_overrides(duration_s=0.3))
    clearance = result.log.column("clearance_m")
    assert result.log.columns[-2] == "clearance_m" and np.isfinite(clearance).all()
    boom = obstacles_from_spec(result.scenario.fixed_bodies)[0]
    model = arm_collision_model(result.robot)
    data = result.robot.model.createData()
    q = np.column_stack([result.log.column(f"q{i}") for i in range(result.robot.nq)])
    for k in (0, 150, len(q) - 1):
        pin.forwardKinematics(result.robot.model, data, q[k])
        nearest = np.inf
        for obj in model.geometry_model.geometryObjects:  # the arm against the boom alone
            placement = data.oMi[obj.parentJoint] * obj.placement
            answer = coal.DistanceResult()
            coal.distance(
                obj.geometry,
                coal.Transform3s(placement.rotation, placement.translation),
                boom.shape,
                coal.Transform3s(boom.placement.rotation, boom.placement.translation),
                coal.DistanceRequest(),
                answer,
            )
            nearest = min(nearest, answer.min_distance)
        assert clearance[k] <= nearest + 1e-9  # the boom is one of the bodies counted
    assert result.metrics["min_clearance_m"] == pytest.approx(clearance.min())


def test_the_clearance_invariant_catches_a_cut_and_a_start_inside() -> None:
    result = simulate(load_scenario("hinge-panel").with_overrides(duration_s=0.3))
    log = result.log.table
    assert check_log(result.scenario, result.robot, log) == []
    column = log_columns(result.robot.nq).index("clearance_m") - 1
    cut = log.numeric.copy()
    cut[200:, column] = -0.002
    violations = check_log(result.scenario, result.robot, LogTable(log.columns, cut))
    assert [(v.invariant, v.cycle) for v in violations] == [("clearance", 200)]
    inside = log.numeric.copy()
    inside[:, column] = np.linspace(-0.01, -0.02, len(inside))  # a scene drawn through it
    violations = check_log(result.scenario, result.robot, LogTable(log.columns, inside))
    assert [(v.invariant, v.cycle) for v in violations] == [("clearance", 0)]


@pytest.mark.parametrize(
    ("entry", "field"),
    [
        ({"type": "cone", "center_m": [0, 0, 0]}, "fixed_bodies[0].type"),
        ({"type": "box", "center_m": [0, 0, 0]}, "fixed_bodies[0].size_m"),
        ({"type": "box", "center_m": [0, 0, 0], "size_m": [0.1, 0, 0.1]}, "fixed_bodies[0].size_m"),
        ({"type": "sphere", "center_m": [0, 0], "radius_m": 0.1}, "fixed_bodies[0].center_m"),
        ({"type": "sphere", "center_m": [0, 0, 0], "radius_m": -0.1}, "fixed_bodies[0].radius_m"),
        ({"type": "sphere", "center_m": [0, "x", 0], "radius_m": 0.1}, "fixed_bodies[0].center_m"),
        ({"type": "capsule", "from_m": [0, 0, 0], "radius_m": 0.1}, "fixed_bodies[0].to_m"),
        (
            {"type": "sphere", "center_m": [0, 0, 0], "radius_m": 0.1, "size_m": 1},
            "fixed_bodies[0].size_m",
        ),
        ("box", "fixed_bodies[0]"),
    ],
)
def test_a_bad_fixed_body_is_a_config_error_naming_it(entry: object, field: str) -> None:
    with pytest.raises(ConfigError) as error:
        scenario_from_dict({"path": load_scenario(None).path, "fixed_bodies": [entry]})
    assert error.value.field == field


def test_fixed_bodies_must_be_a_list() -> None:
    with pytest.raises(ConfigError, match="fixed_bodies"):
        obstacles_from_spec({"type": "box"})


def test_near_the_boom_the_rows_keep_clear_where_the_box_qp_cuts_in() -> None:
    scenario = load_scenario(NEAR_BOOM)
    run = simulate(scenario)
    on = run.metrics
    off = simulate(scenario.with_overrides(collision_avoidance=False)).metrics
    assert off["min_clearance_m"] < -0.01  # measured -14 mm: the elbow through the boom
    assert on["min_clearance_m"] >= 0.0  # measured +5 mm (the 5 mm margin)
    assert on["completed"] and off["completed"]
    assert check_invariants(run) == []  # accelerations within Franka's limits, clear
    # Measured 1.1e-3 (off: 1.1e-5): the elbow held at the margin for 3 s, going round
    # the boom through the redundancy, costs the tool a few um of lag.
    assert on["normal_force_ratio"] <= 2e-3
    assert on["collision_hold_cycles"] > 1000


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.01, 0.5))
def test_the_rows_in_use_come_first_and_the_rest_are_padded(seed: int, reach_m: float) -> None:
    # The controller's row braking and the hold check read only the first row_count rows.
    rng = np.random.default_rng(seed)
    wall = box_obstacle("wall", [0.55, 0.0, 0.3], [0.1, 0.5, 0.4], np.eye(3))
    constraint = CollisionConstraint(PANDA, [wall])
    data = PANDA.model.createData()
    for _ in range(3):  # the padding of a cycle with fewer rows than the last one too
        q = np.clip(PANDA.q_home + rng.normal(0.0, 0.4, PANDA.nq), PANDA.q_min, PANDA.q_max)
        pin.computeJointJacobians(PANDA.model, data, q)
        G, h = constraint.rows(data, reach_m)
        k = constraint.row_count
        distances, pairs = constraint.scene.distances_m, constraint.rows_pairs
        assert 0 <= k <= constraint.max_rows
        assert (pairs[:k] >= 0).all() and (pairs[k:] == -1).all()
        assert (distances[pairs[:k]] < max(constraint.influence_m, reach_m)).all()
        np.testing.assert_array_equal(constraint.row_distances_m[:k], distances[pairs[:k]])
        assert np.isinf(constraint.row_distances_m[k:]).all()
        assert not G[k:].any() and (h[k:] == 1.0).all()
        v = rng.normal(0.0, 1.0, PANDA.nv)
        pair = constraint.binding(v)
        assert pair == -1 or pair in pairs[:k]


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_rows_against_a_body_carried_by_the_tool_match_finite_differences(seed: int) -> None:
    """Both bodies of a pair move (a grasped structure rides on the tool's joint): the row
    is n^T (J_a(p_a) - J_b(p_b)), checked against the distance's finite differences."""
    rng = np.random.default_rng(seed)
    tool_joint = int(PANDA.model.frames[PANDA.tool_frame_id].parentJoint)
    plate = Obstacle(
        "plate",
        coal.Box(0.3, 0.3, 0.01),
        pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.25])),
        tool_joint,
    )
    constraint = CollisionConstraint(PANDA, [plate], influence_distance_m=5.0, max_rows=64)
    assert tool_joint not in constraint.scene.pair_joints[constraint.scene.pair_obstacles >= 0, 0]
    q = np.clip(PANDA.q_home + rng.normal(0.0, 0.3, PANDA.nq), PANDA.q_min, PANDA.q_max)
    G, rows, before = _rows_at(constraint, q)
    assume((before > 1e-3).all())
    v = rng.normal(0.0, 1.0, PANDA.nv)
    rates = _distance_rates(constraint, q, v, before)
    used = rows >= 0
    smooth = (np.abs(rates[0] - rates[1]) < 1e-4)[rows[used]]
    assert smooth.mean() > 0.8
    np.testing.assert_allclose(-G[used][smooth] @ v, rates[0][rows[used]][smooth], atol=2e-5)


@pytest.mark.parametrize("carried", [True, False])
def test_a_start_inside_a_carried_body_keeps_its_rows_no_closer(carried: bool) -> None:
    """A box through link 5 at the start: carried by the tool (the grasped structure's
    box, the controller's own conservative model) every pair keeps its row, the one inside
    "no closer" (h = 0); fixed in the world (a drawn scene that cannot be right) none has
    one. (Without the carried rows, a Panda whose link2 started inside the truss's box, 3.7
    mm from the true members, went 2.5 mm into them: the fuzz's per-pair clearance.)"""
    q = PANDA.q_home
    data = PANDA.model.createData()
    pin.computeJointJacobians(PANDA.model, data, q)
    link5 = int(PANDA.model.getJointId("panda_joint5"))
    tool_joint = int(PANDA.model.frames[PANDA.tool_frame_id].parentJoint)
    centre = data.oMi[link5].translation
    if carried:
        placement = data.oMi[tool_joint].inverse() * pin.SE3(np.eye(3), centre)
        box = Obstacle("box", coal.Box(0.05, 0.05, 0.05), placement, tool_joint)
    else:
        box = box_obstacle("box", centre, np.full(3, 0.05), np.eye(3))
    constraint = CollisionConstraint(PANDA, [box], self_collision=False, influence_distance_m=1.0)
    _, h = constraint.rows(data)
    distances = constraint.scene.distances_m
    assert (distances < 0.0).any()  # the box cuts the arm at the start
    k = constraint.row_count
    if carried:
        inside = distances[constraint.rows_pairs[:k]] < 0.0
        assert k > 0 and inside.any()
        assert (h[:k][inside] == 0.0).all()  # no closer: never deeper
    else:
        assert k == 0
    report = constraint.observe(np.zeros(PANDA.nv)) or ""
    assert report.startswith("collision: the arm starts inside")
    assert ("no rows against box" in report) != carried


def test_the_controller_knows_the_grasped_truss_less_its_handle_riding_on_the_tool() -> None:
    """The box the controller gets holds every designed member but the handle, at the start
    grasp, and moves with the tool (it is on the tool's joint, not the world)."""
    scenario = load_scenario("hinge-panel")
    setup = setup_run(scenario)
    truss = known_obstacles(scenario, setup)[-1]
    robot = setup.robot
    assert truss.name == "truss"
    assert truss.joint == robot.model.frames[robot.tool_frame_id].parentJoint
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, setup.q_start)
    box = data.oMi[truss.joint] * truss.placement
    geometry = SatelliteGeometry.for_path(setup.nominal_path)
    members = geometry.members
    handle = np.linalg.norm(members[:, 1] - geometry.path.point(0.0), axis=1) < 1e-9
    local = (members[~handle].reshape(-1, 3) - box.translation) @ box.rotation
    assert (np.abs(local) <= np.asarray(truss.shape.halfSide) + 1e-9).all()
    grasp = (geometry.path.point(0.0) - box.translation) @ box.rotation
    assert (np.abs(grasp) > np.asarray(truss.shape.halfSide) + 0.05).any()  # handle left out


def _members_moved_one_by_one(scenario_name: str, robot_name: str) -> tuple[Any, ...]:
    """(the world's monitor, the scene it replaced, the run's set-up): in that scene every
    truss member is an obstacle of the world, placed by ``motion * member``
    (``move_obstacle``), and every pair is read."""
    scenario = load_scenario(scenario_name).with_overrides(robot=robot_name)
    setup = setup_run(scenario)
    members = [
        capsule_obstacle(f"truss{i}", a, b, TRUSS_MEMBER_RADIUS_M)
        for i, (a, b) in enumerate(_without_handle(SatelliteGeometry.for_path(setup.true_path)))
    ]
    fixed = [bus_obstacle(SatelliteGeometry.for_path(setup.nominal_path))]
    arm = arm_collision_model(setup.robot)
    exempt = {len(fixed) + i: arm.grasping for i in range(len(members))}
    one_by_one = CollisionScene(
        setup.robot, fixed + members, exempt=exempt, fixed_links=True, arm=arm
    )
    return build_clearance(scenario, setup), one_by_one, setup


@pytest.mark.parametrize(
    ("scenario_name", "robot_name"),
    [("hinge-panel", "panda"), ("coilable-mast", "ur5"), ("hinge-panel-vertical", "xarm7")],
)
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), fraction=st.floats(0.0, 1.0))
def test_the_carried_truss_gives_the_clearance_of_members_moved_one_by_one(
    scenario_name: str, robot_name: str, seed: int, fraction: float
) -> None:
    """The monitor's truss on one carrier joint and its nearest pair from pinocchio's
    search: the same distance and pair, bit for bit, as every member moved and every pair
    read, at random joints and arc lengths (the logged ``clearance_m`` depends on it)."""
    monitor, one_by_one, setup = _members_moved_one_by_one(scenario_name, robot_name)
    robot = setup.robot
    assert monitor.scene.pair_names == one_by_one.pair_names
    s_m = fraction * setup.true_path.length_m
    motion = pin.SE3(*setup.true_path.rigid_transform(s_m))
    for k, obstacle in enumerate(one_by_one.obstacles):
        if obstacle.name.startswith("truss"):
            one_by_one.move_obstacle(k, motion * obstacle.placement)
    rng = np.random.default_rng(seed)
    q = np.clip(setup.q_start + rng.normal(0.0, 0.3, robot.nq), robot.q_min, robot.q_max)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    distances = one_by_one.update(data)
    nearest = int(np.argmin(distances))
    assert monitor.clearance(q, s_m) == (distances[nearest], one_by_one.pair_names[nearest])


def test_the_scene_clearance_is_the_smallest_distance_bit_for_bit() -> None:
    """clearance() reads only the nearest pair: the same (distance, pair) as every pair
    read, bit for bit. Two scenes, one call each per configuration: coal starts a pair's
    search from its last result, so a second call on the same scene may differ in the
    last bits."""
    wall = box_obstacle("wall", np.array([0.5, 0.0, 0.4]), np.array([0.05, 1.0, 1.0]), np.eye(3))
    nearest_only, every_pair = CollisionScene(PANDA, [wall]), CollisionScene(PANDA, [wall])
    data = PANDA.model.createData()
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = np.clip(PANDA.q_home + rng.normal(0.0, 0.5, PANDA.nq), PANDA.q_min, PANDA.q_max)
        pin.forwardKinematics(PANDA.model, data, q)
        distances = every_pair.update(data)
        assert nearest_only.clearance(data) == (distances.min(), int(np.argmin(distances)))


def test_the_monitor_reports_nan_joints_as_a_nan_clearance() -> None:
    """Not as a contact: at NaN placements coal answers some pairs with 0."""
    scenario = load_scenario("hinge-panel")
    monitor = build_clearance(scenario, setup_run(scenario))
    distance, pair = monitor.clearance(np.full(PANDA.nq, np.nan), 0.1)
    assert np.isnan(distance) and pair == monitor.scene.pair_names[0]
