"""Measurement conditioning: an alpha-beta filter on the measured point of action.

The rule puts the measured Pt straight into the command (Pd = Pt + |Fd| T / fp), so
position noise of sigma becomes force noise of about ``fp * sigma`` (1 N per 0.5 mm at
2000 N/m). A constant-velocity alpha-beta filter removes most of it without lag on a
steadily moving point. Its gains come from the tracking index (Kalata, 1984)::

    lambda = sigma_a dt^2 / sigma_v,   r = (4 + lambda - sqrt(8 lambda + lambda^2)) / 4,
    alpha = 1 - r^2,                   beta = 2 (2 - alpha) - 4 sqrt(1 - alpha),

with ``sigma_v`` the measurement noise [m] and ``sigma_a`` the expected acceleration of
the point [m/s^2] (centripetal ``v^2 / R`` plus start and stop transients).
"""

from __future__ import annotations

import math

import numpy as np

from predforce.errors import ConfigError, check_number, check_vector

_F64 = np.dtype(np.float64)


def alpha_beta_gains(
    noise_m: float, acceleration_m_per_s2: float, dt_s: float
) -> tuple[float, float]:
    """Steady-state (alpha, beta) of the alpha-beta filter for the given noise and dynamics."""
    tracking_index = acceleration_m_per_s2 * dt_s**2 / noise_m
    r = (4.0 + tracking_index - math.sqrt(8.0 * tracking_index + tracking_index**2)) / 4.0
    alpha = 1.0 - r * r
    beta = 2.0 * (2.0 - alpha) - 4.0 * math.sqrt(1.0 - alpha)
    return alpha, beta


class PointFilter:
    """Filters the measured point; a pass-through when the noise level is zero.

    Args:
        dt_s: time between measurements [s], > 0.
        noise_m: standard deviation of the measurement noise per axis [m], >= 0.
        acceleration_m_per_s2: expected acceleration of the point [m/s^2], > 0.

    Raises:
        ConfigError: an argument that is not a finite number in its range.
    """

    def __init__(self, dt_s: float, noise_m: float, acceleration_m_per_s2: float = 0.1) -> None:
        noise_m = check_number("measurement_noise_m", noise_m)
        acceleration_m_per_s2 = check_number(
            "acceleration_m_per_s2", acceleration_m_per_s2, positive=True
        )
        dt_s = check_number("dt_s", dt_s, positive=True)
        self.dt_s = dt_s
        self.enabled = noise_m > 0.0
        self.alpha, self.beta = (
            alpha_beta_gains(noise_m, acceleration_m_per_s2, dt_s) if self.enabled else (1.0, 0.0)
        )
        self._position: np.ndarray | None = None
        self._velocity = np.zeros(3)

    def update(self, p_meas: np.ndarray) -> np.ndarray:
        """Feed one measurement; return the filtered position [m].

        Disabled (no noise), the measurement itself is returned (not a copy) once checked.

        Raises:
            ConfigError: ``p_meas`` not a finite 3-vector (see
                :func:`~predforce.errors.check_vector`); the filter state is
                left as it was.
        """
        if not (type(p_meas) is np.ndarray and p_meas.dtype is _F64 and p_meas.shape == (3,)):
            p_meas = check_vector("p_meas", p_meas)
        x, y, z = p_meas.tolist()
        if not math.isfinite(x + y + z) and not (
            math.isfinite(x) and math.isfinite(y) and math.isfinite(z)
        ):
            raise ConfigError("p_meas", p_meas, "must be finite")
        if not self.enabled:
            return p_meas
        if self._position is None:
            self._position = p_meas.copy()
            return self._position.copy()
        predicted = self._position + self._velocity * self.dt_s
        residual = p_meas - predicted
        self._position = predicted + self.alpha * residual
        self._velocity = self._velocity + (self.beta / self.dt_s) * residual
        return self._position.copy()
