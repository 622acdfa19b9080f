"""The patent's tangent: direction from an anchor point to the current point."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from predforce.control.tangent.base import (
    DEFAULT_SAMPLE_SPACING_M,
    NOISE_TRAVEL_FACTOR,
    Fit,
    TangentEstimator,
)
from predforce.errors import check_number


class DisplacementTangentEstimator(TangentEstimator):
    """Tangent from the displacement since an anchor point (the patent's estimator).

    With ``x_a`` the anchor (the first sample, then each sample that produced a tangent) and
    ``x_k`` the newest sample, once ``|x_k - x_a| >= d_min``:

        T = (x_k - x_a) / |x_k - x_a|,    then x_a <- x_k,

    with ``d_min = max(min_distance_m, 4 noise_m)``. The chord is the tangent at its
    midpoint, so on a circle of radius R the estimate lags by about ``d / (2 R)`` up to
    ``(d_min + h) / R`` (h the sampling spacing) just before the next update.

    Args:
        initial_tangent: see :class:`TangentEstimator`.
        min_distance_m: displacement ``d_min`` needed for a new tangent [m].
        sample_spacing_m, noise_m, max_turn_rad, flip_confirm_samples: see
            :class:`TangentEstimator`.
    """

    def __init__(
        self,
        initial_tangent: ArrayLike | None = None,
        min_distance_m: float = 0.005,
        *,
        sample_spacing_m: float = DEFAULT_SAMPLE_SPACING_M,
        noise_m: float = 0.0,
        max_turn_rad: float = math.pi / 2.0,
        flip_confirm_samples: int = 3,
    ) -> None:
        self.min_distance_m = check_number("min_distance_m", min_distance_m, positive=True)
        super().__init__(
            initial_tangent,
            sample_spacing_m=sample_spacing_m,
            noise_m=noise_m,
            max_turn_rad=max_turn_rad,
            flip_confirm_samples=flip_confirm_samples,
            history_m=0.0,
        )
        distance = max(self.min_distance_m, NOISE_TRAVEL_FACTOR * self.noise_m)
        self._min_distance2 = distance * distance

    def _on_reset(self) -> None:
        self._anchor: np.ndarray | None = None

    def _fit(self, points: np.ndarray, arc_m: np.ndarray, weights: np.ndarray) -> Fit | None:
        newest = points[-1]
        if self._anchor is None:
            self._anchor = newest.copy()
            return None
        chord = newest - self._anchor
        length2 = float(chord @ chord)
        if length2 < self._min_distance2:
            return None
        self._anchor = newest.copy()
        return Fit(chord / math.sqrt(length2))
