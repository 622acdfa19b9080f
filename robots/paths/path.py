"""Abstract constraint path: the curve the point of action is forced to follow.

A path is parametrised by arc length ``s`` [m] from its start, ``0 <= s <= L``.
Arguments outside ``[0, L]`` are clamped (the structure's end stops). Besides the
point and the unit tangent, a path describes how the grasp frame turns with the
motion (``rotation``) and the rigid motion of the body that carries the grasp
(``rigid_transform``), so that truss members can be drawn where they are.

Conventions shared by every concrete path:

* ``point(s)`` is the position of the point of action in world [m].
* ``tangent(s)`` is the unit vector ``dP/ds``, pointing in the direction of travel.
  At a corner (polyline vertex, compound join) it is the tangent of the piece that
  starts there (right-continuous), and at ``s = L`` that of the last piece.
* ``rotation(s)`` is ``R(s)`` with ``grasp_world(s) = R(s) @ grasp_world(0)``.
* ``angular_rate_per_m(s)`` is ``w_s`` with ``dR/ds = [w_s]x R`` [rad/m].
* ``rigid_transform(s)`` is ``(R, t)`` with ``x_world(s) = R @ x_world(0) + t`` for every
  point of the moving body; in particular ``point(s) = R @ point(0) + t``.

Scalar ``point`` / ``tangent`` are called every control cycle and are written with
plain float arithmetic (about 1-3 us each); ``points`` / ``tangents`` are vectorised.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from predforce.errors import ConfigError, check_vector

FloatArray = NDArray[np.float64]

#: Rotations and directions shorter than this are treated as zero [m or 1].
EPS_LENGTH_M = 1e-9
#: Largest accepted absolute coordinate of a point or direction, and largest scalar
#: length [m]: far beyond any robot's reach, and small enough that squares and sums of
#: coordinates cannot overflow to inf (which would turn into NaN tangents).
MAX_COORDINATE_M = 1e6


class ConstraintPath(ABC):
    """A curve parametrised by arc length, with the grasp motion along it."""

    @property
    @abstractmethod
    def length_m(self) -> float:
        """Total arc length ``L`` [m], strictly positive."""

    @property
    def latches_s(self) -> tuple[float, ...]:
        """Arc lengths [m] of the latches (joins between stages); empty by default."""
        return ()

    @abstractmethod
    def point(self, s_m: float) -> FloatArray:
        """Point of action ``P(s)`` in world [m], shape (3,)."""

    @abstractmethod
    def tangent(self, s_m: float) -> FloatArray:
        """Unit tangent ``T(s) = dP/ds`` in world, direction of travel, shape (3,)."""

    def rotation(self, s_m: float) -> FloatArray:
        """Grasp rotation ``R(s)`` relative to ``s = 0``, in world, shape (3, 3).

        The default is the identity (constant grasp orientation).
        """
        clamp_s(s_m, self.length_m)
        return np.eye(3)

    def angular_rate_per_m(self, s_m: float) -> FloatArray:
        """Angular velocity of the grasp per metre of travel ``w_s`` [rad/m], shape (3,).

        Defined by ``dR/ds = [w_s]x R``; zero by default.
        """
        clamp_s(s_m, self.length_m)
        return np.zeros(3)

    def point_tangent_rotation(self, s_m: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(point(s), tangent(s), rotation(s))`` in one call: the plant's state every
        cycle, where a path may share the work of the three (the same values)."""
        return self.point(s_m), self.tangent(s_m), self.rotation(s_m)

    def rigid_transform(self, s_m: float) -> tuple[FloatArray, FloatArray]:
        """Motion ``(R, t)`` of the body carrying the grasp: ``x(s) = R x(0) + t``.

        The default is ``R = rotation(s)``, ``t = P(s) - R P(0)``, which is exact for
        paths along which the body translates (``R = I``) and for any body whose
        motion is fixed by the grasp.
        """
        R = self.rotation(s_m)
        t = self.point(s_m) - R @ self.point(0.0)
        return R, t

    def points(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`point`: ``s`` of shape (N,) gives (N, 3)."""
        s_arr = clamp_s_array(s, self.length_m)
        out = np.empty((s_arr.shape[0], 3))
        for i, si in enumerate(s_arr):
            out[i] = self.point(float(si))
        return out

    def tangents(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`tangent`: ``s`` of shape (N,) gives (N, 3)."""
        s_arr = clamp_s_array(s, self.length_m)
        out = np.empty((s_arr.shape[0], 3))
        for i, si in enumerate(s_arr):
            out[i] = self.tangent(float(si))
        return out

    def __repr__(self) -> str:
        return f"{type(self).__name__}(length_m={self.length_m:.6g})"


# --------------------------------------------------------------------------- helpers


def clamp_s(s_m: Any, length_m: float) -> float:
    """Return ``min(max(s, 0), L)`` as a float; NaN or non-numbers raise ConfigError."""
    try:
        s = float(s_m)
    except (TypeError, ValueError):
        raise ConfigError("s_m", s_m, "arc length must be a real number") from None
    if s != s:  # NaN
        raise ConfigError("s_m", s_m, "arc length must not be NaN")
    if s <= 0.0:
        return 0.0
    if s >= length_m:
        return length_m
    return s


def clamp_s_array(s: ArrayLike, length_m: float) -> FloatArray:
    """Vectorised :func:`clamp_s` for a 1-D array (scalars are promoted to shape (1,))."""
    try:
        arr = np.asarray(s, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError("s", s, "arc lengths must be real numbers") from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise ConfigError("s", arr.shape, "arc lengths must be a 1-D array")
    if np.isnan(arr).any():
        raise ConfigError("s", s, "arc lengths must not be NaN")
    return np.clip(arr, 0.0, length_m)


def as_points(value: Any, field: str) -> FloatArray:
    """Validate an (N, 3) array of finite points, N >= 2; ConfigError names ``field[i]``.

    Each coordinate must be a finite number (no strings, bools or null) with
    ``|x| <= MAX_COORDINATE_M``; a flat list of numbers (``[1, 2, 3]``) or a mapping is
    rejected as a whole (``field``), a bad row by its index (``field[i]``).
    """
    if isinstance(value, (str, bytes, Mapping)):
        raise ConfigError(field, value, "expected a list of [x, y, z] points")
    try:
        rows = list(value)
    except TypeError:
        raise ConfigError(field, value, "expected a list of [x, y, z] points") from None
    if len(rows) < 2:
        raise ConfigError(field, value, f"need at least 2 points, got {len(rows)}")
    if all(isinstance(row, (int, float, np.number)) for row in rows):
        raise ConfigError(
            field, value, "expected a list of [x, y, z] points, got a flat list of numbers"
        )
    try:  # fast path; on any problem fall through to the row loop that names it
        fast = np.array(rows)
    except (TypeError, ValueError):
        fast = None
    has_bool = any(type(x) is bool for row in rows if isinstance(row, (list, tuple)) for x in row)
    if (
        fast is not None
        and not has_bool
        and fast.dtype.kind in "fiu"
        and fast.shape == (len(rows), 3)
        and np.isfinite(fast).all()
        and float(np.abs(fast).max()) <= MAX_COORDINATE_M
    ):
        return fast.astype(np.float64)
    out = np.empty((len(rows), 3))
    for i, row in enumerate(rows):
        out[i] = check_vector(f"{field}[{i}]", row, limit=MAX_COORDINATE_M)
    return out


def distinct_indices(points: FloatArray, tol_m: float = EPS_LENGTH_M) -> np.ndarray:
    """Indices of the points kept when every point within ``tol_m`` of the previously
    kept one is dropped (order kept; the first point is always kept)."""
    step = np.linalg.norm(np.diff(points, axis=0), axis=1)
    keep = np.flatnonzero(np.concatenate([[True], step > tol_m]))
    kept = points[keep]
    if kept.shape[0] < 2 or (np.linalg.norm(np.diff(kept, axis=0), axis=1) > tol_m).all():
        return keep
    idx = [0]  # rare: tiny steps that add up; redo against the last kept point
    for i in range(1, points.shape[0]):
        if float(np.linalg.norm(points[i] - points[idx[-1]])) > tol_m:
            idx.append(i)
    return np.array(idx)


def drop_consecutive_duplicates(points: FloatArray, tol_m: float = EPS_LENGTH_M) -> FloatArray:
    """Drop every point within ``tol_m`` of the previously kept one (order kept)."""
    return points[distinct_indices(points, tol_m)]


def sharpest_turn(
    starts_m: FloatArray, ends_m: FloatArray, tangents: FloatArray, span_m: float
) -> tuple[int, int, float]:
    """The largest turn between two pieces of a path that are less than ``span_m`` apart.

    The path is given as pieces ``k`` with unit tangent ``tangents[k]`` on the arc-length
    interval ``[starts_m[k], ends_m[k]]`` (a polyline's segments; or tangent samples, with
    ``starts = ends``), in order. Over every pair ``i < j`` whose gap
    ``starts_m[j] - ends_m[i] <= span_m``, the angle between ``tangents[i]`` and
    ``tangents[j]`` is compared; adjacent pieces (a polyline vertex) are always compared.

    Returns:
        ``(i, j, angle_rad)`` of the largest such turn; ``(0, 0, 0.0)`` for a single piece.
    """
    n = tangents.shape[0]
    best_i, best_j, best_cos = 0, 0, 1.0
    candidates = np.arange(n - 1)
    for k in range(1, n):
        # The gap grows with k for a fixed i: a pair out of span stays out.
        candidates = candidates[candidates + k < n]
        if candidates.size:
            gap = starts_m[candidates + k] - ends_m[candidates]
            candidates = candidates[gap <= span_m] if k > 1 else candidates
        if not candidates.size:
            break
        cos = np.einsum("ij,ij->i", tangents[candidates + k], tangents[candidates])
        m = int(np.argmin(cos))
        if float(cos[m]) < best_cos:
            best_i, best_j, best_cos = int(candidates[m]), int(candidates[m]) + k, float(cos[m])
    return best_i, best_j, math.acos(min(1.0, max(-1.0, best_cos)))


def count_pairs_within(starts_m: FloatArray, ends_m: FloatArray, span_m: float) -> int:
    """Number of piece pairs :func:`sharpest_turn` compares (its cost)."""
    reach = np.searchsorted(starts_m, ends_m + span_m, side="right")
    return int(np.maximum(reach - np.arange(1, starts_m.shape[0] + 1), 0).sum())


def rodrigues(axis_unit: FloatArray, angle_rad: float) -> FloatArray:
    """Rotation matrix ``R = I + sin(a) K + (1 - cos(a)) K^2`` about a unit axis."""
    return rodrigues_cos_sin(axis_unit, math.cos(angle_rad), math.sin(angle_rad))


def rodrigues_cos_sin(axis_unit: FloatArray, c: float, s: float) -> FloatArray:
    """:func:`rodrigues` from the angle's cosine ``c`` and sine ``s`` (a caller that has
    them already skips the two calls)."""
    x, y, z = float(axis_unit[0]), float(axis_unit[1]), float(axis_unit[2])
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


def perpendicular_unit(v_unit: FloatArray) -> FloatArray:
    """Some unit vector perpendicular to the unit vector ``v``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(v_unit[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(v_unit, helper)
    return u / np.linalg.norm(u)
