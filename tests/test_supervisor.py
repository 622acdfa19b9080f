"""The safety supervisor: every trigger provoked, the safe reaction and the log entry.

Unit tests feed the supervisor directly; the closed-loop ones run the default hinged panel
for 0.6-1.5 s each (about 1 s of wall time each) with a fault injected: a jammed truss, a
frozen downlink or sensor, a failing QP, the stop button. The reaction tests read the log
by column name and check that the reaction happened, not only that an event was logged:

- RELAX: the arm's command (``cmd_*``) heads straight for Pt at the command rate limit, so
  |F| (``fx, fy, fz``) falls at ``fp * max_step`` per cycle, below ``release_ratio`` times
  the limit within the reaction time (distance / rate limit), and never reaches the target
  force beyond the limit; in hybrid the switch goes to MANUAL (SAFETY) and, with the operator
  hands off, the force stays below the release level to the end. (The relax ends at
  ``release_ratio * force_limit_n``, by design: in auto the generator then pushes again and
  the supervisor relaxes again, a cycle bounded by the limit.)
- HOLD (QP failure, stale measurement): ``cmd_*`` constant while held, moving again after.
- STOP (stop button): ``cmd_*`` constant from the stop to the end of the run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import predforce.build as build
from predforce.control.assist import StationView
from predforce.control.devices.base import Buttons, DeviceInput
from predforce.control.supervisor import (
    CAUSES,
    PROFILES,
    Action,
    Event,
    SafetySupervisor,
    SupervisorInput,
    SupervisorLimits,
    event_records,
    reaction_target,
    supervisor_limits,
)
from predforce.control.switch import SwitchState
from predforce.errors import ConfigError
from predforce.invariants import check_invariants
from predforce.robots.arm import PRESETS
from predforce.scenario import load_scenario, scenario_from_dict, scenario_to_dict
from predforce.simulation import SimulatedSystem, simulate

# The Panda without its acceleration and jerk limits: its tool follows the arm's command
# within the cycle, so the supervisor's reactions on the command show one for one in the
# force. The limited arm's reaction is tested on its own (test_relax_on_the_real_arm...).
IDEAL_PANDA = {
    **{
        key: value
        for key, value in PRESETS["panda"].to_dict().items()
        if key not in ("acceleration_limit_rad_per_s2", "jerk_limit_rad_per_s3")
    },
    "name": "panda-without-acceleration-limits",
}

Q_MIN, Q_MAX = -np.ones(3), np.ones(3)


def _inp(t: float = 0.0, **kw: object) -> SupervisorInput:
    values = {
        "force_n": np.array([10.0, 0, 0]),
        "torque_n_m": np.zeros(3),
        "q": np.zeros(3),
        "qp_ok": True,
        "t_meas_s": t,
        "automated": True,
        "tangent_valid": True,
        "emergency_stop": False,
    }
    values.update(kw)
    return SupervisorInput(t, **values)  # type: ignore[arg-type]


def _supervisor() -> SafetySupervisor:
    return SafetySupervisor(PROFILES["lab-arm"], Q_MIN, Q_MAX)


def test_quiet_cycle_is_no_action() -> None:
    assert _supervisor().check(_inp()) == (Action.NONE, [])


@pytest.mark.parametrize(
    ("kw", "cause", "action"),
    [
        ({"force_n": np.array([0, 25.0, 0])}, "force_limit", Action.RELAX),
        ({"torque_n_m": np.array([0, 0, 30.0])}, "torque_limit", Action.RELAX),
        ({"q": np.array([0.0, 0.99, 0.0])}, "joint_margin", Action.STOP),
        ({"qp_ok": False}, "qp_failure", Action.HOLD),
        ({"emergency_stop": True}, "emergency_stop", Action.STOP),
    ],
)
def test_each_trigger_and_its_reaction(kw: dict, cause: str, action: Action) -> None:
    supervisor = _supervisor()
    got, events = supervisor.check(_inp(**kw))
    assert got == action
    assert [e.cause for e in events] == [cause]
    assert cause in str(events[0])
    _, again = supervisor.check(_inp(0.001, **kw))
    assert again == []  # logged once, on the first cycle


def test_relax_lasts_until_the_force_is_low_then_clears() -> None:
    supervisor = _supervisor()
    assert supervisor.check(_inp(force_n=np.array([25.0, 0, 0])))[0] == Action.RELAX
    assert supervisor.check(_inp(0.001, force_n=np.array([15.0, 0, 0])))[0] == Action.RELAX
    assert supervisor.check(_inp(0.002, force_n=np.array([5.0, 0, 0])))[0] == Action.NONE


def test_stale_measurement_and_invalid_estimate_hold() -> None:
    supervisor = _supervisor()
    supervisor.check(_inp(0.0))
    assert supervisor.check(_inp(0.04, t_meas_s=0.0))[0] == Action.NONE
    action, events = supervisor.check(_inp(0.06, t_meas_s=0.0))
    assert action == Action.HOLD and events[0].cause == "stale_measurement"
    assert supervisor.check(_inp(0.07, t_meas_s=0.07))[0] == Action.NONE
    other = _supervisor()
    for k in range(700):
        action, events = other.check(_inp(k * 1e-3, tangent_valid=False))
    assert action == Action.HOLD and other.events[0].cause == "estimate_invalid"
    assert other.check(_inp(0.8, tangent_valid=False, automated=False))[0] == Action.NONE


def test_profiles_and_overrides() -> None:
    assert PROFILES["lab-arm"].force_limit_n == 20.0  # libfranka default collision threshold
    assert supervisor_limits("space-truss", force_limit_n=40.0).force_limit_n == 40.0
    with pytest.raises(ConfigError, match="supervisor_profile"):
        supervisor_limits("moon-base")
    with pytest.raises(ConfigError, match="force_limit_n"):
        supervisor_limits("lab-arm", force_limit_n=-1.0)


def test_scenario_fields_are_validated() -> None:
    data = scenario_to_dict(load_scenario())
    for key, value in (
        ("force_limit_n", 0.0),
        ("jam_at_s_m", -0.1),
        ("supervisor_profile", "nope"),
        ("hybrid_dead_band", 1.0),
        ("handover_time_s", "fast"),
    ):
        with pytest.raises(ConfigError, match=key):
            scenario_from_dict({**data, key: value})


# ----------------------------------------------------------------------------- closed loop


class _Pusher:
    """Pushes the device along the initial tangent; presses stop from ``stop_at_s``."""

    live = False
    name = "pusher"

    def __init__(self, direction: np.ndarray, amount: float, stop_at_s: float = np.inf) -> None:
        self.deflection = np.concatenate([amount * direction, np.zeros(3)])
        self.stop_at_s = stop_at_s

    def read_input(self, t_s: float, view: StationView) -> DeviceInput:
        return DeviceInput(self.deflection.copy(), Buttons(stop=t_s >= self.stop_at_s))

    def close(self) -> None:
        """Nothing to release."""


def _scenario(**overrides: object):
    return load_scenario().with_overrides(mode="hybrid", duration_s=1.5, **overrides)


def _tangent0(scenario) -> np.ndarray:
    setup = build.setup_run(scenario)
    return setup.nominal_path.tangent(0.0)


def _event_rows(result, cause: str) -> np.ndarray:
    return np.flatnonzero(result.log.column("sup_event") == CAUSES.index(cause) + 1)


def test_jammed_truss_force_spike_relaxes_and_hands_over_to_manual() -> None:
    scenario = _scenario(jam_at_s_m=0.03)
    result = simulate(scenario, source=_Pusher(_tangent0(scenario), 0.5))
    events = result.metrics["supervisor_events"]
    assert events[0]["cause"] == "force_limit" and events[0]["action"] == "relax"
    (first, *_) = _event_rows(result, "force_limit")
    log = result.log
    force = np.linalg.norm(log.numeric[:, 11:14], axis=1)
    assert force[first - 1] > 20.0
    assert log.modes[first] == "manual"
    assert log.column("switch_state")[first] == 6  # SAFETY
    # the relax brings the force below half the limit within 0.1 s, rate-limited
    relaxed = first + np.flatnonzero(force[first:] < 10.0)[0]
    assert (relaxed - first) * scenario.dt_s < 0.1
    assert force.max() < 25.0
    assert any(tr["state"] == "safety" for tr in result.metrics["switch_transitions"])


def _freeze_downlink_at(t_freeze_s: float):
    """A ``prepare`` hook: from ``t_freeze_s`` on, the downlink delivers nothing new."""

    def prepare(system: SimulatedSystem) -> None:
        downlink, held = system.downlink, {}
        receive = downlink.receive

        def frozen_receive(t_s: float):
            if t_s < t_freeze_s:
                held["item"] = receive(t_s)
            return held["item"]

        downlink.receive = frozen_receive  # type: ignore[method-assign]

    return prepare


def _failing_qp(start: int, count: int):
    """A ``prepare`` hook: the arm's QP fails on cycles ``start .. start + count - 1``."""

    def prepare(system: SimulatedSystem) -> None:
        arm = system.onboard.arm
        step, clock = arm.step, {"k": 0}

        def failing_step(q, p, rotation, dt_s):
            result = step(q, p, rotation, dt_s)
            clock["k"] += 1
            if start <= clock["k"] < start + count:
                zero = np.zeros_like(result.v)
                return result._replace(v=zero, status="infeasible", success=False)
            return result

        arm.step = failing_step  # type: ignore[method-assign]

    return prepare


def test_frozen_measurement_stream_holds_the_command() -> None:
    scenario = _scenario()
    pusher = _Pusher(_tangent0(scenario), 0.0)
    result = simulate(scenario, source=pusher, prepare=_freeze_downlink_at(1.0))
    rows = _event_rows(result, "stale_measurement")
    assert len(rows) == 1
    t = result.log.column("t")
    assert 1.05 <= t[rows[0]] <= 1.06
    assert np.all(result.log.column("sup_action")[rows[0] :] == Action.HOLD)
    pd = result.log.numeric[rows[0] :, 8:11]
    np.testing.assert_allclose(pd, np.broadcast_to(pd[0], pd.shape), atol=1e-12)
    assert result.metrics["supervisor_events"][0]["cause"] == "stale_measurement"


def test_qp_failure_holds_the_command() -> None:
    scenario = _scenario()
    pusher = _Pusher(_tangent0(scenario), 0.0)
    result = simulate(scenario, source=pusher, prepare=_failing_qp(1000, 20))
    rows = _event_rows(result, "qp_failure")
    assert len(rows) == 1  # one failure episode of 20 cycles, one event
    first = rows[0]
    action = result.log.column("sup_action")
    assert np.all(action[first : first + 20] == Action.HOLD)
    assert action[first + 20] == Action.NONE
    assert result.metrics["qp_failures"] == 20


def test_emergency_stop_holds_to_the_end() -> None:
    scenario = _scenario()
    result = simulate(scenario, source=_Pusher(_tangent0(scenario), 0.3, stop_at_s=0.5))
    rows = _event_rows(result, "emergency_stop")
    assert len(rows) == 1
    assert np.all(result.log.column("sup_action")[rows[0] :] == Action.STOP)
    pc = result.log.numeric[rows[0] :, 8:11]
    np.testing.assert_allclose(pc, np.broadcast_to(pc[0], pc.shape), atol=1e-12)
    assert "emergency_stop" in [e["cause"] for e in result.metrics["supervisor_events"]]


# ----------------------------------------------------------------- the reactions, in the log

FORCE_LIMIT_N = PROFILES["lab-arm"].force_limit_n
RELEASE_N = PROFILES["lab-arm"].release_ratio * FORCE_LIMIT_N


def _columns(result, *names: str) -> np.ndarray:
    return np.column_stack([result.log.column(name) for name in names])


def _force(result) -> np.ndarray:
    return np.linalg.norm(_columns(result, "fx", "fy", "fz"), axis=1)


def _command(result) -> np.ndarray:
    return _columns(result, "cmd_x", "cmd_y", "cmd_z")


def _episodes(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last + 1) row of every run of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _assert_held(result, first: int, end: int) -> None:
    """The arm's command is the one before ``first`` on every row of [first, end)."""
    command = _command(result)
    np.testing.assert_array_equal(
        command[first:end], np.broadcast_to(command[first - 1], (end - first, 3))
    )


class _LetGo(_Pusher):
    """Pushes along the tangent until the switch hands over to SAFETY, then hands off."""

    def observe_switch(self, source, state) -> None:
        if state == SwitchState.SAFETY:
            self.deflection = np.zeros(6)


def _jammed(mode: str, duration_s: float = 0.6):
    """The truss jammed at the start and a target (30 N) above the 20 N force limit."""
    scenario = load_scenario().with_overrides(
        mode=mode, duration_s=duration_s, jam_at_s_m=0.0, target_force_n=30.0, robot=IDEAL_PANDA
    )
    return scenario


@pytest.mark.parametrize("mode", ["auto", "hybrid"])
def test_relax_drives_the_command_to_pt_at_the_rate_limit_and_drops_the_force(mode: str) -> None:
    scenario = _jammed(mode)
    source = _LetGo(_tangent0(scenario), 0.5) if mode == "hybrid" else None
    result = simulate(scenario, source=source)
    force = _force(result)
    action = result.log.column("sup_action")
    max_step = scenario.max_command_speed_m_per_s * scenario.dt_s
    fp = scenario.stiffness_n_per_m
    relax = _episodes(action == Action.RELAX)
    assert relax, "the force limit was never reached"
    first, end = relax[0]
    assert result.log.column("sup_event")[first] == CAUSES.index("force_limit") + 1
    assert force[first - 1] > FORCE_LIMIT_N  # the trigger: last cycle's force
    # The command heads straight for Pt (jammed: it stands still) at the full rate limit ...
    gap = np.linalg.norm(_command(result) - _columns(result, "pt_x", "pt_y", "pt_z"), axis=1)
    np.testing.assert_allclose(np.diff(gap[first - 1 : end]), -max_step, rtol=1e-6)
    # ... so |F| falls by fp * max_step (0.5 N) a cycle, below the release level within the
    # reaction time: the distance to go over the rate limit, plus a cycle of detection.
    np.testing.assert_allclose(np.diff(force[first:end]), -fp * max_step, rtol=0.05)
    reaction_cycles = math.ceil((force[first - 1] - RELEASE_N) / (fp * max_step)) + 1
    assert end - first <= reaction_cycles
    assert force[end - 1] < RELEASE_N
    # The force never got to the 30 N target: at most one cycle of rise past the limit.
    assert force.max() <= FORCE_LIMIT_N + fp * max_step
    if mode == "auto":
        # The generator pushes again after each release; every push is relaxed the same way.
        assert len(relax) >= 5
        for start, stop in relax[1:]:
            if stop == len(force):  # cut by the end of the run
                continue
            assert stop - start <= reaction_cycles and force[stop - 1] < RELEASE_N
    else:
        # Hybrid hands the switch to MANUAL; the operator lets go: the force stays below
        # the release level, and the command where the relax left it, to the end.
        assert set(result.log.modes[first:]) == {"manual"}
        assert np.all(result.log.column("switch_state")[first:] == SwitchState.SAFETY)
        assert len(relax) == 1 and end < len(force)
        assert np.all(force[end:] < RELEASE_N)
        _assert_held(result, end + 1, len(force))


def test_relax_on_the_real_arm_backs_off_within_its_acceleration_limits() -> None:
    """The Panda with Franka's limits: the command still heads for Pt at the rate limit,
    the tool follows as fast as the joints allow, the force is back under the release
    level within the reaction time the invariants allow, and no joint is asked for more
    than its acceleration limit."""
    scenario = _jammed("auto").with_overrides(robot="panda")
    result = simulate(scenario)
    assert check_invariants(result) == []
    force = _force(result)
    relax = _episodes(result.log.column("sup_action") == Action.RELAX)
    first, end = relax[0]
    gap = np.linalg.norm(_command(result) - _columns(result, "pt_x", "pt_y", "pt_z"), axis=1)
    max_step = scenario.max_command_speed_m_per_s * scenario.dt_s
    closing = np.diff(gap[first - 1 : end])
    moving = closing < -1e-12
    np.testing.assert_allclose(closing[moving], -max_step, rtol=1e-6)
    assert force[end - 1] < RELEASE_N
    # Measured: 24.2 N at the peak (the arm brakes before it backs off), 120 cycles to
    # release (the ideal arm: 20.5 N and 32 cycles).
    assert FORCE_LIMIT_N < force.max() <= 26.0
    assert end - first <= 160


def test_relax_caps_the_force_at_a_low_limit_in_auto() -> None:
    """A supervisor limit of 4 N under the 10 N target: the arm never pushes harder."""
    scenario = load_scenario().with_overrides(duration_s=0.5, force_limit_n=4.0, robot=IDEAL_PANDA)
    result = simulate(scenario)
    force = _force(result)
    max_step = scenario.max_command_speed_m_per_s * scenario.dt_s
    assert force.max() <= 4.0 + scenario.stiffness_n_per_m * max_step
    relax = _episodes(result.log.column("sup_action") == Action.RELAX)
    assert len(relax) >= 10
    released = [end for _, end in relax if end < len(force)]  # not cut by the run's end
    assert all(force[end - 1] < 2.0 for end in released)  # release_ratio 0.5 of 4 N


@pytest.mark.parametrize("mode", ["auto", "hybrid"])
def test_qp_failure_hold_keeps_the_arm_command(mode: str) -> None:
    scenario = load_scenario().with_overrides(mode=mode, duration_s=0.8)
    source = _Pusher(_tangent0(scenario), 0.3) if mode == "hybrid" else None
    result = simulate(scenario, source=source, prepare=_failing_qp(500, 30))
    hold = _episodes(result.log.column("sup_action") == Action.HOLD)
    assert len(hold) == 1
    first, end = hold[0]
    assert end - first == 30  # the cycles after each failed one
    assert result.log.column("sup_event")[first] == CAUSES.index("qp_failure") + 1
    command = _command(result)
    assert np.linalg.norm(command[first - 1] - command[first - 11]) > 1e-4  # it was moving
    _assert_held(result, first, end)
    assert np.linalg.norm(command[end + 10] - command[end - 1]) > 1e-4  # and moves again


@pytest.mark.parametrize("mode", ["auto", "hybrid"])
def test_stale_measurement_hold_keeps_the_arm_command(mode: str) -> None:
    """A frozen sensor (the last sample resent with its old stamp) for 0.3 s from 0.5 s."""
    scenario = load_scenario().with_overrides(
        mode=mode, duration_s=1.2, faults={"freeze_at_s": 0.5, "freeze_for_s": 0.3}
    )
    source = _Pusher(_tangent0(scenario), 0.3) if mode == "hybrid" else None
    result = simulate(scenario, source=source)
    t = result.log.column("t")
    if mode == "auto":  # held at the ground when the stream stops; no supervisor event
        held = result.log.column("stale_hold") == 1
    else:  # hybrid: the supervisor's stale_measurement HOLD
        held = result.log.column("sup_action") == Action.HOLD
        rows = _event_rows(result, "stale_measurement")
        assert len(rows) == 1 and held[rows[0]]
    (first, end), *rest = _episodes(held)
    assert rest == []
    timeout_s = PROFILES["lab-arm"].stale_timeout_s
    assert t[first] == pytest.approx(0.5 + timeout_s, abs=2 * scenario.dt_s)
    assert t[end - 1] == pytest.approx(0.8, abs=2 * scenario.dt_s)
    command = _command(result)
    frozen = int(np.searchsorted(t, 0.5))  # (auto: no new Pt, the command stops on its own)
    assert np.linalg.norm(command[frozen - 1] - command[frozen - 11]) > 1e-4  # it was moving
    _assert_held(result, first, end)
    assert np.linalg.norm(command[end + 20] - command[end - 1]) > 1e-4  # and moves again


@pytest.mark.parametrize("mode", ["manual", "hybrid"])
def test_emergency_stop_holds_the_arm_command_to_the_end(mode: str) -> None:
    scenario = load_scenario().with_overrides(mode=mode, duration_s=1.0, robot=IDEAL_PANDA)
    result = simulate(scenario, source=_Pusher(_tangent0(scenario), 0.3, stop_at_s=0.5))
    rows = _event_rows(result, "emergency_stop")
    assert len(rows) == 1
    first = int(rows[0])
    assert result.log.column("t")[first] == pytest.approx(0.5, abs=2 * scenario.dt_s)
    assert np.all(result.log.column("sup_action")[first:] == Action.STOP)
    command = _command(result)
    assert np.linalg.norm(command[first - 1] - command[first - 11]) > 1e-4  # it was moving
    _assert_held(result, first, len(command))
    assert np.all(_force(result)[first:] <= _force(result)[first - 1] + 1e-9)


# ------------------------------------------------------------ unit tests: edges and details


def test_limits_are_strict_and_name_the_field() -> None:
    with pytest.raises(ConfigError, match=r"supervisor\.force_limit_n") as error:
        SupervisorLimits(0.0, 5.0)
    assert error.value.value == 0.0
    with pytest.raises(ConfigError, match=r"supervisor\.stale_timeout_s"):
        SupervisorLimits(20.0, 5.0, stale_timeout_s=0.0)
    with pytest.raises(ConfigError, match=r"supervisor\.release_ratio.*must be < 1") as error:
        SupervisorLimits(20.0, 5.0, release_ratio=1.0)
    assert error.value.value == 1.0
    assert SupervisorLimits(20.0, 5.0, release_ratio=0.99).release_ratio == 0.99
    with pytest.raises(ConfigError, match="lab-arm, space-truss") as error:
        supervisor_limits("moon-base")
    assert (error.value.field, error.value.value) == ("supervisor_profile", "moon-base")


def test_event_records_are_plain_data() -> None:
    events = [Event(1.5, "force_limit", Action.RELAX, "|F| = 25.0 N > 20 N")]
    assert event_records(events) == [
        {"t_s": 1.5, "cause": "force_limit", "action": "relax", "detail": "|F| = 25.0 N > 20 N"}
    ]


@pytest.mark.parametrize(
    ("kw", "detail"),
    [
        ({"force_n": np.array([0, 25.0, 0])}, "|F| = 25.0 N > 20 N"),
        ({"torque_n_m": np.array([0, 0, 30.0])}, "|tau| = 30.00 N m > 25 N m"),
        ({"q": np.array([0.0, 0.99, 0.0])}, "joint 1 0.010 rad from its limit"),
        ({"qp_ok": False}, "joint-velocity QP failed"),
        ({"emergency_stop": True}, "stop button"),
    ],
)
def test_event_details(kw: dict, detail: str) -> None:
    (event,) = _supervisor().check(_inp(**kw))[1]
    assert event.detail == detail


def test_a_new_supervisor_is_quiet() -> None:
    supervisor = _supervisor()
    assert supervisor.action == Action.NONE
    # 15 N: below the limit, above the release level: no relax without a trigger
    assert supervisor.check(_inp(force_n=np.array([15.0, 0, 0])))[0] == Action.NONE


def test_force_and_torque_exactly_at_the_limit_do_not_trigger() -> None:
    supervisor = _supervisor()
    assert supervisor.check(_inp(force_n=np.array([20.0, 0, 0])))[0] == Action.NONE
    assert supervisor.check(_inp(0.001, torque_n_m=np.array([0, 25.0, 0])))[0] == Action.NONE


def test_relax_ends_at_exactly_the_release_level_of_force_and_of_torque() -> None:
    supervisor = _supervisor()
    supervisor.check(_inp(force_n=np.array([25.0, 0, 0])))
    assert supervisor.check(_inp(0.001, force_n=np.array([10.0, 0, 0])))[0] == Action.NONE
    other = _supervisor()
    other.check(_inp(torque_n_m=np.array([30.0, 0, 0])))
    assert other.action == Action.RELAX
    torque = np.array([12.5, 0, 0])  # 0.5 * 25 N m
    assert other.check(_inp(0.001, torque_n_m=torque))[0] == Action.NONE
    third = _supervisor()
    third.check(_inp(torque_n_m=np.array([30.0, 0, 0])))
    assert third.check(_inp(0.001, torque_n_m=np.array([5.0, 0, 0])))[0] == Action.NONE


def test_a_joint_at_or_past_its_limit_at_the_start_is_exempt_until_clear() -> None:
    for q_start in (1.0, 1.05):  # at the limit and past it
        supervisor = _supervisor()
        assert supervisor.check(_inp(q=np.array([0.0, q_start, 0.0])))[0] == Action.NONE
        assert supervisor.check(_inp(0.001, q=np.array([0.0, 0.99, 0.0])))[0] == Action.NONE
        # another joint entering the margin is not exempt
        other = supervisor.check(_inp(0.002, q=np.array([-0.99, 0.99, 0.0])))
        assert other[0] == Action.STOP and other[1][0].detail.startswith("joint 0 ")
    supervisor = _supervisor()
    supervisor.check(_inp(q=np.array([0.0, 1.05, 0.0])))
    supervisor.check(_inp(0.001, q=np.array([0.0, 0.5, 0.0])))  # clear of the margin
    action, events = supervisor.check(_inp(0.002, q=np.array([0.0, 0.99, 0.0])))
    assert action == Action.STOP and events[0].detail == "joint 1 0.010 rad from its limit"


def test_stale_timeout_edges_and_freshness() -> None:
    supervisor = _supervisor()  # stale_timeout_s 0.05
    supervisor.check(_inp(1.0, t_meas_s=1.0))
    assert supervisor.measurement_fresh(1.03, 1.0)  # old stamp, within the timeout
    assert supervisor.measurement_fresh(1.03, 1.01)  # a new stamp
    assert not supervisor.measurement_fresh(1.1, 1.0)
    assert supervisor.check(_inp(1.04, t_meas_s=1.0))[0] == Action.NONE
    action, events = supervisor.check(_inp(1.0625, t_meas_s=1.0))
    assert action == Action.HOLD and events[0].detail == "no new Pt for 0.062 s"
    edge = _supervisor()
    edge.check(_inp(0.0, t_meas_s=0.0))
    assert edge.measurement_fresh(0.05, 0.0)  # exactly the timeout: still fresh
    assert not edge.measurement_fresh(0.0625, 0.0)
    assert edge.check(_inp(0.05, t_meas_s=0.0))[0] == Action.NONE
    never = _supervisor()  # no measurement ever: stale from the start of the run
    assert never.check(_inp(0.0, t_meas_s=-math.inf))[0] == Action.NONE
    assert never.check(_inp(0.0625, t_meas_s=-math.inf))[0] == Action.HOLD


def test_invalid_estimate_timeout_counts_from_when_it_became_invalid() -> None:
    supervisor = _supervisor()  # estimate_timeout_s 0.5
    assert supervisor.check(_inp(0.0))[0] == Action.NONE
    assert supervisor.check(_inp(1.0, tangent_valid=False))[0] == Action.NONE
    assert supervisor.check(_inp(1.5, tangent_valid=False))[0] == Action.NONE  # exactly 0.5 s
    action, events = supervisor.check(_inp(1.625, tangent_valid=False))
    assert action == Action.HOLD and events[0].detail == "tangent invalid for 0.62 s"
    assert supervisor.check(_inp(1.626))[0] == Action.NONE  # valid again
    assert supervisor.check(_inp(2.0, tangent_valid=False))[0] == Action.NONE  # a new count


def test_reaction_target() -> None:
    held = (np.zeros(3), np.eye(3))
    measured = (np.ones(3), np.eye(3))
    wanted = (np.full(3, 2.0), np.eye(3))
    assert reaction_target(Action.NONE, held, measured, wanted) is wanted
    assert reaction_target(Action.RELAX, held, measured, wanted) is measured
    assert reaction_target(Action.HOLD, held, measured, wanted) is held
    assert reaction_target(Action.STOP, held, measured, wanted) is held
