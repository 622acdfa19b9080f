"""Smooth path: a C2 cubic spline through points, re-parametrised by arc length.

Construction:

1. Consecutive points closer than 1e-9 m to the previously kept one are dropped
   silently (``vertex_indices`` tells which input points were kept); all the same:
   zero length, rejected.
2. Chord-length parameter: knots ``u_0 = 0``, ``u_{i+1} = u_i + |V_{i+1} - V_i|``.
3. Natural cubic spline ``C(u)`` through the vertices (second derivative zero at
   both ends), per segment ``C(u) = a_i + b_i h + c_i h^2 + d_i h^3``, ``h = u - u_i``,
   from the tridiagonal system
   ``h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1}
   = 6 ((V_{i+1} - V_i) / h_i - (V_i - V_{i-1}) / h_{i-1})``.
4. Arc length ``S(u) = int |C'(u)| du`` tabulated densely (``K`` sub-intervals per
   segment, 5-point Gauss-Legendre on each); ``u(s)`` is the cubic Hermite
   interpolant of the table using ``du/ds = 1 / |C'(u)|`` at the nodes.

Then ``P(s) = C(u(s))``, ``T(s) = C'(u) / |C'(u)|`` (exactly unit), ``R(s) = I``
(constant grasp orientation). With two distinct points the spline is the segment.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
from numpy.typing import ArrayLike

from predforce.errors import ConfigError
from predforce.robots.paths.path import (
    ConstraintPath,
    FloatArray,
    as_points,
    clamp_s,
    clamp_s_array,
    distinct_indices,
    sharpest_turn,
)

#: Upper bound on the size of the arc-length table.
MAX_TABLE_SIZE = 100_000
#: Most sub-intervals per spline segment in the arc-length table (fewer for many points).
TABLE_PER_SEGMENT = 512
#: Fewest sub-intervals per segment (for more than MAX_TABLE_SIZE / 16 segments).
MIN_TABLE_PER_SEGMENT = 16
#: Spacing of the tangent samples of :meth:`SplinePath.sharpest_turn` [m].
TURN_SAMPLE_SPACING_M = 5e-4
#: Most tangent samples of :meth:`SplinePath.sharpest_turn`.
MAX_TURN_SAMPLES = 100_000

_GL_X = np.array([-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831,
                  0.9061798459386640])  # fmt: skip
_GL_W = np.array([0.2369268850561891, 0.4786286704993665, 0.5688888888888889,
                  0.4786286704993665, 0.2369268850561891])  # fmt: skip


def natural_cubic_coefficients(knots: FloatArray, values: FloatArray) -> FloatArray:
    """Coefficients (n, 4, 3) of the natural cubic spline through ``values`` (n+1, 3).

    Row ``i`` holds ``a_i, b_i, c_i, d_i`` of ``a + b h + c h^2 + d h^3`` on
    ``[knots[i], knots[i+1]]``.
    """
    h = np.diff(knots)
    n = h.shape[0]
    M = np.zeros((n + 1, 3))
    if n >= 2:
        slope = np.diff(values, axis=0) / h[:, None]
        rhs = 6.0 * (slope[1:] - slope[:-1])
        diag = 2.0 * (h[:-1] + h[1:])
        sub = h[1:-1]  # couples M_i and M_{i+1} for interior rows
        # Thomas algorithm on the (n-1) interior unknowns.
        m = n - 1
        cp = np.zeros(m)
        dp = np.zeros((m, 3))
        cp[0] = sub[0] / diag[0] if m > 1 else 0.0
        dp[0] = rhs[0] / diag[0]
        for i in range(1, m):
            denom = diag[i] - sub[i - 1] * cp[i - 1]
            cp[i] = sub[i] / denom if i < m - 1 else 0.0
            dp[i] = (rhs[i] - sub[i - 1] * dp[i - 1]) / denom
        x = np.zeros((m, 3))
        x[-1] = dp[-1]
        for i in range(m - 2, -1, -1):
            x[i] = dp[i] - cp[i] * x[i + 1]
        M[1:-1] = x
    coef = np.empty((n, 4, 3))
    dv = np.diff(values, axis=0)
    coef[:, 0] = values[:-1]
    coef[:, 1] = dv / h[:, None] - h[:, None] * (2.0 * M[:-1] + M[1:]) / 6.0
    coef[:, 2] = M[:-1] / 2.0
    coef[:, 3] = (M[1:] - M[:-1]) / (6.0 * h[:, None])
    return coef


class SplinePath(ConstraintPath):
    """C2 natural cubic spline through ``points``, travelled first to last.

    Args:
        points: interpolated points in world [m], shape (N, 3), N >= 2.

    Raises:
        ConfigError: fewer than 2 points, non-finite coordinates (naming
            ``points[i]``), fewer than 2 distinct points, or a spline whose speed
            ``|C'(u)|`` vanishes (a cusp: the tangent is undefined).
    """

    def __init__(self, points: ArrayLike) -> None:
        raw = as_points(points, "points")
        self._kept = distinct_indices(raw)
        verts = raw[self._kept]
        if verts.shape[0] < 2:
            raise ConfigError("points", points, "need at least 2 distinct points (zero length)")
        chords = np.linalg.norm(np.diff(verts, axis=0), axis=1)
        knots = np.concatenate([[0.0], np.cumsum(chords)])
        coef = natural_cubic_coefficients(knots, verts)
        n = coef.shape[0]
        K = max(MIN_TABLE_PER_SEGMENT, min(TABLE_PER_SEGMENT, MAX_TABLE_SIZE // n))

        # Table nodes: K sub-intervals per segment, local offsets h in [0, h_i].
        frac = np.arange(K) / K
        h_nodes = chords[:, None] * frac[None, :]  # (n, K)
        seg_of_node = np.repeat(np.arange(n), K)
        h_flat = h_nodes.ravel()
        # Arc length of each sub-interval by Gauss-Legendre.
        width = (chords / K)[seg_of_node]
        gl_h = h_flat[:, None] + 0.5 * width[:, None] * (1.0 + _GL_X[None, :])
        speed_gl = np.linalg.norm(self._deriv(coef, seg_of_node[:, None], gl_h), axis=-1)
        sub_len = 0.5 * width * (speed_gl @ _GL_W)
        s_nodes = np.concatenate([[0.0], np.cumsum(sub_len)])
        u_nodes = np.concatenate([knots[seg_of_node] + h_flat, [knots[-1]]])
        seg_nodes = np.concatenate([seg_of_node, [n - 1]])
        h_all = u_nodes - knots[seg_nodes]
        speed_nodes = np.linalg.norm(self._deriv(coef, seg_nodes, h_all), axis=-1)
        if float(speed_gl.min()) < 1e-9 * max(1.0, float(knots[-1])) or float(
            speed_nodes.min()
        ) < 1e-9 * max(1.0, float(knots[-1])):
            raise ConfigError("points", points, "spline has a cusp (zero speed): tangent undefined")

        self._vertices = verts
        self._knots = knots
        self._coef = coef
        self._n_seg = n
        self._K = K
        self._length = float(s_nodes[-1])
        self._s_tab = s_nodes
        self._u_tab = u_nodes
        self._dudS_tab = 1.0 / speed_nodes
        # Python copies for the scalar path.
        self._s_list = [float(x) for x in s_nodes]
        self._u_list = [float(x) for x in u_nodes]
        self._dudS_list = [float(x) for x in self._dudS_tab]
        self._knot_list = [float(x) for x in knots]
        self._coef_list = [tuple(float(x) for x in c.ravel()) for c in coef]
        self._n_tab = s_nodes.shape[0] - 1

    @staticmethod
    def _deriv(coef: FloatArray, seg: np.ndarray, h: FloatArray) -> FloatArray:
        """``C'(u) = b + 2 c h + 3 d h^2`` for segment indices ``seg`` (broadcast with h)."""
        c = coef[seg]  # (..., 4, 3)
        hh = h[..., None]
        return c[..., 1, :] + hh * (2.0 * c[..., 2, :] + 3.0 * hh * c[..., 3, :])

    @property
    def length_m(self) -> float:
        """Arc length ``L`` [m] (from the Gauss-Legendre table)."""
        return self._length

    @property
    def vertices(self) -> FloatArray:
        """The kept (distinct) interpolated points [m] (copy)."""
        return self._vertices.copy()

    @property
    def vertex_indices(self) -> np.ndarray:
        """Index in the input ``points`` of each kept point (copy)."""
        return self._kept.copy()

    @property
    def vertices_s(self) -> FloatArray:
        """Arc length of each kept point [m] (copy)."""
        return np.append(self._s_tab[: -1 : self._K], self._length)

    def sharpest_turn(
        self, span_m: float, step_m: float = TURN_SAMPLE_SPACING_M
    ) -> tuple[int, int, float]:
        """The largest change of direction within ``span_m`` of arc length.

        The tangent is sampled every ``step_m`` (at most :data:`MAX_TURN_SAMPLES` samples)
        and every two samples at most ``span_m`` apart are compared (see
        :func:`~predforce.robots.paths.path.sharpest_turn`).

        Returns:
            ``(a, b, angle_rad)``: input indices (as in ``points``) of the interpolated
            points nearest to where the largest turn starts and ends, and its angle.
        """
        count = int(min(MAX_TURN_SAMPLES, math.ceil(self._length / step_m) + 1))
        s = np.linspace(0.0, self._length, max(count, 2))
        i, j, angle = sharpest_turn(s, s, self.tangents(s), span_m)
        vertex_s = self.vertices_s
        a = int(np.argmin(np.abs(vertex_s - s[i])))
        b = int(np.argmin(np.abs(vertex_s - s[j])))
        return int(self._kept[a]), int(self._kept[b]), angle

    # ------------------------------------------------------------------ scalar
    def _locate(self, s_m: float) -> tuple[int, float]:
        """Segment index and local offset ``h = u(s) - u_i`` for arc length ``s``."""
        s = clamp_s(s_m, self._length)
        j = bisect.bisect_right(self._s_list, s) - 1
        if j >= self._n_tab:
            j = self._n_tab - 1
        s0 = self._s_list[j]
        ds = self._s_list[j + 1] - s0
        u0 = self._u_list[j]
        u1 = self._u_list[j + 1]
        x = (s - s0) / ds
        x2 = x * x
        x3 = x2 * x
        u = (
            (2.0 * x3 - 3.0 * x2 + 1.0) * u0
            + (x3 - 2.0 * x2 + x) * ds * self._dudS_list[j]
            + (-2.0 * x3 + 3.0 * x2) * u1
            + (x3 - x2) * ds * self._dudS_list[j + 1]
        )
        seg = j // self._K
        if seg >= self._n_seg:
            seg = self._n_seg - 1
        return seg, u - self._knot_list[seg]

    def point(self, s_m: float) -> FloatArray:
        """``P(s) = C(u(s))`` [m]."""
        seg, h = self._locate(s_m)
        c = self._coef_list[seg]
        return np.array(
            [
                c[0] + h * (c[3] + h * (c[6] + h * c[9])),
                c[1] + h * (c[4] + h * (c[7] + h * c[10])),
                c[2] + h * (c[5] + h * (c[8] + h * c[11])),
            ]
        )

    def tangent(self, s_m: float) -> FloatArray:
        """``T(s) = C'(u) / |C'(u)|``."""
        seg, h = self._locate(s_m)
        c = self._coef_list[seg]
        x = c[3] + h * (2.0 * c[6] + 3.0 * h * c[9])
        y = c[4] + h * (2.0 * c[7] + 3.0 * h * c[10])
        z = c[5] + h * (2.0 * c[8] + 3.0 * h * c[11])
        inv = 1.0 / (x * x + y * y + z * z) ** 0.5
        return np.array([x * inv, y * inv, z * inv])

    # ------------------------------------------------------------------ vectorised
    def _locate_array(self, s: ArrayLike) -> tuple[np.ndarray, FloatArray]:
        s_arr = clamp_s_array(s, self._length)
        j = np.clip(np.searchsorted(self._s_tab, s_arr, side="right") - 1, 0, self._n_tab - 1)
        s0 = self._s_tab[j]
        ds = self._s_tab[j + 1] - s0
        x = (s_arr - s0) / ds
        x2 = x * x
        x3 = x2 * x
        u = (
            (2.0 * x3 - 3.0 * x2 + 1.0) * self._u_tab[j]
            + (x3 - 2.0 * x2 + x) * ds * self._dudS_tab[j]
            + (-2.0 * x3 + 3.0 * x2) * self._u_tab[j + 1]
            + (x3 - x2) * ds * self._dudS_tab[j + 1]
        )
        seg = np.minimum(j // self._K, self._n_seg - 1)
        return seg, u - self._knots[seg]

    def points(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`point`."""
        seg, h = self._locate_array(s)
        c = self._coef[seg]
        hh = h[:, None]
        return c[:, 0] + hh * (c[:, 1] + hh * (c[:, 2] + hh * c[:, 3]))

    def tangents(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`tangent`."""
        seg, h = self._locate_array(s)
        d = self._deriv(self._coef, seg, h)
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    def __repr__(self) -> str:
        return f"SplinePath(n_points={self._vertices.shape[0]}, length_m={self._length:.6g})"
