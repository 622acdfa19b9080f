"""Circular path: a panel turning about a fixed hinge axis.

A hinge is a screw of zero pitch (see :mod:`predforce.robots.paths.screw`): with
``c`` the foot of the start point on the axis, ``u`` its unit radial direction,
``v = k x u``, radius ``r`` and ``sigma = sign(sweep)``:

    theta(s) = sigma s / r
    P(s)     = c + r (cos(theta) u + sin(theta) v)
    T(s)     = sigma (-sin(theta) u + cos(theta) v)
    R(s)     = Rot(k, theta),    w_s = sigma k / r     [rad/m]
    L        = r |sweep|
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from predforce.errors import ConfigError, check_finite, check_unit_vector, check_vector
from predforce.robots.paths.path import EPS_LENGTH_M, MAX_COORDINATE_M
from predforce.robots.paths.screw import ScrewPath

#: Smallest accepted hinge radius [m].
MIN_HINGE_RADIUS_M = 1e-6


class HingePath(ScrewPath):
    """Arc of circle about a hinge axis; the grasp turns with the panel.

    Args:
        axis_point: any point of the hinge axis, world [m], shape (3,).
        axis_direction: direction of the axis (normalised here), shape (3,).
        start_point: the point of action at ``s = 0``, world [m], shape (3,).
        sweep_rad: turning angle [rad], ``0 < |sweep| <= 2 pi``; positive is
            right-handed about ``axis_direction``.

    Raises:
        ConfigError: non-finite input, zero axis, zero or over-a-turn sweep, or a
            start point closer than 1e-6 m to the axis.
    """

    def __init__(
        self,
        axis_point: ArrayLike,
        axis_direction: ArrayLike,
        start_point: ArrayLike,
        sweep_rad: float,
    ) -> None:
        sweep = check_finite("sweep_rad", sweep_rad)
        if abs(sweep) > 2.0 * math.pi + 1e-12:
            raise ConfigError("sweep_rad", sweep_rad, "hinge sweep must satisfy |sweep| <= 2 pi")
        a = check_vector("axis_point", axis_point, limit=MAX_COORDINATE_M)
        k = check_unit_vector(
            "axis_direction", axis_direction, min_norm=EPS_LENGTH_M, limit=MAX_COORDINATE_M
        )
        p0 = check_vector("start_point", start_point, limit=MAX_COORDINATE_M)
        radial = (p0 - a) - float(np.dot(p0 - a, k)) * k
        if float(np.linalg.norm(radial)) <= MIN_HINGE_RADIUS_M:
            raise ConfigError(
                "start_point",
                start_point,
                f"start point must be farther than {MIN_HINGE_RADIUS_M} m from the hinge axis",
            )
        super().__init__(a, k, p0, 0.0, sweep)

    def __repr__(self) -> str:
        return (
            f"HingePath(radius_m={self.radius_m:.6g}, sweep_rad={self.sweep_rad:.6g}, "
            f"length_m={self.length_m:.6g})"
        )
