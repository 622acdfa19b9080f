"""Manual mode: rate control from device deflections to the command position.

With deflections ``u`` (translation) and ``w`` (rotation) in the device frame, each in
[-1, 1], and ``R_dc`` the device -> command mapping at time t:

    dPc/dt = v_max R_dc u,        dR_cmd/dt = [omega_max R_dc w]x R_cmd

integrated once per cycle (``Pc += v_max R_dc u dt``, ``R_cmd <- exp(omega_max R_dc w dt)
R_cmd``). The stop button holds the command where it is.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from predforce.control.devices.base import DeviceInput
from predforce.errors import ConfigError


class RateControl:
    """Integrates device deflections into the command pose.

    Args:
        max_speed_m_per_s: command speed at full deflection [m/s].
        max_rate_rad_per_s: command angular rate at full deflection [rad/s].
    """

    def __init__(self, max_speed_m_per_s: float, max_rate_rad_per_s: float) -> None:
        for name, value in (
            ("manual_max_speed_m_per_s", max_speed_m_per_s),
            ("max_command_rate_rad_per_s", max_rate_rad_per_s),
        ):
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(name, value, "must be a finite number > 0")
        self.max_speed_m_per_s = float(max_speed_m_per_s)
        self.max_rate_rad_per_s = float(max_rate_rad_per_s)

    def step(
        self,
        p_cmd: np.ndarray,
        rotation_cmd: np.ndarray,
        reading: DeviceInput,
        device_to_command: np.ndarray,
        dt_s: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The command pose after one cycle of ``reading`` (new arrays)."""
        if reading.buttons.stop:
            return p_cmd.copy(), rotation_cmd.copy()
        velocity = self.max_speed_m_per_s * (device_to_command @ reading.translation)
        omega = self.max_rate_rad_per_s * (device_to_command @ reading.rotation)
        rotation = pin.exp3(omega * dt_s) @ rotation_cmd if np.any(omega) else rotation_cmd.copy()
        return p_cmd + velocity * dt_s, rotation
