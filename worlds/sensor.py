"""The measurement of the point of action Pt: noise and the injected sensor faults."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from predforce.scenario import Faults


class PointSensor:
    """Reads Pt with Gaussian noise and, when asked, outliers, NaNs and a frozen stream.

    Noise comes from ``noise_rng`` (the run's main generator, drawn first so a run without
    faults is the same as before faults existed); faults draw from ``fault_rng``.

    Args:
        noise_m: standard deviation of the noise per axis [m].
        faults: the scenario's faults.
        noise_rng: generator of the noise.
        fault_rng: generator of the faults.
    """

    def __init__(
        self,
        noise_m: float,
        faults: Faults,
        noise_rng: np.random.Generator,
        fault_rng: np.random.Generator,
    ) -> None:
        self.noise_m = noise_m
        self.faults = faults
        self._noise_rng = noise_rng
        self._fault_rng = fault_rng
        self._random_faults = faults.outlier_rate > 0.0 or faults.nan_rate > 0.0
        self._last: tuple[float, np.ndarray] | None = None

    def read(self, t_s: float, p_act: np.ndarray) -> tuple[float, np.ndarray]:
        """The sample taken at ``t_s``: (its time stamp [s], the measured point [m])."""
        faults = self.faults
        if self._last is not None and faults.frozen(t_s):
            stamp_s, point = self._last
            return (stamp_s if faults.freeze_kind == "stamp" else t_s), point
        point = p_act + self._noise_rng.normal(0.0, self.noise_m, 3) if self.noise_m > 0 else p_act
        if self._random_faults:
            draw = self._fault_rng.random()
            if draw < faults.nan_rate:
                point = np.full(3, math.nan)
            elif draw < faults.nan_rate + faults.outlier_rate:
                direction = self._fault_rng.normal(size=3)
                point = point + faults.outlier_size_m * direction / np.linalg.norm(direction)
        self._last = (t_s, point)
        return t_s, point
