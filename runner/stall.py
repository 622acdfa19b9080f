"""Why a run did not complete: a stall, read from what the run logged.

A run that stalls (the mechanism holds the point while the arm keeps pushing, the
operator's device gives no input, the supervisor holds the command) still runs its whole
``duration_s``; :func:`diagnose_stall` says afterwards, in one sentence that names the
scenario field most likely behind it, what happened:

- **stalled**: the point of action has not moved by more than ``STALL_TOLERANCE_M`` for the
  last ``STALL_MIN_S`` (or ``stop_on_stall_s``, if shorter) of the run. The cause is looked
  for in this order: the plant's ``latched`` column (a latch that does not release:
  ``latch_release_force_n``), a jam at ``jam_at_s_m``, the supervisor's action (a HOLD or
  STOP, and its cause), the operator's device (device events, an unplugged device:
  ``faults.device_disconnect_at_s``), then the force along the path: at the target while
  the point does not move (``friction_n`` above ``target_force_n``, or a blocked
  mechanism), or below it (the mode's own limits);
- **still moving**: the run ended (``duration_s``) before the end of the path; the time
  still needed at the last speed is estimated, and a force along the path below the
  target explained (the mode's own limits).

Either may add that the supervisor relaxed the command over and over (RELAX episodes of
``force_limit`` or ``torque_limit``: ``force_limit_n`` too close to ``target_force_n``).

The result goes to ``metrics.json`` as ``stall_reason`` (null for a completed run) and
``stalled_at_s`` (the time the point stopped; null when it did not stall), and to the
summary ``predforce run`` prints.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np

from predforce.control.supervisor import CAUSES, Action
from predforce.metrics import WINDOW_END_FRACTION
from predforce.scenario import Scenario

STALL_TOLERANCE_M = 1e-4
"""Motion of the point of action [m] below which it counts as not moving."""
STALL_MIN_S = 0.5
"""Least time without motion at the end of a run for a stall [s]."""
RELAX_REPEATS = 3
"""RELAX episodes from this many on are reported."""
AT_TARGET_RATIO = 0.9
"""The force along the path is "at the target" from this fraction of it on."""
SPEED_WINDOW_S = 1.0
"""The last speed of a run still moving is measured over this time [s]."""

_RELAX_CODES = (CAUSES.index("force_limit") + 1, CAUSES.index("torque_limit") + 1)
_OPERATED = ("manual", "hybrid")
_PERSON_DEVICES = ("gamepad", "keyboard", "spacemouse")


class LogColumns(Protocol):
    """What the diagnosis reads of a log: a column by name (a RunLog, a LogTable)."""

    def column(self, name: str) -> np.ndarray: ...

    def __len__(self) -> int: ...


class StallDiagnosis(NamedTuple):
    """Why a run did not complete, for metrics.json.

    Attributes:
        stall_reason: one sentence (None: the run completed, or a run still going has not
            stalled).
        stalled_at_s: the time from which the point did not move [s] (None: no stall).
    """

    stall_reason: str | None
    stalled_at_s: float | None


NO_STALL = StallDiagnosis(None, None)


def diagnose_stall(
    scenario: Scenario,
    log: LogColumns,
    length_m: float,
    *,
    finished: bool = True,
    events: Sequence[str] = (),
    supervisor_events: Sequence[Mapping[str, Any]] = (),
) -> StallDiagnosis:
    """Why the run of ``scenario`` logged in ``log`` did not complete (module doc).

    Args:
        scenario: the scenario that ran.
        log: its log (the rows so far).
        length_m: the true path's length [m].
        finished: the run ended by itself (its duration, or a stall stop); False for a run
            still going (a checkpoint) or interrupted: then only a stall is reported, not
            the end of the time.
        events: the run's event lines (``t=... s: ...``), for a device's own message.
        supervisor_events: the supervisor's event records, for the detail of a RELAX.
    """
    if len(log) == 0:
        return NO_STALL
    t_s, s_m = log.column("t"), log.column("s")
    if s_m[-1] >= WINDOW_END_FRACTION * length_m:
        return NO_STALL
    first = stall_start(s_m)
    min_s = STALL_MIN_S
    if scenario.stop_on_stall_s is not None:
        min_s = min(min_s, scenario.stop_on_stall_s)
    stalled = t_s[-1] - t_s[first] >= min_s - 0.5 * scenario.dt_s
    where = f"s = {s_m[-1]:.3g} m ({100.0 * s_m[-1] / length_m:.0f} % of the path)"
    relax = _relax_note(scenario, log, supervisor_events)
    if stalled:
        since = "the start" if first == 0 else f"t = {t_s[first]:.1f} s"
        cause = _stall_cause(scenario, log, first, events)
        reason = f"stalled at {where} from {since}: {cause}" + (f"; {relax}" if relax else "")
        if scenario.stop_on_stall_s is not None and t_s[-1] < scenario.duration_s - min_s:
            reason += f" (the run stopped at t = {t_s[-1]:.1f} s: stop_on_stall_s)"
        return StallDiagnosis(reason, float(t_s[first]))
    if not finished:
        return NO_STALL
    return StallDiagnosis(_still_moving(scenario, log, length_m, relax), None)


def stall_start(s_m: np.ndarray, tolerance_m: float = STALL_TOLERANCE_M) -> int:
    """The first row from which ``s`` stays within ``tolerance_m`` to the end (its range)."""
    reversed_s = s_m[::-1]
    spread = np.maximum.accumulate(reversed_s) - np.minimum.accumulate(reversed_s)
    inside = np.flatnonzero(spread > tolerance_m)
    return len(s_m) - int(inside[0]) if inside.size else 0


def _median_along(log: LogColumns, first: int) -> float:
    return float(np.median(log.column("f_along")[first:]))


def _stall_cause(
    scenario: Scenario, log: LogColumns, first: int, events: Sequence[str]
) -> str:
    """The likeliest cause of a stall from row ``first`` on, naming the scenario field."""
    target, along = scenario.target_force_n, _median_along(log, first)
    s_stall = float(log.column("s")[-1])
    if log.column("latched")[-1] > 0.5:
        release = scenario.latch_release_force_n
        text = (
            f"a latch holds the point and does not release: the force along the path is"
            f" {along:.3g} N, not above latch_release_force_n={release:g}"
        )
        if release >= target:
            return text + (
                f", which is above target_force_n={target:g}: lower latch_release_force_n"
                " below it or raise target_force_n"
            )
        return text + f" (target_force_n={target:g} is not reached along the path at the latch)"
    jam = scenario.jam_at_s_m
    if jam is not None and abs(s_stall - jam) <= STALL_TOLERANCE_M:
        return (
            f"the truss is jammed at jam_at_s_m={jam:g} (fault injection): the force along the"
            f" path is {along:.3g} N but nothing moves past it"
        )
    held = _supervisor_cause(scenario, log)
    if held is not None:
        return held
    if scenario.mode in _OPERATED:
        device = _device_cause(scenario, log, first, events)
        if device is not None:
            return device
    return _force_cause(scenario, along)


def _supervisor_cause(scenario: Scenario, log: LogColumns) -> str | None:
    """A HOLD or STOP of the supervisor at the end of the run, with its cause."""
    action = int(log.column("sup_action")[-1])
    if action not in (Action.HOLD, Action.STOP):
        return None
    codes = log.column("sup_event")
    begun = np.flatnonzero(codes > 0)
    cause = CAUSES[int(codes[begun[-1]]) - 1] if begun.size else "unknown"
    since = f" since t = {log.column('t')[begun[-1]]:.1f} s" if begun.size else ""
    hints = {
        "joint_margin": "a joint came within the supervisor's joint margin of its limit (a STOP"
        " lasts to the end of the run): move the path or the robot (robot_base)",
        "emergency_stop": "the stop button was pressed (a STOP lasts to the end of the run)",
        "qp_failure": "the joint-velocity QP fails (qp_failures in metrics.json; try another"
        " solver)",
        "estimate_invalid": "the tangent estimate stays invalid (the point does not move enough"
        " to estimate it; estimator, estimator_params)",
        "stale_measurement": "no new Pt arrives within the stale timeout (stale_timeout_s;"
        " delay_s, packet_loss, faults.freeze_at_s)",
    }
    name = Action(action).name
    return f"the supervisor holds the command ({name}, {cause}{since}): " + hints.get(cause, "")


def _device_cause(
    scenario: Scenario, log: LogColumns, first: int, events: Sequence[str]
) -> str | None:
    """No operator input: an unplugged device (fault injection) or a device's events."""
    faults, end_s = scenario.faults, float(log.column("t")[-1])
    unplugged = faults.device_disconnect_at_s
    if unplugged is not None and unplugged <= end_s:
        back = faults.device_reconnect_at_s
        if back is None or back > end_s:
            later = "" if back is None else f" (faults.device_reconnect_at_s={back:g} is later)"
            return (
                f"the operator's device was unplugged at t = {unplugged:g} s"
                f" (faults.device_disconnect_at_s) and not plugged back in{later}: no input"
            )
    device_ok = log.column("device_ok")
    bad = np.flatnonzero(device_ok[first:] < 0.5)
    if not bad.size and not (scenario.operator in _PERSON_DEVICES and first == 0):
        return None
    message = next((line for line in reversed(events) if "measurement" not in line), None)
    said = f": {message.partition(': ')[2]!r}" if message else ""
    if scenario.operator in _PERSON_DEVICES:
        return (
            f"no input from the {scenario.operator}{said} (device events on {bad.size} cycles):"
            " connect it, or run a simulated operator (--operator assisted)"
        )
    return f"the operator's device reports events{said}: no input"


def _force_cause(scenario: Scenario, along: float) -> str:
    """The force along the path, at the target or below it, and the field behind it."""
    target, friction = scenario.target_force_n, scenario.friction_n
    if along >= AT_TARGET_RATIO * target:
        shown = "" if abs(along - target) <= 0.02 * target else f" ({along:.3g} N)"
        text = (
            f"the force along the path is at the {target:g} N target{shown} but the point does"
            " not move"
        )
        if friction >= along:
            return (
                text + f"; friction_n={friction:g} is above target_force_n={target:g}: lower"
                " friction_n or raise target_force_n"
            )
        return text + f" (friction_n={friction:g}): something blocks the mechanism"
    text = f"the force along the path is only {along:.3g} N (target_force_n={target:g})"
    if along <= friction:
        text += f", not above friction_n={friction:g}"
    hints = {
        "force-accommodation": "the force-accommodation baseline pushes along the initial"
        " tangent only, and the path has turned away from it",
        "model-based": "the model-based baseline follows the designed path, and the true one"
        " differs (model_error)",
        "manual": f"the operator ({scenario.operator}) does not push along the path",
        "hybrid": f"neither the automation nor the operator ({scenario.operator}) pushes",
    }
    return text + ": " + hints.get(
        scenario.mode,
        "the arm does not reach the command (joint limits, reach, max_command_speed_m_per_s)",
    )


def _relax_note(
    scenario: Scenario, log: LogColumns, supervisor_events: Sequence[Mapping[str, Any]]
) -> str:
    """"the supervisor relaxed N times ..." when RELAX episodes repeat, else ""."""
    relaxes = int(np.count_nonzero(np.isin(log.column("sup_event"), _RELAX_CODES)))
    if relaxes < RELAX_REPEATS:
        return ""
    from predforce.build import supervisor_limits_of

    limit = supervisor_limits_of(scenario).force_limit_n
    detail = next(
        (
            f" ({event['cause']}: {event['detail']})"
            for event in supervisor_events
            if event.get("action") == "relax"
        ),
        "",
    )
    target = scenario.target_force_n
    text = f"the supervisor relaxed the command {relaxes} times{detail}"
    if limit <= 1.5 * target:
        return text + (
            f": its force limit {limit:g} N (force_limit_n, or the {scenario.supervisor_profile}"
            f" profile's) leaves no margin over target_force_n={target:g}; raise force_limit_n"
        )
    return text + ": the force or torque overshoots the limits (force_limit_n, torque_limit_n_m)"


def _still_moving(scenario: Scenario, log: LogColumns, length_m: float, relax: str) -> str:
    """The reason of a run that ended (its duration) while the point still moved."""
    t_s, s_m = log.column("t"), log.column("s")
    recent = np.flatnonzero(t_s >= t_s[-1] - SPEED_WINDOW_S)
    j = int(recent[0]) if recent.size else 0
    span_s = float(t_s[-1] - t_s[j])
    speed = float(s_m[-1] - s_m[j]) / span_s if span_s > 0 else 0.0
    left_m = WINDOW_END_FRACTION * length_m - float(s_m[-1])
    text = (
        f"the run ended (duration_s={scenario.duration_s:g}) at s = {s_m[-1]:.3g} m"
        f" ({100.0 * s_m[-1] / length_m:.0f} % of the path), the point still moving at"
        f" {1000.0 * speed:.3g} mm/s"
    )
    if speed > 0:
        text += f"; about {left_m / speed:.3g} s more at that speed (raise duration_s)"
    along = _median_along(log, j)
    if along < AT_TARGET_RATIO * scenario.target_force_n and not relax:
        text += "; " + _force_cause(scenario, along)  # why it is slow
    return text + (f"; {relax}" if relax else "")


class StallWatch:
    """Whether a run has stalled for ``stop_after_s`` (``stop_on_stall_s``), cycle by cycle:
    the arc length has stayed within ``STALL_TOLERANCE_M`` (its range) that long."""

    def __init__(self, stop_after_s: float, s_m: float) -> None:
        self.stop_after_s = stop_after_s
        self._since_s, self._low_m, self._high_m = 0.0, s_m, s_m

    def stalled(self, t_s: float, s_m: float) -> bool:
        """Take the arc length at ``t_s``; True once it has stood still long enough."""
        low, high = min(self._low_m, s_m), max(self._high_m, s_m)
        if high - low > STALL_TOLERANCE_M:
            self._since_s, self._low_m, self._high_m = t_s, s_m, s_m
            return False
        self._low_m, self._high_m = low, high
        return t_s - self._since_s >= self.stop_after_s
