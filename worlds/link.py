"""The simulated communication link: delay, jitter and packet loss, one direction each.

A :class:`Link` delivers a packet sent at ``t`` at ``t + delay_s + jitter`` (jitter ~ U(0,
jitter_s)), or never (probability ``loss``). The receiver holds the newest packet that has
arrived (zero-order hold); a packet overtaken by a newer one is discarded, so the stream
never goes back in time. It is the world's part of the link: the controller sees only what
comes out of it.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from predforce.errors import check_in_range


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
        self.delay_s = check_in_range("delay_s", delay_s, 0.0, 60.0)
        self.jitter_s = check_in_range("delay_jitter_s", jitter_s, 0.0, 60.0)
        self.loss = check_in_range("packet_loss", loss, 0.0, 0.99)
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
