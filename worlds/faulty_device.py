"""Fault injection: an input source whose device is unplugged for a while.

While disconnected the source reads zero input (the manual command holds; in hybrid the
switch sees no operator), with one event when the cable goes and one when it comes back.
A stick held over when the device comes back cannot jump the command: manual mode is rate
control, so a deflection sets a command velocity under the rate limit, never a position.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from predforce.control.devices.base import DeviceInput, InputSource, zero_input

if TYPE_CHECKING:
    from predforce.control.assist import StationView


class DisconnectingSource:
    """Wraps ``source``; disconnected from ``disconnect_at_s`` to ``reconnect_at_s``.

    The wrapped source keeps being read (a simulated operator keeps its own timing), but
    its readings are dropped while disconnected.
    """

    def __init__(
        self, source: InputSource, disconnect_at_s: float, reconnect_at_s: float | None
    ) -> None:
        self.source = source
        self.name = f"{source.name} (disconnecting)"
        self.live = source.live
        self.disconnect_at_s = disconnect_at_s
        self.reconnect_at_s = reconnect_at_s
        self._connected = True
        observe = getattr(source, "observe_switch", None)
        if observe is not None:
            self.observe_switch = observe

    def read_input(self, t_s: float, view: StationView) -> DeviceInput:
        """The wrapped source's input, or zero input while unplugged (events on change)."""
        reading = self.source.read_input(t_s, view)
        plugged = t_s < self.disconnect_at_s or (
            self.reconnect_at_s is not None and t_s >= self.reconnect_at_s
        )
        if plugged != self._connected:
            self._connected = plugged
            return zero_input("device reconnected" if plugged else "device disconnected")
        return reading if plugged else zero_input()

    def close(self) -> None:
        """Close the wrapped source."""
        self.source.close()
