"""The ground station: what runs beside the operator, on the far side of the link.

Every cycle, from the telemetry that has come down (never the robot's state itself):

1. watch the stream's arrivals: it is *stale* when nothing new has come for the timeout;
2. the assist: pair Pt with the Pc in force when it was measured, estimate the tangent,
   predict under delay if compensating, and compute the marks in the device's frame;
3. read the input device (or simulated operator), who sees those marks (while the
   operator's hold is on, the command stays where it is);
4. pick the command: the operator's rate command (manual), the command switch (hybrid),
   the automatic generator from telemetry (auto on the ground; held while stale), or
   nothing when the generator is on board;
5. rate-limit the command and keep it in the history that pairs the telemetry.

Under shared control (``shared``, :mod:`predforce.control.shared`) the command also carries
the set point ``a`` along the path, which the arm's local loop applies along its own
tangent: the automatic source asks for ``|Fd| / fp``; the operator's motion along the
tangent the station knows moves ``a``, less the advance of the point a fitted admittance
predicts (model-mediated: the drive mark, ``|Fd| / fp - a``, answers at once, not a round
trip later, and the arm applies ``fp a``); the switch blends the two as it blends positions (both
embedded on the tangent, ``a T``); a supervisor reaction asks for ``a = 0``. ``a`` moves
by at most the rate limit per cycle.

Only the command (and the stop button, a separate channel) goes up the link.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from predforce.control.assist import AssistStation, StationView
from predforce.control.delay import CommandHistory, SentCommand, Telemetry
from predforce.control.devices.base import DeviceInput, InputSource
from predforce.control.hybrid import HybridCommander
from predforce.control.modes import CommandGenerator, CommandTarget, Measurement
from predforce.control.modes.manual import RateControl
from predforce.control.rule import RateLimit, step_toward, turn_toward
from predforce.control.shared import MAX_FORCE_RATIO
from predforce.errors import ConfigError

CUE_LOG_EVERY = 10
"""Cycles between refreshes of the marks when nobody looks at them (no operator, no
compensated generator, no delay, no viewer): then they are only logged."""


class GroundOutput(NamedTuple):
    """What one ground cycle produced.

    Attributes:
        command: the command to send up, or None (generator on board).
        target: the command source's target (Pd, orientation, tangent).
        view: what the station knows (paired telemetry, tangent, the marks).
        view_refreshed: ``view`` was recomputed this cycle (else it is the last one).
        reading: the input device's reading, or None without a device.
        stale: the telemetry stream is stale.
        stale_hold: the automatic source held its command for it.
        deflection: the device's latest deflections (6,) (zeros before any reading).
    """

    command: SentCommand | None
    target: CommandTarget
    view: StationView
    view_refreshed: bool
    reading: DeviceInput | None
    stale: bool
    stale_hold: bool
    deflection: np.ndarray


class GroundStation:
    """The ground side of the system (see the module doc).

    Args:
        station: the assist station (tangent estimate, pairing, prediction, marks).
        rate: the command's rate limit.
        dt_s: the control period [s].
        stale_timeout_s: longest time without new telemetry before the stream is stale [s].
        generator: the automatic source run on the ground (auto, hybrid), or None.
        source: the input device or simulated operator (manual, hybrid), or None.
        commander: the hybrid switch with its generator and supervisor, or None.
        rate_control: the operator's rate command (manual, hybrid).
        compensated_target: in auto, aim from the station's prediction (delay
            compensation) instead of the raw telemetry.
        sends_commands: False when the generator is on board (the station only displays).
        cue_every: cycles between refreshes of the marks (1: every cycle).
        shared: shared control: send the set point along the path (module doc).
    """

    def __init__(
        self,
        station: AssistStation,
        rate: RateLimit,
        dt_s: float,
        stale_timeout_s: float,
        *,
        generator: CommandGenerator | None = None,
        source: InputSource | None = None,
        commander: HybridCommander | None = None,
        rate_control: RateControl | None = None,
        compensated_target: bool = False,
        sends_commands: bool = True,
        cue_every: int = 1,
        shared: bool = False,
    ) -> None:
        self.shared = shared
        self.along_m = 0.0
        self.station = station
        self.history: CommandHistory = station.history
        self.dt_s = dt_s
        self.max_step_m = rate.max_step_m(dt_s)
        self.max_turn_rad = rate.max_turn_rad(dt_s)
        self.stale_timeout_s = stale_timeout_s
        self.generator = generator
        self.source = source
        self.commander = commander
        self.rate_control = rate_control
        self.compensated_target = compensated_target
        self.sends_commands = sends_commands
        self.cue_every = cue_every
        self.events: list[str] = []
        self.device_events = 0
        self.stale_cycles = 0

    def reset(
        self,
        p_cmd: np.ndarray,
        rotation_cmd: np.ndarray,
        initial_tangent: np.ndarray,
        first_arrival_s: float,
    ) -> None:
        """Start from the arm's command in force (the tool pose): the history holds it,
        stamped one cycle before the start; the stale clock starts at ``first_arrival_s``,
        when the first telemetry can arrive."""
        self._p_sent, self._rotation_sent = p_cmd.copy(), rotation_cmd.copy()
        self.history.append(SentCommand(-self.dt_s, p_cmd.copy(), rotation_cmd.copy()))
        self._target = CommandTarget(self._p_sent, self._rotation_sent, initial_tangent, False)
        self._last_stamp_s, self._last_arrival_s = 0.0, first_arrival_s
        self._was_stale = False
        self.along_m = 0.0
        self._p_manual = self._p_sent
        self._cycle = 0
        self._deflection = np.zeros(6)

    def step(self, t_s: float, telemetry: Telemetry) -> GroundOutput:
        """One ground cycle on the telemetry held at ``t_s``."""
        echoed = telemetry.command  # the on-board source's command, when it is on board
        newer = echoed is not None and echoed.stamp_s > self.history.latest.stamp_s
        if newer and not self.sends_commands:
            self.history.append(echoed)  # type: ignore[arg-type]
        stale = self._watch(t_s, telemetry)
        refreshed = self._cycle % self.cue_every == 0
        self._cycle += 1
        if refreshed:
            self._view = self.station.update(t_s, telemetry)
        view = self._view
        reading = None
        stale_hold = False
        if self.source is not None:
            reading = self.source.read_input(t_s, view)
            if reading.event is not None:
                self.device_events += 1
                self.events.append(f"t={t_s:.3f} s: {reading.event}")
            self._target = self._operator_target(t_s, telemetry, reading, view)
            if reading.buttons.hold:  # the operator's pause: the command stays where it is
                self._target = CommandTarget(
                    self._p_sent, self._rotation_sent, self._target.tangent, False
                )
        elif not self.sends_commands:
            return GroundOutput(
                None, self._target, view, refreshed, None, stale, False, self._deflection
            )
        elif stale:
            self._target = CommandTarget(
                self._p_sent, self._rotation_sent, self._target.tangent, False
            )
            self.stale_cycles += 1
            stale_hold = True
        elif self.compensated_target:
            target_force_n = self.station.target_force_n
            self._target = CommandTarget(
                view.target_command(self._p_sent, target_force_n, self.station.stiffness_n_per_m),
                view.rotation_ahead,
                view.tangent,
                view.tangent_valid,
            )
        elif self.generator is not None:
            self._target = self.generator.target(Measurement(*telemetry[:3]))
        along_m, p_goal = None, self._target.p_target
        if self.shared:
            held = stale_hold or (reading is not None and reading.buttons.hold)
            along_m = self._along_set_point(view, held)
            if self.commander is not None:  # the switch's target is a set point (a T)
                p_goal = self._p_manual
        self._p_sent = step_toward(self._p_sent, p_goal, self.max_step_m)
        self._rotation_sent = turn_toward(
            self._rotation_sent, self._target.rotation_target, self.max_turn_rad
        )
        # The ground supervisor's release of the grasp orientation (a relax with a joint at
        # its limit): the arm's QP aims at the position alone.
        commander = self.commander
        release = 0 if commander is None else int(commander.supervisor.orientation_release)
        sent = SentCommand(t_s, self._p_sent, self._rotation_sent, along_m, release)
        self.history.append(sent)
        return GroundOutput(
            sent, self._target, view, refreshed, reading, stale, stale_hold, self._deflection
        )

    def _along_set_point(self, view: StationView, held: bool) -> float:
        """The shared-control set point ``a`` to send (rate-limited toward its target):
        the automatic source's ``|Fd| / fp``, the operator's ``a`` plus their motion along
        the tangent, or the switch's blend of the two (``_operator_target``)."""
        if held:
            return self.along_m
        station = self.station
        if self.source is None:
            wanted_m = station.target_force_n / station.stiffness_n_per_m
        elif self.commander is None:
            wanted_m = self._manual_set_point(self._target.p_target - self._p_sent, view.tangent)
        else:  # the switch's target is already on the tangent (a T)
            wanted_m = float(self._target.p_target @ view.tangent)
        step_m = min(max(wanted_m - self.along_m, -self.max_step_m), self.max_step_m)
        max_along_m = MAX_FORCE_RATIO * station.target_force_n / station.stiffness_n_per_m
        self.along_m = min(max(self.along_m + step_m, 0.0), max_along_m)
        return self.along_m

    def _manual_set_point(self, motion_m: np.ndarray, tangent: np.ndarray) -> float:
        """The operator's set point: ``a`` plus their command motion along the tangent,
        less the advance of the point that the fitted admittance predicts over the cycle
        (model-mediated: the operator pushes a modelled structure without the round trip,
        the arm applies the force ``fp a`` that results)."""
        along_m = self.along_m + float(motion_m @ tangent)
        advance_m = self.station.admittance.speed(self.station.stiffness_n_per_m * along_m)
        return along_m - min(max(advance_m * self.dt_s, 0.0), max(along_m, 0.0))

    def _watch(self, t_s: float, telemetry: Telemetry) -> bool:
        """Whether the stream is stale; logs the changes as events."""
        if telemetry.t_s > self._last_stamp_s:
            self._last_stamp_s, self._last_arrival_s = telemetry.t_s, t_s
        stale = t_s - self._last_arrival_s > self.stale_timeout_s
        if stale != self._was_stale:
            self._was_stale = stale
            self.events.append(
                f"t={t_s:.3f} s: "
                + ("measurement stale: command held" if stale else "measurement back")
            )
        return stale

    def _operator_target(
        self, t_s: float, telemetry: Telemetry, reading: DeviceInput, view: StationView
    ) -> CommandTarget:
        """The manual target, or the switch's between it and the automatic one (hybrid)."""
        self._deflection = reading.deflection
        if self.rate_control is None:
            raise ConfigError("rate_control", None, "an input source needs a rate control")
        p_manual, rotation_manual = self.rate_control.step(
            self._p_sent, self._rotation_sent, reading, view.device_to_command, self.dt_s
        )
        if self.commander is None:
            return CommandTarget(p_manual, rotation_manual, view.tangent, view.tangent_valid)
        if telemetry.force_n is not None and telemetry.q is not None:
            torque = telemetry.torque_n_m if telemetry.torque_n_m is not None else np.zeros(3)
            self.commander.observe(telemetry.force_n, torque, telemetry.q, telemetry.qp_ok)
        p_sent = self._p_manual = self._p_sent
        if self.shared:  # the switch blends set points, embedded on the tangent as a T
            tangent = view.tangent
            p_sent, self._p_manual = self.along_m * tangent, p_manual
            p_manual = self._manual_set_point(p_manual - self._p_sent, tangent) * tangent
        return self.commander.target(
            t_s,
            p_sent,
            self._rotation_sent,
            (p_manual, rotation_manual),
            reading,
            Measurement(*telemetry[:3]),
            view,
            telemetry.latched,
            telemetry.at_end,
        )
