"""The safety supervisor: every trigger provoked, the safe reaction and the log entry.

Unit tests feed the supervisor directly; the closed-loop ones run the default hinged panel
in hybrid mode for 1.5 s each (about 1 s of wall time each) with a fault injected: a jammed
truss, a frozen downlink, a failing QP, the stop button.
"""

from __future__ import annotations

import numpy as np
import pytest

import predforce.build as build
from predforce.control.assist import StationView
from predforce.control.devices.base import Buttons, DeviceInput
from predforce.control.qp import ArmController
from predforce.control.supervisor import (
    CAUSES,
    PROFILES,
    Action,
    SafetySupervisor,
    SupervisorInput,
    supervisor_limits,
)
from predforce.errors import ConfigError
from predforce.scenario import load_scenario, scenario_from_dict, scenario_to_dict
from predforce.simulation import simulate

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


def test_frozen_measurement_stream_holds_the_command(monkeypatch) -> None:
    class FrozenDownlink(build.Link):
        created = 0

        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            FrozenDownlink.created += 1
            self.frozen = FrozenDownlink.created == 1  # the first link is the downlink
            self.held = None

        def receive(self, t_s: float):
            item = super().receive(t_s)
            if self.frozen and t_s >= 1.0:
                return self.held
            self.held = item
            return item

    monkeypatch.setattr(build, "Link", FrozenDownlink)
    scenario = _scenario()
    result = simulate(scenario, source=_Pusher(_tangent0(scenario), 0.0))
    rows = _event_rows(result, "stale_measurement")
    assert len(rows) == 1
    t = result.log.column("t")
    assert 1.05 <= t[rows[0]] <= 1.06
    assert np.all(result.log.column("sup_action")[rows[0] :] == Action.HOLD)
    pd = result.log.numeric[rows[0] :, 8:11]
    np.testing.assert_allclose(pd, np.broadcast_to(pd[0], pd.shape), atol=1e-12)
    assert result.metrics["supervisor_events"][0]["cause"] == "stale_measurement"


def test_qp_failure_holds_the_command(monkeypatch) -> None:
    original = ArmController.step
    clock = {"k": 0}

    def failing_step(self, q, p, rotation, dt_s):
        result = original(self, q, p, rotation, dt_s)
        clock["k"] += 1
        if 1000 <= clock["k"] < 1020:
            return result._replace(v=np.zeros_like(result.v), status="infeasible", success=False)
        return result

    monkeypatch.setattr(ArmController, "step", failing_step)
    scenario = _scenario()
    result = simulate(scenario, source=_Pusher(_tangent0(scenario), 0.0))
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
