"""The value a tangent estimator returns every control cycle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TangentEstimate:
    """Estimated unit tangent ``T`` of the constraint path at the point of action ``Pt``.

    Attributes:
        tangent: unit tangent (3,) in world, sign = direction of travel. While ``valid`` is
            False it is the last valid tangent, or the initial tangent, or the zero vector if
            the estimator was given no initial tangent and has not produced one yet. The array
            is read-only (it is shared by every cycle that returns the same estimate).
        valid: True when ``tangent`` comes from the newest history sample; False before enough
            motion, or when the newest fit was rejected (too noisy, flip).
        residual_m: RMS distance [m] of the history samples used from the fitted line or
            circle (0 for the displacement estimator).
        curvature_per_m: curvature ``kappa = 1 / R`` [1/m] of the fitted circle, 0 for a line.
    """

    tangent: np.ndarray
    valid: bool
    residual_m: float = 0.0
    curvature_per_m: float = 0.0
