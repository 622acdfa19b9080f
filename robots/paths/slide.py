"""Straight path: a telescopic mast sliding out along a fixed direction.

With start ``P0``, unit direction ``d`` and length ``L``:

    P(s) = P0 + s d,   T(s) = d,   R(s) = I,   w_s = 0,   x(s) = x(0) + s d
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from predforce.errors import ConfigError, check_finite, check_unit_vector, check_vector
from predforce.robots.paths.path import (
    EPS_LENGTH_M,
    MAX_COORDINATE_M,
    ConstraintPath,
    FloatArray,
    clamp_s,
    clamp_s_array,
)


class SlidePath(ConstraintPath):
    """Straight segment with constant grasp orientation.

    Args:
        start: the point of action at ``s = 0``, world [m], shape (3,).
        direction: direction of travel (normalised here), shape (3,).
        length_m: travel [m], > 0.

    Raises:
        ConfigError: non-finite input, zero direction or non-positive length.
    """

    def __init__(self, start: ArrayLike, direction: ArrayLike, length_m: float) -> None:
        p0 = check_vector("start", start, limit=MAX_COORDINATE_M)
        d = check_unit_vector(
            "direction", direction, min_norm=EPS_LENGTH_M, limit=MAX_COORDINATE_M
        )
        length = check_finite("length_m", length_m)
        if length <= EPS_LENGTH_M:
            raise ConfigError("length_m", length_m, "length must be > 0")
        self._start = p0
        self._d = d
        self._length = length
        self._p_t = tuple(float(x) for x in p0)
        self._d_t = tuple(float(x) for x in d)

    @property
    def length_m(self) -> float:
        """Travel ``L`` [m]."""
        return self._length

    @property
    def start(self) -> FloatArray:
        """Start point [m] (copy)."""
        return self._start.copy()

    @property
    def direction(self) -> FloatArray:
        """Unit direction of travel (copy)."""
        return self._d.copy()

    def point(self, s_m: float) -> FloatArray:
        """``P(s) = P0 + s d`` [m]."""
        s = clamp_s(s_m, self._length)
        p, d = self._p_t, self._d_t
        return np.array([p[0] + s * d[0], p[1] + s * d[1], p[2] + s * d[2]])

    def tangent(self, s_m: float) -> FloatArray:
        """``T(s) = d``."""
        clamp_s(s_m, self._length)
        return np.array(self._d_t)

    def rigid_transform(self, s_m: float) -> tuple[FloatArray, FloatArray]:
        """``R = I``, ``t = s d``."""
        return np.eye(3), clamp_s(s_m, self._length) * self._d

    def points(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`point`."""
        s_arr = clamp_s_array(s, self._length)
        return self._start + s_arr[:, None] * self._d

    def tangents(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`tangent`."""
        s_arr = clamp_s_array(s, self._length)
        return np.tile(self._d, (s_arr.shape[0], 1))
