"""Piecewise-linear path through a list of points (docs/method.md 5.1).

With distinct vertices ``V_0 .. V_n``, segment lengths ``l_i = |V_{i+1} - V_i|``,
cumulative lengths ``S_0 = 0, S_{i+1} = S_i + l_i`` and unit directions
``d_i = (V_{i+1} - V_i) / l_i``, for ``S_i <= s < S_{i+1}``:

    P(s) = V_i + (s - S_i) d_i,   T(s) = d_i,   R(s) = I

At a vertex the tangent is that of the segment starting there (right-continuous),
and at ``s = L`` that of the last segment. Consecutive points closer than 1e-9 m
to the previously kept one are dropped silently (duplicates carry no direction;
``vertex_indices`` tells which input points were kept); a polyline whose points are
all the same has zero length and is rejected. The grasp orientation is constant.

The geometry accepts any corner. Whether the controller can follow a corner is a
separate question, checked where scenario paths are built
(:func:`~predforce.robots.paths.factory.path_from_spec`, ``max_kink_deg``) with
:meth:`PolylinePath.sharpest_turn`.
"""

from __future__ import annotations

import bisect

import numpy as np
from numpy.typing import ArrayLike

from predforce.errors import ConfigError
from predforce.robots.paths.path import (
    ConstraintPath,
    FloatArray,
    as_points,
    clamp_s,
    clamp_s_array,
    count_pairs_within,
    distinct_indices,
    sharpest_turn,
)


class PolylinePath(ConstraintPath):
    """Polyline through ``points`` (N, 3), travelled from the first to the last.

    Args:
        points: vertices in world [m], shape (N, 3), N >= 2.

    Raises:
        ConfigError: fewer than 2 points, non-finite coordinates (naming
            ``points[i]``), or fewer than 2 distinct points (zero length).
    """

    def __init__(self, points: ArrayLike) -> None:
        raw = as_points(points, "points")
        self._kept = distinct_indices(raw)
        verts = raw[self._kept]
        if verts.shape[0] < 2:
            raise ConfigError("points", points, "need at least 2 distinct points (zero length)")
        seg = np.diff(verts, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        self._vertices = verts
        self._dirs = seg / seg_len[:, None]
        self._cum = np.concatenate([[0.0], np.cumsum(seg_len)])
        self._length = float(self._cum[-1])
        self._n_seg = seg.shape[0]
        # Plain Python copies for the scalar hot path (bisect + float math).
        self._cum_list = [float(x) for x in self._cum]
        self._v_list = [tuple(float(x) for x in row) for row in verts]
        self._d_list = [tuple(float(x) for x in row) for row in self._dirs]

    @property
    def length_m(self) -> float:
        """Total length ``L = sum l_i`` [m]."""
        return self._length

    @property
    def vertices(self) -> FloatArray:
        """The kept (distinct) vertices [m], shape (n+1, 3) (copy)."""
        return self._vertices.copy()

    @property
    def vertices_s(self) -> FloatArray:
        """Arc length ``S_i`` of each kept vertex [m] (copy)."""
        return self._cum.copy()

    @property
    def vertex_indices(self) -> np.ndarray:
        """Index in the input ``points`` of each kept vertex (copy)."""
        return self._kept.copy()

    def sharpest_turn(self, span_m: float) -> tuple[int, int, float]:
        """The largest change of direction within ``span_m`` of arc length.

        Compares the directions ``d_i`` and ``d_j`` of every two segments ``i < j`` with
        at most ``span_m`` of path between them (``S_j - S_{i+1} <= span_m``; a single
        vertex when ``j = i + 1``), so a corner drawn with several close vertices counts
        as one corner, while dense points along a smooth curve turn little within any span.

        Returns:
            ``(a, b, angle_rad)``: input indices (as in ``points``) of the vertices where
            the largest turn starts and ends (``a == b`` for a single vertex), and the angle.
        """
        i, j, angle = sharpest_turn(self._cum[:-1], self._cum[1:], self._dirs, span_m)
        return int(self._kept[i + 1]), int(self._kept[j]), angle

    def turn_pair_count(self, span_m: float) -> int:
        """How many segment pairs :meth:`sharpest_turn` compares for ``span_m``."""
        return count_pairs_within(self._cum[:-1], self._cum[1:], span_m)

    def segment_index(self, s_m: float) -> int:
        """Index ``i`` of the segment containing ``s`` (right-continuous, last at L)."""
        s = clamp_s(s_m, self._length)
        i = bisect.bisect_right(self._cum_list, s) - 1
        return min(max(i, 0), self._n_seg - 1)

    def point(self, s_m: float) -> FloatArray:
        """``P(s) = V_i + (s - S_i) d_i`` [m]."""
        s = clamp_s(s_m, self._length)
        i = bisect.bisect_right(self._cum_list, s) - 1
        if i >= self._n_seg:
            i = self._n_seg - 1
        ds = s - self._cum_list[i]
        v = self._v_list[i]
        d = self._d_list[i]
        return np.array([v[0] + ds * d[0], v[1] + ds * d[1], v[2] + ds * d[2]])

    def tangent(self, s_m: float) -> FloatArray:
        """``T(s) = d_i``."""
        s = clamp_s(s_m, self._length)
        i = bisect.bisect_right(self._cum_list, s) - 1
        if i >= self._n_seg:
            i = self._n_seg - 1
        return np.array(self._d_list[i])

    def _indices(self, s_arr: FloatArray) -> np.ndarray:
        idx = np.searchsorted(self._cum, s_arr, side="right") - 1
        return np.clip(idx, 0, self._n_seg - 1)

    def points(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`point`."""
        s_arr = clamp_s_array(s, self._length)
        idx = self._indices(s_arr)
        return self._vertices[idx] + (s_arr - self._cum[idx])[:, None] * self._dirs[idx]

    def tangents(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`tangent`."""
        s_arr = clamp_s_array(s, self._length)
        return self._dirs[self._indices(s_arr)]

    def __repr__(self) -> str:
        return f"PolylinePath(n_vertices={self._vertices.shape[0]}, length_m={self._length:.6g})"
