"""Communication between the ground (operator, assist, generator) and the robot.

A :class:`Link` is one direction of the link: a packet sent at ``t`` arrives at
``t + delay_s + jitter`` (jitter ~ U(0, jitter_s)), or never (probability ``loss``). The
receiver holds the newest packet that has arrived (zero-order hold); a packet overtaken by
a newer one is discarded, so the stream never goes back in time.

Delay compensation (METHOD.md section 3) needs two things from the ground side:

- a :class:`CommandHistory` of the commands sent, keyed by their send time (the *stamp*).
  The robot echoes in its telemetry the stamp of the command that was in force when Pt was
  measured, so the ground pairs Pt with the right Pc:
  ``D_m = Pc(stamp) - Pt(t_m)`` is the force ``F / fp`` that was really applied at ``t_m``;
- a look-ahead: by the time a command sent now arrives (``lead = t_now - t_m + delay_s``
  after Pt was measured) the point has moved about ``ahead = v lead`` along the path, with
  ``v`` its speed along the tangent estimated from the telemetry (:class:`PointSpeed`).
  The tangent is predicted there by the estimator's ``predict(ahead)``.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections import deque
from typing import Any, NamedTuple

import numpy as np

from predforce.errors import ConfigError


class Telemetry(NamedTuple):
    """What the robot sends down every cycle.

    Attributes:
        t_s: time Pt was measured [s].
        p_act: measured point of action Pt, world [m].
        rotation_act: measured grasp orientation, world (3x3).
        command_stamp_s: send time of the command in force when Pt was measured [s].
    """

    t_s: float
    p_act: np.ndarray
    rotation_act: np.ndarray
    command_stamp_s: float


class SentCommand(NamedTuple):
    """A command as sent up: its stamp (send time [s]), position [m] and orientation."""

    stamp_s: float
    p_cmd: np.ndarray
    rotation_cmd: np.ndarray


def _check(name: str, value: float, lo: float, hi: float) -> float:
    number = float(value)
    if not math.isfinite(number) or not lo <= number <= hi:
        raise ConfigError(name, value, f"must be finite, in [{lo:g}, {hi:g}]")
    return number


class Link:
    """One direction of the communication link: delay, jitter and packet loss.

    Args:
        delay_s: fixed one-way delay [s], >= 0.
        jitter_s: extra delay drawn uniformly from [0, jitter_s] per packet [s].
        loss: probability that a packet is lost, in [0, 1).
        initial: the item the receiver holds before the first packet arrives.
        rng: random generator for jitter and loss (seeded by the caller).
    """

    def __init__(
        self,
        delay_s: float,
        initial: Any,
        jitter_s: float = 0.0,
        loss: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.delay_s = _check("delay_s", delay_s, 0.0, 60.0)
        self.jitter_s = _check("delay_jitter_s", jitter_s, 0.0, 60.0)
        self.loss = _check("packet_loss", loss, 0.0, 0.99)
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._in_flight: deque[tuple[float, float, Any]] = deque()
        self._held: Any = initial
        self._held_sent_s = -math.inf
        self.sent = 0
        self.lost = 0

    def send(self, t_s: float, item: Any) -> None:
        """Send ``item`` at time ``t_s`` (items must be sent in time order)."""
        self.sent += 1
        if self.loss > 0.0 and self._rng.random() < self.loss:
            self.lost += 1
            return
        jitter = self._rng.uniform(0.0, self.jitter_s) if self.jitter_s > 0.0 else 0.0
        self._in_flight.append((t_s + self.delay_s + jitter, t_s, item))

    def receive(self, t_s: float) -> Any:
        """The newest item (by send time) that has arrived by ``t_s``; held otherwise."""
        if self.jitter_s == 0.0:
            # Arrival order is send order: pop from the front.
            while self._in_flight and self._in_flight[0][0] <= t_s + 1e-9:
                _, sent_s, self._held = self._in_flight.popleft()
                self._held_sent_s = sent_s
            return self._held
        remaining: deque[tuple[float, float, Any]] = deque()
        for arrival_s, sent_s, item in self._in_flight:
            if arrival_s <= t_s + 1e-9:
                if sent_s > self._held_sent_s:
                    self._held, self._held_sent_s = item, sent_s
            else:
                remaining.append((arrival_s, sent_s, item))
        self._in_flight = remaining
        return self._held


class CommandHistory:
    """The commands sent, looked up by stamp; keeps the last ``horizon_s`` of them.

    Args:
        horizon_s: how long commands are kept [s]: at least the round trip plus jitter.
    """

    def __init__(self, horizon_s: float) -> None:
        self.horizon_s = _check("horizon_s", horizon_s, 0.0, 1e4)
        self._stamps: deque[float] = deque()
        self._commands: deque[SentCommand] = deque()

    def __len__(self) -> int:
        return len(self._commands)

    def append(self, command: SentCommand) -> None:
        """Record a sent command (stamps strictly increasing) and forget the too old."""
        if self._stamps and command.stamp_s <= self._stamps[-1]:
            raise ConfigError("stamp_s", command.stamp_s, "stamps must increase")
        self._stamps.append(command.stamp_s)
        self._commands.append(command)
        while len(self._stamps) > 2 and self._stamps[1] < command.stamp_s - self.horizon_s:
            self._stamps.popleft()
            self._commands.popleft()

    def at(self, stamp_s: float) -> SentCommand:
        """The command sent at ``stamp_s`` (or the last one sent before it, or the oldest)."""
        if not self._commands:
            raise LookupError("no command has been sent")
        index = bisect_right(self._stamps, stamp_s + 1e-12) - 1
        return self._commands[max(index, 0)]

    @property
    def latest(self) -> SentCommand:
        """The command sent last."""
        return self._commands[-1]


class PointSpeed:
    """Velocity of the point of action from the telemetry: ``v = (Pt_new - Pt_old) / dt``.

    The difference spans the newest ``window_s`` of distinct measurements.
    """

    def __init__(self, window_s: float = 0.1) -> None:
        self.window_s = _check("window_s", window_s, 1e-6, 1e3)
        self._points: deque[tuple[float, np.ndarray]] = deque()

    def update(self, t_s: float, p_act: np.ndarray) -> np.ndarray:
        """Add a measurement (repeats of the same time are ignored); return the velocity."""
        if not self._points or t_s > self._points[-1][0]:
            self._points.append((t_s, p_act))
            while len(self._points) > 2 and self._points[1][0] <= t_s - self.window_s:
                self._points.popleft()
        (t0, p0), (t1, p1) = self._points[0], self._points[-1]
        return (p1 - p0) / (t1 - t0) if t1 > t0 else np.zeros(3)
