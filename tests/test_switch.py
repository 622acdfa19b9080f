"""The command switch: its state machine, the SHARED blending rule and bumpless handover.

The closed-loop test runs the built-in hinge-then-slide compound in hybrid mode with the
scripted (assisted) operator, about 4 s of wall time.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from predforce.control.devices.base import Buttons
from predforce.control.rule import step_toward
from predforce.control.switch import (
    CommandSwitch,
    Source,
    SwitchInput,
    SwitchParams,
    SwitchState,
)
from predforce.errors import ConfigError
from predforce.scenario import load_scenario
from predforce.simulation import simulate

DT = 0.001
FD = 10.0
X = np.array([1.0, 0.0, 0.0])
Y = np.array([0.0, 1.0, 0.0])


def _input(t: float, p: np.ndarray, tangent: np.ndarray = X, **kw: object) -> SwitchInput:
    values = {
        "tangent_valid": True,
        "residual_m": 0.0,
        "force_along_n": FD,
        "latched": False,
        "at_end": False,
        "buttons": Buttons(),
    }
    values.update(kw)
    return SwitchInput(t, p, tangent, **values)  # type: ignore[arg-type]


def _drive(switch: CommandSwitch, t0: float, t1: float, speed: float, **kw: object) -> float:
    """Feed the switch Pt moving along x at ``speed`` from t0 to t1; returns t1."""
    for k in range(round((t1 - t0) / DT)):
        t = t0 + k * DT
        switch.update(_input(t, np.array([speed * t, 0.0, 0.0]), **kw))
    return t1


def test_start_carry_discontinuity_carry_end() -> None:
    switch = CommandSwitch(SwitchParams(), FD, DT)
    assert (switch.source, switch.state) == (Source.MANUAL, SwitchState.START)
    _drive(switch, 0.0, 0.2, 0.03)  # 6 mm: not enough travel yet
    assert switch.state == SwitchState.START
    _drive(switch, 0.2, 0.5, 0.03)
    assert (switch.source, switch.state) == (Source.SHARED, SwitchState.CARRY)
    switch.update(_input(0.5, np.array([0.015, 0, 0]), latched=True))
    assert (switch.source, switch.state) == (Source.MANUAL, SwitchState.DISCONTINUITY)
    _drive(switch, 0.501, 0.9, 0.03)
    assert (switch.source, switch.state) == (Source.SHARED, SwitchState.CARRY)
    switch.update(_input(0.9, np.array([0.027, 0, 0]), at_end=True))
    assert (switch.source, switch.state) == (Source.MANUAL, SwitchState.END)
    causes = [tr.cause for tr in switch.transitions]
    assert causes[1:] == ["latch engaged", "motion re-established", "end stop"]


def test_invalid_tangent_too_long_is_a_discontinuity_a_short_gap_is_not() -> None:
    switch = CommandSwitch(SwitchParams(invalid_time_s=0.2), FD, DT)
    _drive(switch, 0.0, 0.5, 0.03)
    assert switch.state == SwitchState.CARRY
    _drive(switch, 0.5, 0.6, 0.03, tangent_valid=False)
    assert switch.state == SwitchState.CARRY
    _drive(switch, 0.6, 0.9, 0.03, tangent_valid=False)
    assert switch.state == SwitchState.DISCONTINUITY
    assert switch.transitions[-1].cause == "tangent invalid"


def test_kink_and_residual_spike() -> None:
    switch = CommandSwitch(SwitchParams(kink_rate_deg_per_s=90.0), FD, DT)
    _drive(switch, 0.0, 0.5, 0.03)
    switch.update(_input(0.5, np.array([0.015, 0, 0]), tangent=Y))  # 90 deg in one cycle
    assert switch.state == SwitchState.DISCONTINUITY
    assert switch.transitions[-1].cause.startswith("kink")
    other = CommandSwitch(SwitchParams(residual_limit_m=0.002), FD, DT)
    _drive(other, 0.0, 0.5, 0.03)
    other.update(_input(0.5, np.array([0.015, 0, 0]), residual_m=0.005))
    assert other.transitions[-1].cause.startswith("estimator residual")


def test_stall_at_target_force_ends_a_stall_below_it_does_not() -> None:
    switch = CommandSwitch(SwitchParams(stall_time_s=0.3), FD, DT)
    _drive(switch, 0.0, 0.5, 0.03)
    # Pt stops, the force along T is 5 N (half the target): no stop.
    _drive(switch, 0.5, 1.0, 0.0, force_along_n=0.5 * FD)
    assert switch.state == SwitchState.CARRY
    _drive(switch, 1.0, 1.4, 0.0)
    assert switch.state == SwitchState.END
    assert "stalled" in switch.transitions[-1].cause


def test_buttons_request_any_mode() -> None:
    switch = CommandSwitch(SwitchParams(), FD, DT)
    switch.update(_input(0.0, np.zeros(3), buttons=Buttons(mode_request=True)))
    assert switch.source == Source.SHARED
    switch.update(_input(0.001, np.zeros(3), buttons=Buttons(mode_request=True)))
    assert switch.source == Source.SHARED  # held button: one press, one change
    switch.update(_input(0.002, np.zeros(3)))
    switch.update(_input(0.003, np.zeros(3), buttons=Buttons(mode_request=True)))
    assert switch.source == Source.AUTO
    switch.update(_input(0.004, np.zeros(3), buttons=Buttons(override=True)))
    assert (switch.source, switch.state) == (Source.MANUAL, SwitchState.OPERATOR)
    _drive(switch, 0.005, 0.6, 0.03)
    assert switch.state == SwitchState.OPERATOR  # a requested MANUAL is held
    switch.force_manual(0.6, "supervisor")
    assert switch.state == SwitchState.SAFETY


def test_shared_blending_rule() -> None:
    switch = CommandSwitch(SwitchParams(dead_band=0.1), FD, DT)
    p_sent = np.zeros(3)
    r = np.eye(3)
    p_auto = np.array([1e-4, 2e-4, 0.0])
    p_manual = np.array([0.0, 1e-4, 0.0])
    small = np.array([0.05, 0.05, 0, 0, 0, 0])
    p, _ = switch.shared_target(p_sent, p_manual, p_auto, r, r, small)
    np.testing.assert_allclose(p, p_auto)  # within the dead band: automation only
    large = np.array([0.0, 0.5, 0, 0, 0, 0])
    p, _ = switch.shared_target(p_sent, p_manual, p_auto, r, r, large)
    # along the manual direction (y) the operator's increment, across it (x) automation's
    np.testing.assert_allclose(p, [1e-4, 1e-4, 0.0])


def test_bad_params_raise_config_errors() -> None:
    with pytest.raises(ConfigError, match="dead_band"):
        SwitchParams(dead_band=1.5)
    with pytest.raises(ConfigError, match="handover_time_s"):
        SwitchParams(handover_time_s=math.nan)


@settings(max_examples=40, deadline=None)
@given(
    switch_times=st.lists(st.integers(1, 599), min_size=1, max_size=6, unique=True),
    handover_s=st.sampled_from([0.0, 0.05, 0.3]),
    requests=st.lists(st.sampled_from(list(Source)), min_size=6, max_size=6),
)
# a switch at the cycle where the handover before it ends: (0.113 - 0.063) / 0.05 is 1.0,
# but the cycle before was executed at w = 0.98 (a 0.3 mm jump, found by CI's fuzzing)
@example(switch_times=[63, 113], handover_s=0.05, requests=[Source.AUTO, *[Source.MANUAL] * 5])
def test_no_command_jump_at_any_switch(
    switch_times: list[int], handover_s: float, requests: list[Source]
) -> None:
    """Random switches between sources that disagree (also within a handover): the target
    moves in the cycle of a switch no more than a source moves on its own, and |dPc| per
    cycle stays within the rate limit."""
    max_step = 0.25 * DT
    switch = CommandSwitch(SwitchParams(handover_time_s=handover_s), FD, DT)
    p_sent = np.zeros(3)
    r = np.eye(3)
    previous_target = None
    times = dict(zip(sorted(switch_times), requests, strict=False))
    for k in range(600):
        t = k * DT
        before = switch.source
        if k in times:
            switch.request(t, times[k])
        changed = switch.source != before
        p_manual = p_sent + np.array([0.0, 0.05 * DT, 0.0])  # manual: 5 cm/s along y
        p_auto = np.array([0.02 + 0.03 * t, 0.0, 0.01])  # auto: a far, moving point
        target, _, w = switch.target(t, p_sent, p_manual, p_auto, r, r, np.zeros(6))
        if previous_target is not None and changed and handover_s > 0.0:
            # no jump: only the outgoing target's own motion in one cycle (the sources
            # are ~20 mm apart)
            assert np.linalg.norm(target - previous_target) <= max_step + 0.05 * DT + 1e-12
        new_sent = step_toward(p_sent, target, max_step)
        assert np.linalg.norm(new_sent - p_sent) <= max_step * (1 + 1e-9)
        p_sent, previous_target = new_sent, target
        assert 0.0 <= w <= 1.0


@pytest.fixture(scope="module")
def hybrid_run():
    scenario = load_scenario("hinge-then-slide").with_overrides(mode="hybrid")
    return simulate(scenario)


def test_hybrid_compound_start_to_finish(hybrid_run) -> None:
    metrics = hybrid_run.metrics
    assert not metrics["interrupted"], metrics["interrupt_reason"]
    assert metrics["completed"], metrics
    sequence = [(tr["state"], tr["source"]) for tr in metrics["switch_transitions"]]
    assert sequence == [
        ("carry", "shared"),
        ("discontinuity", "manual"),
        ("carry", "shared"),
        ("end", "manual"),
    ]
    assert metrics["switch_transitions"][1]["cause"] == "latch engaged"
    assert metrics["supervisor_events"] == []
    modes = hybrid_run.log.modes
    assert modes[0] == "manual" and modes[-1] == "manual" and "shared" in modes


def test_hybrid_run_no_jump_in_the_realised_command(hybrid_run) -> None:
    log = hybrid_run.log
    scenario = hybrid_run.scenario
    pc = log.table.vector("pc")
    step = np.linalg.norm(np.diff(pc, axis=0), axis=1)
    limit = scenario.max_command_speed_m_per_s * scenario.dt_s
    changes = np.flatnonzero(np.diff(log.column("switch_state")) != 0)
    assert len(changes) == 4
    for k in changes:
        window = step[max(0, k - 5) : k + 50]
        assert window.max() <= limit + 1e-6
    assert step.max() <= limit + 1e-6


# ------------------------------------------------- edges and details (from mutation testing)


def _carry(params: SwitchParams | None = None) -> tuple[CommandSwitch, float]:
    switch = CommandSwitch(params or SwitchParams(), FD, DT)
    return switch, _drive(switch, 0.0, 0.5, 0.03)


def test_the_start_transition_names_the_travel() -> None:
    switch, _ = _carry()
    assert switch.transitions[0].cause == "tangent valid after 10.0 mm"
    assert switch.transitions[0].t_s == pytest.approx(0.334, abs=2 * DT)


def test_start_needs_a_valid_tangent_and_the_end_stop_ends_from_start() -> None:
    switch = CommandSwitch(SwitchParams(), FD, DT)
    _drive(switch, 0.0, 0.5, 0.03, tangent_valid=False)
    assert switch.state == SwitchState.START
    switch.update(_input(0.5, np.array([0.015, 0, 0]), at_end=True))
    assert (switch.state, switch.transitions[-1].cause) == (SwitchState.END, "end stop")


@pytest.mark.parametrize("state", ["end", "operator", "safety"])
def test_held_states_ignore_everything_but_buttons(state: str) -> None:
    switch, t = _carry()
    if state == "end":
        switch.update(_input(t, np.array([0.015, 0, 0]), at_end=True))
    elif state == "operator":
        switch.request(t, Source.MANUAL)
    else:
        switch.force_manual(t, "supervisor: force_limit")
    count = len(switch.transitions)
    _drive(switch, t + DT, t + 0.5, 0.03, latched=True, at_end=True)
    assert len(switch.transitions) == count and switch.source == Source.MANUAL
    switch.force_manual(t + 0.5, "again")  # SAFETY is entered once
    assert switch.transitions[-1].state == SwitchState.SAFETY
    if state == "safety":
        assert len(switch.transitions) == count


def test_a_latched_discontinuity_counts_travel_from_the_release() -> None:
    switch, t = _carry()
    switch.update(_input(t, np.array([0.015, 0, 0]), latched=True))
    assert switch.state == SwitchState.DISCONTINUITY
    # 15 mm of travel while latched does not count ...
    for k in range(500):
        switch.update(_input(t + k * DT, np.array([0.015 + 0.03 * k * DT, 0, 0]), latched=True))
    t, x0 = t + 0.5, 0.015 + 0.015
    # ... the 10 mm count starts at the release: 8 mm later still DISCONTINUITY
    for k in range(int(0.008 / 3e-5)):
        switch.update(_input(t + k * DT, np.array([x0 + 3e-5 * k, 0, 0])))
    assert switch.state == SwitchState.DISCONTINUITY
    for k in range(int(0.008 / 3e-5), int(0.012 / 3e-5)):
        switch.update(_input(t + k * DT, np.array([x0 + 3e-5 * k, 0, 0])))
    assert switch.state == SwitchState.CARRY
    assert switch.transitions[-1].cause == "motion re-established"


def test_reengage_needs_a_steady_tangent() -> None:
    switch, t = _carry(SwitchParams(kink_rate_deg_per_s=90.0))
    switch.update(_input(t, np.array([0.015, 0, 0]), latched=True))
    # the tangent keeps turning at 60 deg/s (more than half the kink rate): no re-engage
    for k in range(1, 700):
        angle = math.radians(60.0 * k * DT)
        tangent = np.array([math.cos(angle), math.sin(angle), 0.0])
        switch.update(_input(t + k * DT, np.array([0.015 + 0.03 * k * DT, 0, 0]), tangent))
    assert switch.state == SwitchState.DISCONTINUITY
    other, t = _carry(SwitchParams(kink_rate_deg_per_s=90.0))
    other.update(_input(t, np.array([0.015, 0, 0]), latched=True))
    for k in range(1, 700):  # 30 deg/s: steady enough
        angle = math.radians(30.0 * k * DT)
        tangent = np.array([math.cos(angle), math.sin(angle), 0.0])
        other.update(_input(t + k * DT, np.array([0.015 + 0.03 * k * DT, 0, 0]), tangent))
    assert other.state == SwitchState.CARRY


def test_a_kink_is_a_turn_rate_over_the_limit_not_at_it() -> None:
    for rate, state in ((80.0, SwitchState.CARRY), (100.0, SwitchState.DISCONTINUITY)):
        switch, t = _carry(SwitchParams(kink_rate_deg_per_s=90.0))
        for k in range(1, 200):
            angle = math.radians(rate * k * DT)
            tangent = np.array([math.cos(angle), math.sin(angle), 0.0])
            switch.update(_input(t + k * DT, np.array([0.015 + 0.03 * k * DT, 0, 0]), tangent))
        assert switch.state == state, rate
    cause = switch.transitions[-1].cause
    assert cause.startswith("kink: tangent turning ") and cause.endswith(" deg/s")
    assert float(cause.split()[3]) >= 90.0


def test_the_residual_limit_is_strict_and_named() -> None:
    switch, t = _carry(SwitchParams(residual_limit_m=0.002))
    switch.update(_input(t, np.array([0.015, 0, 0]), residual_m=0.002))
    assert switch.state == SwitchState.CARRY
    switch.update(_input(t + DT, np.array([0.015, 0, 0]), residual_m=0.00512))
    assert switch.transitions[-1].cause == "estimator residual 5.12 mm"


def test_an_invalid_gap_restarts_its_clock_after_a_valid_cycle() -> None:
    switch, t = _carry(SwitchParams(invalid_time_s=0.2))
    t = _drive(switch, t, t + 0.15, 0.03, tangent_valid=False)
    t = _drive(switch, t, t + 0.001, 0.03)  # one valid cycle
    t = _drive(switch, t, t + 0.15, 0.03, tangent_valid=False)
    assert switch.state == SwitchState.CARRY


def test_stall_needs_a_fresh_measurement_and_the_force_within_tolerance() -> None:
    switch, t = _carry(SwitchParams(stall_time_s=0.3, force_tolerance_ratio=0.3))
    p = np.array([0.015, 0.0, 0.0])
    for k in range(500):  # a frozen stream is no evidence of a stall
        switch.update(_input(t + k * DT, p, measurement_fresh=False))
    assert switch.state == SwitchState.CARRY
    t += 0.5
    for k in range(500):  # 7 N: exactly at the tolerance edge, counts as at target
        switch.update(_input(t + k * DT, p, force_along_n=(1 - 0.3) * FD))
    assert switch.state == SwitchState.END
    assert switch.transitions[-1].t_s == pytest.approx(t + 0.3, abs=2 * DT)
    other, t = _carry(SwitchParams(stall_time_s=0.3))
    for k in range(500):  # 6.9 N: outside the tolerance
        other.update(_input(t + k * DT, p, force_along_n=6.9))
    assert other.state == SwitchState.CARRY


def test_a_stall_clock_restarts_when_progress_resumes() -> None:
    switch, t = _carry(SwitchParams(stall_time_s=0.3))
    p = np.array([0.015, 0.0, 0.0])
    for k in range(250):
        switch.update(_input(t + k * DT, p))
    t = _drive(switch, t + 0.25, t + 0.5, 0.03)  # moving again
    p = np.array([0.015 + 0.03 * 0.5, 0.0, 0.0])
    for k in range(250):
        switch.update(_input(t + k * DT, p))
    assert switch.state == SwitchState.CARRY


def test_a_requested_auto_is_resumed_after_a_discontinuity() -> None:
    switch, t = _carry()
    switch.request(t, Source.AUTO)
    assert (switch.source, switch.state) == (Source.AUTO, SwitchState.CARRY)
    assert switch.transitions[-1].cause == "operator request"
    switch.update(_input(t, np.array([0.015, 0, 0]), latched=True))
    assert switch.source == Source.MANUAL
    _drive(switch, t + DT, t + 0.9, 0.03)
    assert (switch.source, switch.state) == (Source.AUTO, SwitchState.CARRY)


def test_override_and_mode_request_buttons_name_their_cause() -> None:
    switch, t = _carry()
    switch.update(_input(t, np.zeros(3), buttons=Buttons(override=True)))
    assert switch.transitions[-1].cause == "operator override"
    count = len(switch.transitions)
    # override held in OPERATOR: no new transition
    switch.update(_input(t + DT, np.zeros(3)))
    switch.update(_input(t + 2 * DT, np.zeros(3), buttons=Buttons(override=True)))
    assert len(switch.transitions) == count
    switch.update(_input(t + 3 * DT, np.zeros(3), buttons=Buttons(mode_request=True)))
    assert switch.transitions[-1].cause == "operator mode request"
    assert switch.source == Source.SHARED


def test_handover_weight_and_blend() -> None:
    switch = CommandSwitch(SwitchParams(handover_time_s=0.2), FD, DT)
    r = np.eye(3)
    p_sent, p_manual, p_auto = np.zeros(3), np.array([0.0, 1e-3, 0]), np.array([4e-3, 0, 0])
    assert switch.handover_weight(0.0) == 1.0  # no handover yet
    switch.request(1.0, Source.AUTO)
    assert switch.handover_weight(0.9) == 0.0
    assert switch.handover_weight(1.05) == pytest.approx(0.25)
    assert switch.handover_weight(1.25) == 1.0 and switch.handover_weight(5.0) == 1.0
    p, _, w = switch.target(1.05, p_sent, p_manual, p_auto, r, r, np.zeros(6))
    assert w == pytest.approx(0.25)
    np.testing.assert_allclose(p, 0.75 * p_manual + 0.25 * p_auto)
    # a change mid-handover blends out from the target held at that moment
    switch.request(1.1, Source.MANUAL)
    p, _, w = switch.target(1.15, p_sent, p_manual, p_auto, r, r, np.zeros(6))
    held = 0.75 * p_manual + 0.25 * p_auto  # the last target computed before the change
    np.testing.assert_allclose(p, 0.75 * held + 0.25 * p_manual)
    p, _, w = switch.target(1.35, p_sent, p_manual, p_auto, r, r, np.zeros(6))
    assert w == 1.0
    np.testing.assert_array_equal(p, p_manual)
    instant = CommandSwitch(SwitchParams(handover_time_s=0.0), FD, DT)
    instant.request(1.0, Source.AUTO)
    assert instant.handover_weight(1.0) == 1.0


def test_handover_turns_the_orientation_along_the_geodesic() -> None:
    switch = CommandSwitch(SwitchParams(handover_time_s=0.2), FD, DT)
    r_manual = np.eye(3)
    r_auto = pin.exp3(np.array([0.0, 0.0, 0.4]))
    switch.request(1.0, Source.AUTO)
    _, rotation, _ = switch.target(
        1.05, np.zeros(3), np.zeros(3), np.zeros(3), r_manual, r_auto, np.zeros(6)
    )
    np.testing.assert_allclose(pin.log3(rotation), [0.0, 0.0, 0.1], atol=1e-12)


def test_shared_orientation_and_a_zero_manual_step() -> None:
    switch = CommandSwitch(SwitchParams(dead_band=0.1), FD, DT)
    p_sent, p_auto = np.zeros(3), np.array([1e-4, 2e-4, 0.0])
    r_manual, r_auto = pin.exp3(np.array([0.1, 0, 0])), np.eye(3)
    twist = np.array([0, 0, 0, 0, 0, 0.5])
    _, rotation = switch.shared_target(p_sent, p_sent, p_auto, r_manual, r_auto, twist)
    assert rotation is r_manual  # a rotation deflection over the dead band: the operator's
    _, rotation = switch.shared_target(p_sent, p_sent, p_auto, r_manual, r_auto, 0.1 * twist / 0.5)
    assert rotation is r_auto  # at the dead band: automation's
    # a deflection over the dead band with no manual motion yet: automation's position
    push = np.array([0.0, 0.5, 0, 0, 0, 0])
    p, _ = switch.shared_target(p_sent, p_sent, p_auto, r_manual, r_auto, push)
    np.testing.assert_array_equal(p, p_auto)
    at_band = np.array([0.0, -0.1, 0, 0, 0, 0])  # exactly the dead band: automation's
    p, _ = switch.shared_target(p_sent, np.array([0, -1e-4, 0]), p_auto, r_manual, r_auto, at_band)
    np.testing.assert_array_equal(p, p_auto)
    p_manual = np.array([0.0, -1e-4, 0.0])  # a negative deflection counts by its size
    p, _ = switch.shared_target(p_sent, p_manual, p_auto, r_manual, r_auto, -push)
    np.testing.assert_allclose(p, [1e-4, -1e-4, 0.0])


def test_shared_and_auto_candidates() -> None:
    switch = CommandSwitch(SwitchParams(handover_time_s=0.0), FD, DT)
    r = np.eye(3)
    p_sent, p_manual, p_auto = np.zeros(3), np.array([0.0, 1e-4, 0]), np.array([1e-4, 2e-4, 0])
    push = np.array([0.0, 0.5, 0, 0, 0, 0])
    switch.request(0.0, Source.SHARED)
    p, _, _ = switch.target(0.0, p_sent, p_manual, p_auto, r, r, push)
    np.testing.assert_allclose(p, [1e-4, 1e-4, 0.0])
    switch.request(0.0, Source.AUTO)
    p, _, _ = switch.target(0.0, p_sent, p_manual, p_auto, r, r, push)
    np.testing.assert_array_equal(p, p_auto)


def test_switch_params_bounds() -> None:
    with pytest.raises(ConfigError, match="dead_band"):
        SwitchParams(dead_band=1.0)
    assert SwitchParams(dead_band=0.99).dead_band == 0.99
    with pytest.raises(ConfigError, match="window_s"):
        SwitchParams(window_s=0.0)
    with pytest.raises(ConfigError, match=r"switch\.stall_time_s"):
        SwitchParams(stall_time_s=-1.0)


def test_the_turn_rate_window_is_window_s_long() -> None:
    switch = CommandSwitch(SwitchParams(window_s=0.1), FD, DT)
    assert switch._samples.maxlen == 101


def test_shared_blend_from_a_sent_command_away_from_the_origin() -> None:
    switch = CommandSwitch(SwitchParams(dead_band=0.1), FD, DT)
    p_sent = np.array([0.5, 0.4, 0.3])
    p_manual, p_auto = p_sent + np.array([0.0, 1e-4, 0.0]), p_sent + np.array([1e-4, 2e-4, 0.0])
    r_manual, r = pin.exp3(np.array([0.1, 0, 0])), np.eye(3)
    push = np.array([0.0, 0.5, 0, 0, 0, 0])
    p, _ = switch.shared_target(p_sent, p_manual, p_auto, r_manual, r, push)
    np.testing.assert_allclose(p, p_sent + np.array([1e-4, 1e-4, 0.0]), atol=1e-15)
    roll = np.array([0.0, 0.0, 0.0, 0.5, 0.0, 0.0])  # a rotation deflection only (about x)
    p, rotation = switch.shared_target(p_sent, p_manual, p_auto, r_manual, r, roll)
    assert rotation is r_manual
    np.testing.assert_array_equal(p, p_auto)  # no translation deflection: automation's
