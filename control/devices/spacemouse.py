"""A 3Dconnexion SpaceMouse through ``pyspacemouse`` (the optional ``spacemouse`` extra).

6-DoF: the puck's x (right), y (forward), z (up) and its pitch, roll, yaw map to
``(x, y, z, rx, ry, rz)``; the left button is override, the right button stop.
"""

from __future__ import annotations

from predforce.control.devices.base import (
    Buttons,
    DeviceInput,
    DeviceUnavailableError,
    InputDevice,
    apply_dead_zone,
    sanitize,
    zero_input,
)


class SpaceMouse(InputDevice):
    """Reads a SpaceMouse; DeviceUnavailableError if pyspacemouse or the device is missing."""

    name = "spacemouse"

    def __init__(self, dead_zone: float = 0.05) -> None:
        try:
            import pyspacemouse
        except ImportError:
            raise DeviceUnavailableError(
                "the SpaceMouse needs pyspacemouse: pip install 'predforce[spacemouse]'"
            ) from None
        self._module = pyspacemouse
        self.dead_zone = dead_zone
        if not pyspacemouse.open():
            raise DeviceUnavailableError("no SpaceMouse found (is it plugged in, with access?)")

    def read(self) -> DeviceInput:
        """The latest state; garbage or a lost device gives zero input and an event."""
        try:
            state = self._module.read()
        except Exception as error:  # the HID layer raises OSError and its own errors
            return zero_input(f"SpaceMouse read failed ({error}): zero input")
        if state is None:
            return zero_input("SpaceMouse returned no state: zero input")
        raw = (state.x, state.y, state.z, state.pitch, state.roll, state.yaw)
        buttons = [*getattr(state, "buttons", []), 0, 0]
        reading = sanitize(raw, Buttons(override=bool(buttons[0]), stop=bool(buttons[1])))
        if reading.event is not None:
            return reading
        shaped = [apply_dead_zone(v, self.dead_zone) for v in reading.deflection]
        return sanitize(shaped, reading.buttons)

    def close(self) -> None:
        """Close the HID device."""
        self._module.close()
