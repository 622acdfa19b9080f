"""Whole-loop property-based fuzzing: random paths, parameters, delays, switches and faults.

Every generated scenario is run in closed loop and its log checked against every invariant
of :mod:`predforce.invariants` (no NaN, joint position, speed and acceleration limits,
clearance never below zero, command step within the rate limit, force above the
supervisor's limit no longer than its reaction, one row per cycle). A scenario the
validation rejects (a random path out of reach, a spline with a kink) must be rejected
with a ConfigError, and is counted, not run.

The scene drawn for a random path is a guess (worlds/satellite.py), and a faulty start (a
joint held past its limit, a singular pose) may put the arm inside it or inside itself
from the first cycle: on such a run the clearance is judged pair by pair. A body of the
world's scene that the arm starts inside (the bus, a fixed body, the truss: any of its
members) is left out: drawn through the arm, it cannot be right (the controller has no
rows against a fixed body it starts inside either); every other pair clear at the start
must stay clear (the arm's own pairs and the other bodies).

``pytest -m slow tests/test_fuzz.py -s`` runs 1,300 scenarios (at least 1,000 of them in
closed loop, the rest rejected at validation) and prints the tally; the default run checks
a fixed sample of 25.
"""

from __future__ import annotations

from collections import Counter
from functools import cache

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from predforce.build import build_clearance, setup_run
from predforce.errors import ConfigError
from predforce.invariants import CLEARANCE_TOLERANCE_M, Violation, check_invariants
from predforce.robots.arm import load_robot
from predforce.scenario import scenario_from_dict
from predforce.simulation import RunResult, simulate
from predforce.worlds.clearance import ClearanceMonitor

ROBOTS = ("panda", "ur5", "ur10", "xarm7")
TALLY: Counter[str] = Counter()


@cache
def _home_tool_position(robot_name: str) -> tuple[float, float, float]:
    robot = load_robot(robot_name)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_home)
    return tuple(data.oMf[robot.tool_frame_id].translation)


def _unit(draw: st.DrawFn) -> list[float]:
    v = np.array([draw(st.floats(-1, 1)) for _ in range(3)])
    while np.linalg.norm(v) < 0.1:
        v = v + np.array([0.0, 0.0, 0.5])
    return list(v / np.linalg.norm(v))


@st.composite
def paths(draw: st.DrawFn, center: tuple[float, float, float]) -> dict:
    """A random smooth path near the robot's home tool point (arc, line or spline)."""
    c = np.array(center)
    offset = np.array([draw(st.floats(-0.08, 0.08)) for _ in range(3)])
    start = c + offset
    kind = draw(st.sampled_from(["hinge", "slide", "spline"]))
    if kind == "slide":
        return {
            "type": "slide",
            "start": list(start),
            "direction": _unit(draw),
            "length_m": draw(st.floats(0.05, 0.3)),
        }
    if kind == "hinge":
        axis = np.array(_unit(draw))
        radius_m = draw(st.floats(0.08, 0.6))
        across = np.cross(axis, _unit(draw))
        if np.linalg.norm(across) < 1e-3:
            across = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
        across /= np.linalg.norm(across)
        return {
            "type": "hinge",
            "axis_point": list(start + radius_m * across),
            "axis_direction": list(axis),
            "start_point": list(start),
            "sweep_deg": draw(st.floats(10.0, 60.0)),
        }
    count = draw(st.integers(3, 5))
    heading = np.array(_unit(draw))
    points = [start]
    for _ in range(count - 1):
        turn = np.array([draw(st.floats(-0.4, 0.4)) for _ in range(3)])
        heading = heading + turn
        heading /= np.linalg.norm(heading)
        points.append(points[-1] + draw(st.floats(0.03, 0.1)) * heading)
    return {"type": "spline", "points": [list(p) for p in points]}


@st.composite
def scenarios(draw: st.DrawFn) -> dict:
    """A random scenario: robot, path, mode, loop parameters, link, switch and faults."""
    robot = draw(st.sampled_from(ROBOTS))
    mode = draw(st.sampled_from(["auto", "auto", "hybrid", "manual"]))
    dt_s = draw(st.sampled_from([0.001, 0.002]))
    delay_s = draw(st.sampled_from([0.0, 0.0, 0.005, 0.02, 0.05]))
    faults: dict = {}
    if draw(st.booleans()):
        faults["outlier_rate"] = draw(st.floats(0.0, 0.05))
        faults["nan_rate"] = draw(st.floats(0.0, 0.02))
    if draw(st.integers(0, 4)) == 0:
        faults["freeze_at_s"] = draw(st.floats(0.0, 0.5))
        faults["freeze_for_s"] = draw(st.floats(0.01, 0.5))
        faults["freeze_kind"] = draw(st.sampled_from(["stamp", "value"]))
    start = draw(st.sampled_from(["ik"] * 8 + ["singular", "outside-limits"]))
    if start != "ik":
        faults["start"] = start
    if mode != "auto" and draw(st.integers(0, 3)) == 0:
        at_s = draw(st.floats(0.0, 0.5))
        faults["device_disconnect_at_s"] = at_s
        faults["device_reconnect_at_s"] = at_s + draw(st.floats(0.01, 0.5))
    data = {
        "robot": robot,
        "path": draw(paths(_home_tool_position(robot))),
        "mode": mode,
        "estimator": draw(st.sampled_from(["circle", "window", "displacement"])),
        "stiffness_n_per_m": draw(st.floats(500.0, 5000.0)),
        "target_force_n": draw(st.floats(2.0, 15.0)),
        "damping_n_s_per_m": draw(st.floats(50.0, 500.0)),
        "friction_n": draw(st.floats(0.0, 2.0)),
        "measurement_noise_m": draw(st.sampled_from([0.0, 0.0, 1e-4, 5e-4, 1e-3])),
        "delay_s": delay_s,
        "delay_jitter_s": draw(st.sampled_from([0.0, 0.0, 0.005])) if delay_s else 0.0,
        "packet_loss": draw(st.sampled_from([0.0, 0.0, 0.05, 0.2])),
        "generator_placement": draw(st.sampled_from(["ground", "onboard"])),
        "dt_s": dt_s,
        "duration_s": draw(st.floats(0.3, 0.8)),
        "seed": draw(st.integers(0, 2**16)),
        "faults": faults,
    }
    if mode == "hybrid":
        data["handover_time_s"] = draw(st.floats(0.0, 0.3))
        data["hybrid_dead_band"] = draw(st.floats(0.0, 0.5))
        data["switch_min_travel_m"] = draw(st.floats(0.0, 0.02))
    if draw(st.integers(0, 5)) == 0:
        data["jam_at_s_m"] = draw(st.floats(0.0, 0.02))
    return data


def _first_pair_into_contact(monitor: ClearanceMonitor, result: RunResult) -> int | None:
    """The first logged cycle at which a judged pair (clear at the start, not against a
    body the arm starts inside) is closer than zero (less the clearance invariant's
    tolerance), recomputed from the logged joints and arc length; None when none is."""
    joints, arc_m = result.log.table.joints, result.log.table["s"]
    # The body of each pair (-1: the arm's own pair); the truss's members are one body.
    names = [obstacle.name for obstacle in monitor.scene.obstacles]
    first_member = next((k for k, name in enumerate(names) if name.startswith("truss")), -1)
    bodies = monitor.scene.pair_obstacles.copy()
    if first_member >= 0:
        bodies[bodies >= first_member] = first_member
    judged: np.ndarray | None = None
    for cycle, (q, s_m) in enumerate(zip(joints, arc_m, strict=True)):
        monitor.clearance(q, float(s_m))
        distances_m = monitor.scene.distances_m
        if judged is None:
            inside = distances_m < 0.0
            drawn_through = np.isin(bodies, bodies[inside & (bodies >= 0)]) & (bodies >= 0)
            judged = ~inside & ~drawn_through
        elif np.any(distances_m[judged] < -CLEARANCE_TOLERANCE_M):
            return cycle
    return None


def _run_and_check(data: dict) -> None:
    try:
        scenario = scenario_from_dict(data)
        setup = setup_run(scenario)
        # The scene drawn for a random path is a guess (worlds/satellite.py): one through the
        # arm's start is not the controller's cut (the built-ins' scenes start clear:
        # tests/test_start_clearance.py); the clearance is then judged pair by pair.
        monitor = build_clearance(scenario, setup)
        start_inside = monitor.clearance(setup.q_start, 0.0)[0] < 0.0
        result = simulate(scenario)
    except ConfigError as error:
        # Validation, not a crash: out of reach, a kink, an unreachable faulty start.
        assert error.field  # names the field
        TALLY["rejected at validation"] += 1
        return
    violations = check_invariants(result)
    if start_inside:
        violations = [v for v in violations if v.invariant != "clearance"]
        cycle = _first_pair_into_contact(monitor, result)
        if cycle is not None:
            violations.append(Violation("clearance", cycle, "a pair clear at the start cuts in"))
        TALLY["clearance judged pair by pair (start inside the scene)"] += 1
    else:
        TALLY["clearance judged from the log"] += 1
    if np.isfinite(result.robot.a_max).all() and len(result.log) >= 3:
        TALLY["joint accelerations judged"] += 1
    TALLY["runs"] += 1
    TALLY["cycles checked"] += len(result.log)
    TALLY["invariant violations"] += len(violations)
    assert violations == [], (violations, data)
    assert result.metrics["cycles"] == len(result.log)


_COMMON = {
    "deadline": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
    "database": None,
}


@settings(max_examples=25, derandomize=True, **_COMMON)
@given(scenarios())
def test_random_closed_loop_runs_keep_every_invariant(data: dict) -> None:
    _run_and_check(data)


@pytest.mark.slow
@settings(max_examples=1300, **_COMMON)
@given(scenarios())
def test_thousand_random_closed_loop_runs_keep_every_invariant(data: dict) -> None:
    _run_and_check(data)


@pytest.mark.slow
def test_the_thousand_were_runs_not_rejections() -> None:
    """About 12 % of random scenarios are rejected at validation: 1,300 give >= 1,000 runs,
    each with its joint accelerations and its clearance judged."""
    if TALLY["runs"] == 0:
        pytest.skip("run with the test above")
    assert TALLY["runs"] >= 1000
    assert TALLY["joint accelerations judged"] == TALLY["runs"]
    judged = TALLY["clearance judged from the log"]
    assert judged + TALLY["clearance judged pair by pair (start inside the scene)"] == TALLY["runs"]


@pytest.fixture(scope="module", autouse=True)
def _report() -> None:
    """Print the tally of the fuzz runs (``-s`` shows it)."""
    yield
    if TALLY:
        print("\nfuzz tally: " + ", ".join(f"{k} {v}" for k, v in sorted(TALLY.items())))
