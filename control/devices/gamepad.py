"""A gamepad through pygame (SDL2), the optional ``gamepad`` extra.

Axis map (SDL game-controller layout; Xbox names, PlayStation in brackets):

=============================  =========  ===================================
control                        SDL index  device axis
=============================  =========  ===================================
left stick right (+)           axis 0     x  (right)
left stick up (SDL reads -)    axis 1     y  (forward), sign flipped
right stick up (SDL reads -)   axis 3     z  (up), sign flipped
right stick right (+)          axis 2     rz (yaw, sign flipped: right = clockwise)
LB / RB held [L1 / R1]         btn 4 / 5  rx (pitch) -1 / +1 while held
=============================  =========  ===================================

Buttons: A [cross] (0) = override, Y [triangle] (3) = mode request, B [circle] (1) = stop.
Sticks have a scaled dead zone (default 0.1). If the pad is unplugged (or never found)
the reading is zero input with an event; after it comes back, input stays zero until every
stick is back within the dead zone, so a held stick cannot make the command jump.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from predforce.control.devices.base import (
    Buttons,
    DeviceInput,
    DeviceUnavailableError,
    InputDevice,
    apply_dead_zone,
    sanitize,
    zero_input,
)

if TYPE_CHECKING:
    from pygame.joystick import JoystickType

AXIS_MAP = ((0, 0, 1.0), (1, 1, -1.0), (3, 2, -1.0), (2, 5, -1.0))
"""(SDL axis, device axis index in AXES, sign)."""
PITCH_BUTTONS = (4, 5)
OVERRIDE_BUTTON, STOP_BUTTON, MODE_BUTTON = 0, 1, 3


class Gamepad(InputDevice):
    """The first joystick SDL finds. Raises DeviceUnavailableError if pygame is missing."""

    name = "gamepad"

    def __init__(self, dead_zone: float = 0.1, index: int = 0) -> None:
        try:
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
            import pygame
        except ImportError as error:
            raise DeviceUnavailableError(
                f"the gamepad needs pygame ({error}); install the extra: pip install "
                "'predforce[gamepad]'"
            ) from None
        self._pygame = pygame
        pygame.display.init()
        pygame.joystick.init()
        self.dead_zone = dead_zone
        self.index = index
        self._joystick: JoystickType | None = None
        self._armed = False
        self._connect()

    def _connect(self) -> None:
        joystick = self._pygame.joystick
        if joystick.get_count() > self.index:
            self._joystick = joystick.Joystick(self.index)
            self._joystick.init()
            self._armed = False

    @staticmethod
    def _raw(pad: JoystickType) -> tuple[np.ndarray, Buttons]:
        values = np.zeros(6)
        for sdl_axis, axis, sign in AXIS_MAP:
            if sdl_axis < pad.get_numaxes():
                values[axis] = sign * pad.get_axis(sdl_axis)
        buttons = [pad.get_button(i) if i < pad.get_numbuttons() else 0 for i in range(6)]
        values[3] = float(buttons[PITCH_BUTTONS[1]]) - float(buttons[PITCH_BUTTONS[0]])
        return values, Buttons(
            bool(buttons[OVERRIDE_BUTTON]), bool(buttons[MODE_BUTTON]), bool(buttons[STOP_BUTTON])
        )

    def read(self) -> DeviceInput:
        """Pump SDL events, handle (un)plugging, read the axes through the dead zone."""
        pygame = self._pygame
        for event in pygame.event.get():
            if event.type == pygame.JOYDEVICEREMOVED:
                self._joystick = None
                return zero_input("gamepad unplugged: zero input")
            if event.type == pygame.JOYDEVICEADDED and self._joystick is None:
                self._connect()
        if self._joystick is None:
            self._connect()
            if self._joystick is None:
                return zero_input("no gamepad connected: zero input")
        try:
            values, buttons = self._raw(self._joystick)
        except pygame.error as error:
            self._joystick = None
            return zero_input(f"gamepad read failed ({error}): zero input")
        reading = sanitize(values, buttons)
        if reading.event is not None:
            return reading
        shaped = np.array([apply_dead_zone(v, self.dead_zone) for v in reading.deflection])
        if not self._armed:
            if np.any(shaped[[0, 1, 2, 5]]):
                return zero_input(buttons=buttons)
            self._armed = True
        return DeviceInput(shaped, buttons)

    def close(self) -> None:
        """Shut the joystick module down."""
        self._pygame.joystick.quit()
