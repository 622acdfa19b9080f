"""A scripted operator for hybrid operation, built on a simulated operator.

It starts the motion, hands over to the automation, re-establishes motion after a
discontinuity and makes the stop at the end. The switch tells it its source and state
(``observe_switch``), as the station's display tells a person:

- source MANUAL (START, DISCONTINUITY, OPERATOR, SAFETY): the inner operator's deflection
  (it follows the marks: drive along T to ``|Fd| / fp``, cancel the cross force);
- source SHARED or AUTO: hands off (zero deflection). The inner operator keeps watching
  the marks (its perception queue and forward-speed integrator run on), so when it takes
  over again its hand is already moving at the speed of the work;
- state END: the stop, scripted. The operator drops the held forward speed and eases the
  stick proportionally to the drive mark aimed at ``STOP_PRELOAD |Fd| / fp`` instead of
  ``|Fd| / fp``: ``u = sat(k_p (amount - (1 - STOP_PRELOAD) |Fd| / fp) f / v_max)``
  (``k_p`` the operator's drive gain, ``f`` the drive direction), a first-order approach
  with no overshoot, so the force falls to a light preload against the stop and stays
  there (the full operator model's speed integrator overshoots and pulls the panel back).
"""

from __future__ import annotations

import numpy as np

from predforce.control.assist import StationView
from predforce.control.devices.base import DeviceInput, zero_input
from predforce.control.switch import Source, SwitchState
from predforce.worlds.operators import AssistedOperator, UnassistedOperator

STOP_PRELOAD = 0.2
"""Fraction of |Fd| the operator keeps against the end stop."""


class HybridOperator:
    """Wraps a simulated operator (an :class:`InputSource`) for hybrid operation.

    Args:
        inner: the simulated operator who follows the marks.
        target_offset_m: ``|Fd| / fp`` [m], the drive mark's aim that the stop removes.
    """

    live = False

    def __init__(
        self, inner: AssistedOperator | UnassistedOperator, target_offset_m: float
    ) -> None:
        self.inner = inner
        self.name = f"hybrid-{inner.name}"
        self.target_offset_m = target_offset_m
        self.source = Source.MANUAL
        self.state = SwitchState.START

    def observe_switch(self, source: Source, state: SwitchState) -> None:
        """What the display shows about the switch this cycle."""
        self.source, self.state = source, state

    def read_input(self, t_s: float, view: StationView) -> DeviceInput:
        """The inner operator's reading, hands off while automated, the stop at the end."""
        reading = self.inner.read_input(t_s, view)
        if self.state == SwitchState.END:
            inner = self.inner
            drive = view.cues.drive
            error_m = drive.amount - (1.0 - STOP_PRELOAD) * self.target_offset_m
            speed = inner.params.drive_gain_per_s * error_m / inner.max_speed_m_per_s
            deflection = np.zeros(6)
            deflection[:3] = np.clip(speed * drive.direction, -1.0, 1.0)
            return DeviceInput(deflection, reading.buttons, reading.event)
        if self.source == Source.MANUAL:
            return reading
        return zero_input(reading.event, reading.buttons)

    def close(self) -> None:
        """Close the inner operator."""
        self.inner.close()
