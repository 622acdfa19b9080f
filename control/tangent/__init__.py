"""Tangent estimators: the unit tangent of an unknown path from the history of ``Pt``.

``make_estimator(name, **params)`` builds one by name (``ESTIMATOR_NAMES``).
"""

from __future__ import annotations

import inspect
from typing import Any

from predforce.control.tangent.base import TangentEstimator
from predforce.control.tangent.circle_fit import CircleFitTangentEstimator
from predforce.control.tangent.displacement import DisplacementTangentEstimator
from predforce.control.tangent.estimate import TangentEstimate
from predforce.control.tangent.window_fit import WindowFitTangentEstimator
from predforce.errors import ConfigError

ESTIMATOR_NAMES: tuple[str, ...] = ("displacement", "window", "circle")

_CLASSES: dict[str, type[TangentEstimator]] = {
    "displacement": DisplacementTangentEstimator,
    "window": WindowFitTangentEstimator,
    "circle": CircleFitTangentEstimator,
}


def make_estimator(name: str, **params: Any) -> TangentEstimator:
    """Build the tangent estimator called ``name`` with keyword ``params``.

    Raises:
        ConfigError: ``estimator`` for an unknown name (the message lists the valid ones),
            ``estimator.<param>`` for a parameter the estimator does not take, or the
            parameter's own name for a bad value.
    """
    cls = _CLASSES.get(name) if isinstance(name, str) else None
    if cls is None:
        raise ConfigError("estimator", name, f"valid: {', '.join(ESTIMATOR_NAMES)}")
    accepted = set(inspect.signature(cls.__init__).parameters) - {"self"}
    for key in params:
        if key not in accepted:
            raise ConfigError(
                f"estimator.{key}",
                params[key],
                f"valid for {name!r}: {', '.join(sorted(accepted))}",
            )
    return cls(**params)


__all__ = [
    "ESTIMATOR_NAMES",
    "CircleFitTangentEstimator",
    "DisplacementTangentEstimator",
    "TangentEstimate",
    "TangentEstimator",
    "WindowFitTangentEstimator",
    "make_estimator",
]
