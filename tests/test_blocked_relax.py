"""A relax that a joint at its limit blocks: the grasp orientation is released, then a stop.

The examples are the slow fuzz's (tests/test_fuzz.py) failures before the fix: a Panda
started with joint 4 (index 3) 0.05 rad past its lower limit (``faults: {start:
outside-limits}``), its elbow folded. The grasp pose at Pt needs that joint farther out: at
the limit the other six joints' Jacobian has a smallest singular value of 0.0105 (0.10 for
all seven), the QP's recovery of the joint drags the tool off Pt, the force rises past the
20 N limit, and the relax, aiming at Pt with the grasp orientation, held 9.4 mm off Pt
(22-25 N) for 0.02 rad of orientation to the end of the run. Pt alone is reachable with the
orientation 0.07 rad off: the relax now aims at the position alone and ends in a stop.

The drawn scene of these random paths cuts the faulty start (and the start's own link2 and
link5 overlap): the clearance invariant's violation at cycle 0 is the start's, not judged
(as in the fuzz).
"""

from __future__ import annotations

import numpy as np
import pytest

from predforce.control.supervisor import PROFILES, Action, SafetySupervisor, SupervisorInput
from predforce.invariants import check_invariants
from predforce.scenario import scenario_from_dict
from predforce.simulation import RunResult, simulate

LIMIT_N = PROFILES["lab-arm"].force_limit_n

# The fuzz's first failure: manual, slide along +z, 1 mm noise, 5 % packet loss.
MANUAL_SLIDE = {
    "robot": "panda",
    "path": {
        "type": "slide",
        "start": [0.30701957005161057, -2.69e-16, 0.48686955827664447],
        "direction": [0.0, 0.0, 1.0],
        "length_m": 0.25,
    },
    "mode": "manual",
    "estimator": "circle",
    "stiffness_n_per_m": 2395.0,
    "target_force_n": 3.0,
    "damping_n_s_per_m": 50.0,
    "friction_n": 0.0,
    "measurement_noise_m": 0.001,
    "delay_s": 0.0,
    "delay_jitter_s": 0.0,
    "packet_loss": 0.05,
    "generator_placement": "ground",
    "dt_s": 0.001,
    "duration_s": 0.5,
    "seed": 0,
    "faults": {"start": "outside-limits"},
    "jam_at_s_m": 0.0,
}

# The same in auto mode on a spline, with outliers and a frozen stream (found by a survey of
# the fuzz's generator, 1,300 examples run to the end rather than to the first failure).
AUTO_SPLINE = {
    "robot": "panda",
    "path": {
        "type": "spline",
        "points": [
            [0.3788300382970534, -2.6918058064639175e-16, 0.4402244387346066],
            [0.34286266380581165, -0.0435252740903118, 0.47371909911711413],
            [0.3035939041158426, -0.09104566035338682, 0.5184171719746256],
        ],
    },
    "mode": "auto",
    "estimator": "window",
    "stiffness_n_per_m": 4474.048140135532,
    "target_force_n": 13.517290211098553,
    "damping_n_s_per_m": 500.0,
    "friction_n": 1.0210926548696369,
    "measurement_noise_m": 0.0,
    "delay_s": 0.05,
    "delay_jitter_s": 0.0,
    "packet_loss": 0.0,
    "generator_placement": "ground",
    "dt_s": 0.001,
    "duration_s": 1.0,
    "seed": 4309,
    "faults": {
        "outlier_rate": 0.03382774186730365,
        "nan_rate": 1e-07,
        "freeze_at_s": 5e-324,
        "freeze_for_s": 0.13878417200771387,
        "freeze_kind": "stamp",
        "start": "outside-limits",
    },
}


# Hybrid (the supervisor on the ground, its release sent up with the command), a hinge.
HYBRID_HINGE = {
    "robot": "panda",
    "path": {
        "type": "hinge",
        "axis_point": [0.2009629679046212, 0.015285551858994878, 0.43916975905166744],
        "axis_direction": [1.9754815973e-313, -0.5939102242076613, 0.8045313204478776],
        "start_point": [0.375080416941829, 0.015285551858994878, 0.43916975905166744],
        "sweep_deg": 14.135557626387266,
    },
    "mode": "hybrid",
    "estimator": "circle",
    "stiffness_n_per_m": 3854.0571671529224,
    "target_force_n": 12.453367461529961,
    "damping_n_s_per_m": 479.36363937760945,
    "friction_n": 2.0,
    "measurement_noise_m": 0.0005,
    "delay_s": 0.02,
    "delay_jitter_s": 0.0,
    "packet_loss": 0.05,
    "generator_placement": "onboard",
    "dt_s": 0.001,
    "duration_s": 0.7784581451565069,
    "seed": 163,
    "faults": {
        "outlier_rate": 2.220446049250313e-16,
        "nan_rate": 1e-09,
        "start": "outside-limits",
        "device_disconnect_at_s": 0.16817340734115507,
        "device_reconnect_at_s": 0.3270129640404894,
    },
    "handover_time_s": 0.16830920156534435,
    "hybrid_dead_band": 0.2883712935248158,
    "switch_min_travel_m": 1.1125369292536007e-308,
}


def _force(result: RunResult) -> np.ndarray:
    return np.linalg.norm(result.log.table.vector("f"), axis=1)


def _torque(result: RunResult) -> np.ndarray:
    return np.linalg.norm(result.log.table.vector("torque"), axis=1)


def _only_the_start_cuts_the_scene(result: RunResult) -> None:
    violations = check_invariants(result)
    assert [(v.invariant, v.cycle) for v in violations] == [("clearance", 0)]


def _one_episode_above_the_limit(force: np.ndarray) -> np.ndarray:
    above = np.flatnonzero(force > LIMIT_N)
    assert above.size and np.array_equal(above, np.arange(above[0], above[-1] + 1))
    return above


def test_the_fuzz_example_relaxes_below_the_limit_within_the_reaction_time() -> None:
    result = simulate(scenario_from_dict(MANUAL_SLIDE))
    _only_the_start_cuts_the_scene(result)  # force_limit among them before the fix
    force, q = _force(result), result.log.table.joints
    above = _one_episode_above_the_limit(force)
    # Measured: above 20 N from cycle 277 for 84 cycles, peak 23.3 N (the invariant allows
    # 237-266 cycles here); before, from 277 to the run's end (223 cycles) at 22-25 N.
    assert above[0] == 277 and above.size <= 95
    assert force.max() < 24.0
    assert q[above[0], 3] < result.robot.q_min[3]  # joint 4 still past its lower limit
    events = [(e["cause"], e["action"]) for e in result.metrics["supervisor_events"]]
    assert events == [("force_limit", "relax"), ("relax_blocked", "stop")]
    action = result.log.column("sup_action")
    stop = int(np.argmax(action == Action.STOP))
    assert stop == 393 and np.all(action[stop:] == Action.STOP)
    # Measured: 12.7 N at most under the stop (the arm brakes), torque 1.6-3.0 N m.
    assert force[stop:].max() < 14.0
    assert _torque(result).max() < 3.5


def test_the_stop_after_a_blocked_relax_holds_the_object_unloaded() -> None:
    """The auto example for 1 s: the stop holds the joints where it began (the QP's posture
    target), so neither the joint's recovery nor the posture drags or twists the tool."""
    result = simulate(scenario_from_dict(AUTO_SPLINE))
    _only_the_start_cuts_the_scene(result)
    force, torque = _force(result), _torque(result)
    above = _one_episode_above_the_limit(force)
    assert above.size <= 90  # measured 79 cycles, peak 24.0 N
    stop = int(np.argmax(result.log.column("sup_action") == Action.STOP))
    assert result.log.column("sup_event")[stop] > 0  # relax_blocked
    # Measured: under 9.6 N after the stop, 0.11 N over the last 0.2 s; torque 1.45-2.18 N m.
    assert force[stop:].max() < 11.0
    assert force[-200:].max() < 0.5
    assert np.ptp(torque[stop:]) < 1.0


def test_a_ground_supervisor_sends_the_release_up_with_its_command() -> None:
    """Hybrid: the ground's relax and its stop reach the arm as the command's release,
    after the delay there and back."""
    result = simulate(scenario_from_dict(HYBRID_HINGE))
    _only_the_start_cuts_the_scene(result)  # force_limit among them before the fix
    force = _force(result)
    above = _one_episode_above_the_limit(force)
    # Measured: above 20 N from cycle 200 for 135 cycles (the relax on the ground at 0.221
    # s, 20 ms of uplink), peak 28.7 N; the stop from 0.385 s at 1 N or less from 0.55 s.
    assert above[0] == 200 and above.size <= 150
    assert force.max() < 30.0
    events = [(e["cause"], e["action"]) for e in result.metrics["supervisor_events"]]
    assert events == [("force_limit", "relax"), ("relax_blocked", "stop")]
    assert force[550:].max() < 1.5


def _input(t_s: float, force_n: float, q: np.ndarray) -> SupervisorInput:
    return SupervisorInput(
        t_s, np.array([force_n, 0.0, 0.0]), np.zeros(3), q, True, t_s, True, True, False
    )


@pytest.mark.parametrize("releases_orientation", [True, False])
def test_a_relax_with_a_joint_past_its_limit_releases_the_orientation(
    releases_orientation: bool,
) -> None:
    """Next to the arm (``releases_orientation``) the relax releases the orientation and
    ends in a stop; elsewhere (the hybrid ground station) it is the plain relax."""
    q_min, q_max = -np.ones(3), np.ones(3)
    supervisor = SafetySupervisor(PROFILES["lab-arm"], q_min, q_max, releases_orientation)
    outside = np.array([0.0, -1.05, 0.0])  # started past its limit: exempt, recovering
    assert supervisor.check(_input(0.0, 5.0, outside))[0] == Action.NONE
    assert supervisor.check(_input(0.001, 25.0, outside))[0] == Action.RELAX
    assert supervisor.orientation_released == releases_orientation
    action, events = supervisor.check(_input(0.002, 5.0, outside))
    if releases_orientation:
        assert action == Action.STOP and [e.cause for e in events] == ["relax_blocked"]
        assert supervisor.check(_input(0.003, 1.0, outside))[0] == Action.STOP  # to the end
    else:
        assert action == Action.NONE and events == []


def test_a_relax_with_every_joint_clear_is_the_plain_relax() -> None:
    supervisor = SafetySupervisor(PROFILES["lab-arm"], -np.ones(3), np.ones(3), True)
    inside = np.zeros(3)
    assert supervisor.check(_input(0.0, 25.0, inside))[0] == Action.RELAX
    assert not supervisor.orientation_released
    assert supervisor.check(_input(0.001, 5.0, inside)) == (Action.NONE, [])
