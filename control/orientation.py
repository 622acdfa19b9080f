"""Torque cancellation: the orientation command follows the grasp's measured orientation.

With a rotational stiffness k, the torque on the grasp is ``tau = k log(R_cmd R_act^T)``.
Commanding ``R_cmd = exp(w_hat * lead_s) R_act``, where ``w_hat`` is the angular velocity
estimated from the measured history, keeps that torque near zero while the grasp turns.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pinocchio as pin

from predforce.control.rule import check_rotation
from predforce.errors import ConfigError, check_number


class OrientationFollower:
    """Estimates the grasp's angular velocity from measured rotations and predicts it ahead.

    The history keeps one rotation every ``stride`` cycles over ``window_s``; the angular
    velocity is the rotation between the oldest and newest kept sample over their time
    apart, refreshed when a sample is kept (so most cycles cost a counter increment).

    Raises:
        ConfigError: ``window_s`` or ``dt_s`` not finite and > 0, ``stride`` not an int
            >= 1, or a window of more than 100 000 samples.
    """

    def __init__(self, window_s: float = 0.05, dt_s: float = 0.001, stride: int = 10) -> None:
        window_s = check_number("window_s", window_s, positive=True)
        dt_s = check_number("dt_s", dt_s, positive=True)
        if isinstance(stride, (bool, np.bool_)) or not isinstance(stride, (int, np.integer)):
            raise ConfigError("stride", stride, "must be an int >= 1")
        self._stride = max(1, int(stride))
        samples = max(2, round(window_s / (dt_s * self._stride)) + 1)
        if samples > 100_000:
            raise ConfigError("window_s", window_s, f"{samples} samples: at most 100000")
        self._sample_dt_s = dt_s * self._stride
        self._history: deque[np.ndarray] = deque(maxlen=samples)
        self._cycle = 0
        self.angular_velocity_in_world = np.zeros(3)

    def reset(self) -> None:
        """Forget the history (e.g. at a new task)."""
        self._history.clear()
        self._cycle = 0
        self.angular_velocity_in_world = np.zeros(3)

    def update(self, rotation_act: np.ndarray) -> None:
        """Add a measured grasp rotation (3x3, world); refresh the estimate every ``stride``.

        Raises:
            ConfigError: a kept ``rotation_act`` that is not a rotation matrix (the others
                are not looked at).
        """
        keep = self._cycle % self._stride == 0
        self._cycle += 1
        if not keep:
            return
        rotation_act = check_rotation("rotation_act", rotation_act).copy()
        self._history.append(rotation_act)
        if len(self._history) > 1:
            elapsed_s = (len(self._history) - 1) * self._sample_dt_s
            relative = rotation_act @ self._history[0].T
            self.angular_velocity_in_world = pin.log3(relative) / elapsed_s

    def predict(self, rotation_act: np.ndarray, lead_s: float) -> np.ndarray:
        """Rotation the grasp will have ``lead_s`` seconds after ``rotation_act`` was measured.

        Raises:
            ConfigError: ``rotation_act`` not a rotation matrix, ``lead_s`` not finite.
        """
        rotation_act = check_rotation("rotation_act", rotation_act)
        if not (type(lead_s) is float and math.isfinite(lead_s)):
            real = isinstance(lead_s, (int, float, np.integer, np.floating))
            if isinstance(lead_s, (bool, np.bool_)) or not real or not math.isfinite(lead_s):
                raise ConfigError("lead_s", lead_s, "must be a finite number [s]")
            lead_s = float(lead_s)
        return pin.exp3(self.angular_velocity_in_world * lead_s) @ rotation_act
