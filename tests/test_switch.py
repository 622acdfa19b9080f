"""The command switch: its state machine, the SHARED blending rule and bumpless handover.

The closed-loop test runs the built-in hinge-then-slide compound in hybrid mode with the
scripted (assisted) operator, about 4 s of wall time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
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
    pc = log.numeric[:, 5:8]
    step = np.linalg.norm(np.diff(pc, axis=0), axis=1)
    limit = scenario.max_command_speed_m_per_s * scenario.dt_s
    changes = np.flatnonzero(np.diff(log.column("switch_state")) != 0)
    assert len(changes) == 4
    for k in changes:
        window = step[max(0, k - 5) : k + 50]
        assert window.max() <= limit + 1e-6
    assert step.max() <= limit + 1e-6
