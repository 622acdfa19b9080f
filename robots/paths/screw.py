"""Helical path: a point turning about a fixed axis while advancing along it.

This is the tip of a coilable mast (the grasp turns with the mast) and, with zero
pitch, a hinged panel (see :class:`~predforce.robots.paths.hinge.HingePath`).

With ``c`` the foot of the start point on the axis, ``k`` the unit axis, ``u`` the unit
radial direction of the start point, ``v = k x u``, radius ``r``, ``b = pitch / (2 pi)``
[m/rad], ``rho = sqrt(r^2 + b^2)`` [m/rad] and ``sigma = sign(sweep)``:

    theta(s) = sigma s / rho
    P(s)     = c + r (cos(theta) u + sin(theta) v) + b theta k
    T(s)     = (sigma / rho) (r (-sin(theta) u + cos(theta) v) + b k)
    R(s)     = Rot(k, theta),    w_s = sigma k / rho
    x(s)     = R(s) (x(0) - c) + c + b theta k       (rigid motion of the mast)
    L        = rho |sweep|

The rotation is right-handed about ``axis_direction`` for a positive sweep; a
negative sweep turns the other way. The pitch is the advance along ``+k`` per turn
of positive angle (a negative pitch gives a left-handed helix).
"""

from __future__ import annotations

import math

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
    perpendicular_unit,
    rodrigues,
    rodrigues_cos_sin,
)

#: Smallest accepted arc length per radian ``rho`` [m/rad].
MIN_RHO_M_PER_RAD = 1e-6


class ScrewPath(ConstraintPath):
    """Helix about a fixed axis; the grasp turns with the body about the axis.

    Args:
        axis_point: any point of the screw axis, world [m], shape (3,).
        axis_direction: direction of the axis (normalised here), shape (3,).
        start_point: the point of action at ``s = 0``, world [m], shape (3,). It may lie
            on the axis (radius 0: pure screw motion along the axis).
        pitch_m_per_rev: advance along ``+axis_direction`` per turn [m/rev].
        sweep_rad: total turning angle [rad], non-zero; its sign sets the sense.

    Raises:
        ConfigError: non-finite input, zero axis, zero sweep, or both radius and
            pitch (near) zero, so that the path has no length.
    """

    def __init__(
        self,
        axis_point: ArrayLike,
        axis_direction: ArrayLike,
        start_point: ArrayLike,
        pitch_m_per_rev: float,
        sweep_rad: float,
    ) -> None:
        a = check_vector("axis_point", axis_point, limit=MAX_COORDINATE_M)
        k = check_unit_vector(
            "axis_direction", axis_direction, min_norm=EPS_LENGTH_M, limit=MAX_COORDINATE_M
        )
        p0 = check_vector("start_point", start_point, limit=MAX_COORDINATE_M)
        pitch = check_finite("pitch_m_per_rev", pitch_m_per_rev)
        sweep = check_finite("sweep_rad", sweep_rad)
        if sweep == 0.0:
            raise ConfigError("sweep_rad", sweep_rad, "sweep must be non-zero")
        center = a + float(np.dot(p0 - a, k)) * k
        radial = p0 - center
        radius = float(np.linalg.norm(radial))
        u = radial / radius if radius > EPS_LENGTH_M else perpendicular_unit(k)
        if radius <= EPS_LENGTH_M:
            radius = 0.0
        v = np.cross(k, u)
        b = pitch / (2.0 * math.pi)
        rho = math.hypot(radius, b)
        if rho < MIN_RHO_M_PER_RAD:
            raise ConfigError(
                "pitch_m_per_rev",
                pitch_m_per_rev,
                "radius and pitch are both ~0: the path has no length",
            )
        self._center = center
        self._k = k
        self._u = u
        self._v = v
        self._start = p0
        self._radius = radius
        self._pitch = pitch
        self._sweep = sweep
        self._b = b
        self._sigma = 1.0 if sweep > 0.0 else -1.0
        self._length = rho * abs(sweep)
        # Plain floats for the scalar hot path.
        self._c_t = tuple(float(x) for x in center)
        self._ru_t = tuple(float(x) for x in radius * u)
        self._rv_t = tuple(float(x) for x in radius * v)
        self._bk_t = tuple(float(x) for x in b * k)
        self._theta_per_m = self._sigma / rho

    # ------------------------------------------------------------------ properties
    @property
    def length_m(self) -> float:
        """Arc length ``L = rho |sweep|`` [m]."""
        return self._length

    @property
    def axis_point(self) -> FloatArray:
        """Foot ``c`` of the start point on the axis, world [m] (copy)."""
        return self._center.copy()

    @property
    def axis_direction(self) -> FloatArray:
        """Unit axis ``k`` (copy)."""
        return self._k.copy()

    @property
    def start_point(self) -> FloatArray:
        """Point of action at ``s = 0`` [m] (copy)."""
        return self._start.copy()

    @property
    def radius_m(self) -> float:
        """Distance ``r`` of the path from the axis [m]."""
        return self._radius

    @property
    def pitch_m_per_rev(self) -> float:
        """Advance along ``+k`` per turn [m/rev]."""
        return self._pitch

    @property
    def sweep_rad(self) -> float:
        """Signed total turning angle [rad]."""
        return self._sweep

    def angle_rad(self, s_m: float) -> float:
        """Signed turning angle ``theta(s) = sigma s / rho`` [rad] (s clamped)."""
        return clamp_s(s_m, self._length) * self._theta_per_m

    # ------------------------------------------------------------------ scalar API
    def point(self, s_m: float) -> FloatArray:
        """``P(s) = c + r (cos(theta) u + sin(theta) v) + b theta k`` [m]."""
        th = clamp_s(s_m, self._length) * self._theta_per_m
        co = math.cos(th)
        si = math.sin(th)
        c, ru, rv, bk = self._c_t, self._ru_t, self._rv_t, self._bk_t
        return np.array(
            [
                c[0] + co * ru[0] + si * rv[0] + th * bk[0],
                c[1] + co * ru[1] + si * rv[1] + th * bk[1],
                c[2] + co * ru[2] + si * rv[2] + th * bk[2],
            ]
        )

    def tangent(self, s_m: float) -> FloatArray:
        """``T(s) = (sigma / rho) (r (-sin(theta) u + cos(theta) v) + b k)``."""
        th = clamp_s(s_m, self._length) * self._theta_per_m
        f = self._theta_per_m
        co = f * math.cos(th)
        si = f * math.sin(th)
        ru, rv, bk = self._ru_t, self._rv_t, self._bk_t
        return np.array(
            [
                co * rv[0] - si * ru[0] + f * bk[0],
                co * rv[1] - si * ru[1] + f * bk[1],
                co * rv[2] - si * ru[2] + f * bk[2],
            ]
        )

    def point_tangent_rotation(self, s_m: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`point`, :meth:`tangent` and :meth:`rotation` from one clamp and one
        cosine and sine of ``theta`` (the same arithmetic, so the same values)."""
        th = clamp_s(s_m, self._length) * self._theta_per_m
        co = math.cos(th)
        si = math.sin(th)
        c, ru, rv, bk = self._c_t, self._ru_t, self._rv_t, self._bk_t
        point = np.array(
            [
                c[0] + co * ru[0] + si * rv[0] + th * bk[0],
                c[1] + co * ru[1] + si * rv[1] + th * bk[1],
                c[2] + co * ru[2] + si * rv[2] + th * bk[2],
            ]
        )
        f = self._theta_per_m
        fco = f * co
        fsi = f * si
        tangent = np.array(
            [
                fco * rv[0] - fsi * ru[0] + f * bk[0],
                fco * rv[1] - fsi * ru[1] + f * bk[1],
                fco * rv[2] - fsi * ru[2] + f * bk[2],
            ]
        )
        return point, tangent, rodrigues_cos_sin(self._k, co, si)

    def rotation(self, s_m: float) -> FloatArray:
        """``R(s) = Rot(k, theta(s))`` (Rodrigues)."""
        return rodrigues(self._k, self.angle_rad(s_m))

    def angular_rate_per_m(self, s_m: float) -> FloatArray:
        """``w_s = sigma k / rho`` [rad/m], constant."""
        clamp_s(s_m, self._length)
        return self._k * self._theta_per_m

    def rigid_transform(self, s_m: float) -> tuple[FloatArray, FloatArray]:
        """``R = Rot(k, theta)``, ``t = c - R c + b theta k``."""
        th = self.angle_rad(s_m)
        R = rodrigues(self._k, th)
        t = self._center - R @ self._center + (self._b * th) * self._k
        return R, t

    # ------------------------------------------------------------------ vectorised
    def points(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`point`, (N,) -> (N, 3)."""
        th = clamp_s_array(s, self._length) * self._theta_per_m
        return (
            self._center
            + np.cos(th)[:, None] * (self._radius * self._u)
            + np.sin(th)[:, None] * (self._radius * self._v)
            + th[:, None] * (self._b * self._k)
        )

    def tangents(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`tangent`, (N,) -> (N, 3)."""
        th = clamp_s_array(s, self._length) * self._theta_per_m
        f = self._theta_per_m
        return f * (
            np.cos(th)[:, None] * (self._radius * self._v)
            - np.sin(th)[:, None] * (self._radius * self._u)
            + self._b * self._k
        )

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(radius_m={self._radius:.6g}, "
            f"pitch_m_per_rev={self._pitch:.6g}, sweep_rad={self._sweep:.6g}, "
            f"length_m={self._length:.6g})"
        )
