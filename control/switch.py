"""The command switch of hybrid operation (docs/method.md section 3, patent paras. 0012, 0015).

Three sources feed the command: **MANUAL** (the operator's rate control only), **AUTO**
(the predictive-force generator only) and **SHARED** (both; manual has priority).

State machine (``SwitchState``; the source each state uses in brackets)::

    START [MANUAL] --(tangent valid and travel >= min_travel_m)--> CARRY [SHARED]
    CARRY --(latch engaged | kink | residual spike | tangent invalid > invalid_time_s)-->
        DISCONTINUITY [MANUAL]
    DISCONTINUITY --(no latch, tangent valid and steady, travel since the discontinuity
        >= reengage_travel_m)--> CARRY
    CARRY or DISCONTINUITY --(end stop | progress stalls with the force along T at
        target for stall_time_s)--> END [MANUAL]  (the operator makes the stop)
    any --(override button)--> OPERATOR [MANUAL], held until a mode request
    any --(mode request button: MANUAL -> SHARED -> AUTO -> MANUAL)--> OPERATOR or CARRY
    any --(supervisor)--> SAFETY [MANUAL], held until a mode request

A *kink* is the estimated tangent turning faster than ``kink_rate_deg_per_s`` (measured
over ``window_s``); a *stall* is the point's speed along T below ``stall_speed_m_per_s``.
A requested AUTO is left like CARRY (discontinuities and the end still go to MANUAL).

**Blending rule of SHARED** (manual priority): with ``m = Pm - p_sent`` the manual
increment of this cycle (rate control) and ``a = Pa - p_sent`` the automatic one, when the
translation deflection exceeds ``dead_band`` (largest axis) the manual increment
overrides the automatic one along its own direction ``e = m / |m|``::

    P_shared = p_sent + (a - (a . e) e) + m

(across ``e`` the automation keeps holding the force); within the dead band
``P_shared = Pa``. The orientation is the operator's when a rotation deflection exceeds
the dead band, else the automatic one.

**Bumpless handover**: every source computes its target from the same last sent command
``p_sent`` every cycle (the generator's estimator runs in every state, so its history
carries over). At a change of source at ``t0`` the target is blended from the outgoing
to the incoming source over ``handover_time_s``::

    P = (1 - w) P_out + w P_in,     w = (t - t0) / handover_time_s  in [0, 1]

(rotations along the geodesic), so the target starts where the outgoing source was and
moves over gradually. When a change comes in the middle of another handover, ``P_out``
is the blended target the switch was executing at ``t0``, held. The command then moves
toward the target under the command rate limit, so ``|dPc|`` per cycle never exceeds
``max_command_speed * dt``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import Enum, IntEnum
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from predforce.control.devices.base import Buttons
from predforce.errors import ConfigError, check_non_negative_fields


class Source(str, Enum):
    """The command source in use (its value is the ``mode`` column of log.csv)."""

    MANUAL = "manual"
    AUTO = "auto"
    SHARED = "shared"


class SwitchState(IntEnum):
    """State of the switch (its value is the ``switch_state`` column; 0 = no switch)."""

    START = 1
    CARRY = 2
    DISCONTINUITY = 3
    END = 4
    OPERATOR = 5
    SAFETY = 6


_MANUAL_STATES = (
    SwitchState.START,
    SwitchState.DISCONTINUITY,
    SwitchState.END,
    SwitchState.SAFETY,
)


@dataclass(frozen=True)
class SwitchParams:
    """Thresholds of the switch (defaults suit a truss moved at a few cm/s at 10 N).

    Attributes:
        dead_band: device deflection (fraction of full) below which SHARED ignores it.
        handover_time_s: blend time of a change of source [s] (0: at once).
        min_travel_m: travel of Pt from the start before SHARED [m].
        reengage_travel_m: travel after a discontinuity before SHARED again [m].
        kink_rate_deg_per_s: tangent turn rate taken as a kink [deg/s].
        residual_limit_m: estimator residual taken as a spike [m].
        invalid_time_s: how long an invalid tangent is tolerated in CARRY [s].
        stall_speed_m_per_s: speed along T below which progress has stalled [m/s].
        stall_time_s: how long a stall at the target force lasts before END [s].
        force_tolerance_ratio: "at target" means ``|F_t - |Fd|| <= ratio |Fd|``.
        window_s: window of the turn-rate and speed estimates [s].
    """

    dead_band: float = 0.1
    handover_time_s: float = 0.3
    min_travel_m: float = 0.01
    reengage_travel_m: float = 0.01
    kink_rate_deg_per_s: float = 90.0
    residual_limit_m: float = 0.002
    invalid_time_s: float = 0.2
    stall_speed_m_per_s: float = 0.002
    stall_time_s: float = 0.3
    force_tolerance_ratio: float = 0.3
    window_s: float = 0.1

    def __post_init__(self) -> None:
        check_non_negative_fields(self, "switch")
        if self.dead_band >= 1.0:
            raise ConfigError("switch.dead_band", self.dead_band, "must be < 1")
        if self.window_s <= 0.0:
            raise ConfigError("switch.window_s", self.window_s, "must be > 0")


class SwitchInput(NamedTuple):
    """What the switch sees in one cycle.

    Attributes:
        t_s: time [s].
        p_act: the latest measured Pt [m].
        tangent: the generator's estimated unit tangent.
        tangent_valid: whether that estimate is valid.
        residual_m: the estimator's fit residual [m].
        force_along_n: the measured force along the tangent [N].
        latched: a latch holds the point (latch sensor).
        at_end: the end stop is reached (end-stop sensor).
        buttons: the operator's buttons.
        measurement_fresh: a new Pt arrived recently; without one a standing point is no
            evidence of a stall (a frozen stream is not the end stop).
    """

    t_s: float
    p_act: np.ndarray
    tangent: np.ndarray
    tangent_valid: bool
    residual_m: float
    force_along_n: float
    latched: bool
    at_end: bool
    buttons: Buttons
    measurement_fresh: bool = True


class Transition(NamedTuple):
    """One change of state, for the log."""

    t_s: float
    state: SwitchState
    source: Source
    cause: str


class CommandSwitch:
    """Chooses the source each cycle and blends the targets across a change (module doc).

    Args:
        params: thresholds.
        target_force_n: |Fd| [N] (for the stall rule).
        dt_s: control period [s].
    """

    def __init__(self, params: SwitchParams, target_force_n: float, dt_s: float) -> None:
        self.params = params
        self.target_force_n = target_force_n
        self.dt_s = dt_s
        self.state = SwitchState.START
        self.source = Source.MANUAL
        self.transitions: list[Transition] = []
        self._auto_source = Source.SHARED
        self._handover_start_s = -math.inf
        self._previous = Source.MANUAL
        self._held: tuple[np.ndarray, np.ndarray] | None = None
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self._last_weight = 1.0  # the handover weight of the last target executed
        self._anchor: np.ndarray | None = None
        self._samples: deque[tuple[float, np.ndarray, np.ndarray]] = deque(
            maxlen=max(2, round(params.window_s / dt_s) + 1)
        )
        self._invalid_since_s: float | None = None
        self._stall_since_s: float | None = None
        self._last_buttons = Buttons()

    # ------------------------------------------------------------------ state machine

    def _go(self, t_s: float, state: SwitchState, cause: str, source: Source | None = None) -> None:
        if source is None:
            source = Source.MANUAL if state in _MANUAL_STATES else self._auto_source
        if state == SwitchState.CARRY:
            self._auto_source = source
        if source != self.source:
            # Mid-handover: now, or in the last target executed (a handover that ends at
            # this very cycle was last executed short of its end: starting again from the
            # outgoing source alone would skip the rest of that blend, a jump)
            mid_handover = self.handover_weight(t_s) < 1.0 or self._last_weight < 1.0
            self._held = self._last if mid_handover else None
            self._previous = self.source
            self._handover_start_s = t_s
        self.state, self.source = state, source
        self._anchor = None
        self._invalid_since_s = None
        self._stall_since_s = None
        self.transitions.append(Transition(t_s, state, source, cause))

    def force_manual(self, t_s: float, cause: str) -> None:
        """The supervisor's hand-over to MANUAL (held until the operator requests a mode)."""
        if self.state != SwitchState.SAFETY:
            self._go(t_s, SwitchState.SAFETY, cause)

    def request(self, t_s: float, source: Source, cause: str = "operator request") -> None:
        """The operator asks for a source: MANUAL is held; SHARED/AUTO run as CARRY."""
        if source == Source.MANUAL:
            self._go(t_s, SwitchState.OPERATOR, cause, Source.MANUAL)
        else:
            self._go(t_s, SwitchState.CARRY, cause, source)

    def _turn_rate_and_speed(self, inp: SwitchInput) -> tuple[float, float]:
        self._samples.append((inp.t_s, inp.p_act, inp.tangent))
        t0, p0, tangent0 = self._samples[0]
        span_s = inp.t_s - t0
        if span_s <= 0.0:
            return 0.0, 0.0
        cosine = min(1.0, max(-1.0, float(tangent0 @ inp.tangent)))
        speed = float((inp.p_act - p0) @ inp.tangent) / span_s
        return math.degrees(math.acos(cosine)) / span_s, speed

    def _buttons(self, inp: SwitchInput) -> bool:
        """Handle button presses (edges); True when one changed the state."""
        pressed, last = inp.buttons, self._last_buttons
        self._last_buttons = pressed
        if pressed.override and not last.override and self.state != SwitchState.OPERATOR:
            self.request(inp.t_s, Source.MANUAL, "operator override")
            return True
        if pressed.mode_request and not last.mode_request:
            following = {
                Source.MANUAL: Source.SHARED,
                Source.SHARED: Source.AUTO,
                Source.AUTO: Source.MANUAL,
            }
            self.request(inp.t_s, following[self.source], "operator mode request")
            return True
        return False

    def update(self, inp: SwitchInput) -> Source:
        """Advance the state machine by one cycle; the source to use now."""
        p = self.params
        turn_deg_per_s, speed = self._turn_rate_and_speed(inp)
        if self._buttons(inp):
            return self.source
        if self._anchor is None:
            self._anchor = inp.p_act
        travel = float(np.linalg.norm(inp.p_act - self._anchor))
        state, t_s = self.state, inp.t_s
        if state in (SwitchState.OPERATOR, SwitchState.SAFETY, SwitchState.END):
            return self.source
        if inp.at_end:
            self._go(t_s, SwitchState.END, "end stop")
            return self.source
        if state == SwitchState.START:
            if inp.tangent_valid and travel >= p.min_travel_m:
                self._go(t_s, SwitchState.CARRY, f"tangent valid after {travel * 1e3:.1f} mm")
            return self.source
        if state == SwitchState.DISCONTINUITY:
            if inp.latched:
                self._anchor = inp.p_act
            elif (
                inp.tangent_valid
                and travel >= p.reengage_travel_m
                and turn_deg_per_s < 0.5 * p.kink_rate_deg_per_s
            ):
                self._go(t_s, SwitchState.CARRY, "motion re-established")
            return self.source
        # CARRY
        cause = None
        if inp.latched:
            cause = "latch engaged"
        elif turn_deg_per_s > p.kink_rate_deg_per_s:
            cause = f"kink: tangent turning {turn_deg_per_s:.0f} deg/s"
        elif inp.residual_m > p.residual_limit_m:
            cause = f"estimator residual {inp.residual_m * 1e3:.2f} mm"
        elif not inp.tangent_valid:
            if self._invalid_since_s is None:
                self._invalid_since_s = t_s
            if t_s - self._invalid_since_s >= p.invalid_time_s:
                cause = "tangent invalid"
        else:
            self._invalid_since_s = None
        if cause is not None:
            self._go(t_s, SwitchState.DISCONTINUITY, cause)
            return self.source
        at_target = (
            abs(inp.force_along_n - self.target_force_n)
            <= p.force_tolerance_ratio * self.target_force_n
        )
        if speed < p.stall_speed_m_per_s and at_target and inp.measurement_fresh:
            if self._stall_since_s is None:
                self._stall_since_s = t_s
            if t_s - self._stall_since_s >= p.stall_time_s:
                self._go(t_s, SwitchState.END, "progress stalled at the target force")
        else:
            self._stall_since_s = None
        return self.source

    # ------------------------------------------------------------------ blending

    def handover_weight(self, t_s: float) -> float:
        """Weight ``w`` of the incoming source in [0, 1] (1 once the handover is over)."""
        h = self.params.handover_time_s
        if h <= 0.0:
            return 1.0
        return min(1.0, max(0.0, (t_s - self._handover_start_s) / h))

    def shared_target(
        self,
        p_sent: np.ndarray,
        p_manual: np.ndarray,
        p_auto: np.ndarray,
        rotation_manual: np.ndarray,
        rotation_auto: np.ndarray,
        deflection: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The SHARED target by the blending rule of the module doc."""
        dead = self.params.dead_band
        rotation = rotation_manual if np.max(np.abs(deflection[3:])) > dead else rotation_auto
        if np.max(np.abs(deflection[:3])) <= dead:
            return p_auto, rotation
        manual_step = p_manual - p_sent
        norm = float(np.linalg.norm(manual_step))
        if norm < 1e-15:
            return p_auto, rotation
        e = manual_step / norm
        auto_step = p_auto - p_sent
        return p_sent + auto_step - (auto_step @ e) * e + manual_step, rotation

    def target(
        self,
        t_s: float,
        p_sent: np.ndarray,
        p_manual: np.ndarray,
        p_auto: np.ndarray,
        rotation_manual: np.ndarray,
        rotation_auto: np.ndarray,
        deflection: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """(target position, target rotation, handover weight) of this cycle."""
        w = self.handover_weight(t_s)
        p_in, r_in = self._candidate(
            self.source, p_sent, p_manual, p_auto, rotation_manual, rotation_auto, deflection
        )
        if w < 1.0:
            if self._held is not None:
                p_out, r_out = self._held
            else:
                p_out, r_out = self._candidate(
                    self._previous,
                    p_sent,
                    p_manual,
                    p_auto,
                    rotation_manual,
                    rotation_auto,
                    deflection,
                )
            r_in = r_out @ pin.exp3(w * pin.log3(r_out.T @ r_in))
            p_in = (1.0 - w) * p_out + w * p_in
        self._last, self._last_weight = (p_in, r_in), w
        return p_in, r_in, w

    def _candidate(
        self,
        source: Source,
        p_sent: np.ndarray,
        p_manual: np.ndarray,
        p_auto: np.ndarray,
        rotation_manual: np.ndarray,
        rotation_auto: np.ndarray,
        deflection: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        if source == Source.MANUAL:
            return p_manual, rotation_manual
        if source == Source.AUTO:
            return p_auto, rotation_auto
        return self.shared_target(
            p_sent, p_manual, p_auto, rotation_manual, rotation_auto, deflection
        )
