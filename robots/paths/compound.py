"""Staged path: several paths joined end to start, with a latch at each join.

Stage ``k`` (length ``L_k``, local arc length ``s_k``) is translated by
``o_k = E_{k-1} - P_k(0)`` so that it starts where stage ``k-1`` ends
(``E_{k-1}``, in world). With ``S_k = L_0 + ... + L_{k-1}`` and, for
``S_k <= s < S_{k+1}``, ``s_k = s - S_k``:

    P(s)   = P_k(s_k) + o_k,         T(s) = T_k(s_k)
    R(s)   = R_k(s_k) Rend_{k-1},    Rend_{k-1} = R_{k-1}(L_{k-1}) ... R_0(L_0)
    w_s(s) = w_k(s_k)                (world angular rate does not depend on the prefix)
    x(s)   = Rk (Rprev x(0) + tprev - o_k) + t_k + o_k

where ``(Rk, t_k)`` is stage ``k``'s own rigid transform and ``(Rprev, tprev)`` the
composed transform at the end of stage ``k-1``. Each stage's geometry is used as
given in world, only translated (the stage's axes are not re-oriented). At a join
the later stage is used (right-continuous); ``latches_s`` are the joins ``S_1 .. S_{n-1}``
followed by the stages' own latches, sorted.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from predforce.errors import ConfigError
from predforce.robots.paths.path import (
    ConstraintPath,
    FloatArray,
    clamp_s,
    clamp_s_array,
)


class CompoundPath(ConstraintPath):
    """Stages joined end to start; the joins are latches.

    Args:
        stages: one or more :class:`ConstraintPath` (kept by reference; paths are
            immutable).

    Raises:
        ConfigError: empty sequence or an item that is not a ConstraintPath.
    """

    def __init__(self, stages: Sequence[ConstraintPath]) -> None:
        if isinstance(stages, ConstraintPath) or not isinstance(stages, Sequence):
            raise ConfigError("stages", stages, "expected a list of paths")
        if len(stages) == 0:
            raise ConfigError("stages", stages, "need at least one stage")
        for i, st in enumerate(stages):
            if not isinstance(st, ConstraintPath):
                raise ConfigError(f"stages[{i}]", st, "expected a ConstraintPath")
        self._stages: tuple[ConstraintPath, ...] = tuple(stages)
        starts = [0.0]
        offsets = []
        rot_before = []  # Rend_{k-1}: rotation accumulated before stage k
        tf_before = []  # (Rprev, tprev): composed rigid transform before stage k
        end = self._stages[0].point(0.0)
        R_acc = np.eye(3)
        Rt_acc = (np.eye(3), np.zeros(3))
        latches: list[float] = []
        for k, st in enumerate(self._stages):
            o = end - st.point(0.0)
            offsets.append(o)
            rot_before.append(R_acc)
            tf_before.append(Rt_acc)
            Lk = st.length_m
            latches.extend(starts[k] + x for x in st.latches_s)
            Rk, tk = st.rigid_transform(Lk)
            Rprev, tprev = Rt_acc
            Rt_acc = (Rk @ Rprev, Rk @ (tprev - o) + tk + o)
            R_acc = st.rotation(Lk) @ R_acc
            end = st.point(Lk) + o
            starts.append(starts[k] + Lk)
        self._starts = starts  # S_0 .. S_n
        self._starts_arr = np.array(starts)
        self._offsets = offsets
        self._offsets_t = [tuple(float(x) for x in o) for o in offsets]
        self._rot_before = rot_before
        self._tf_before = tf_before
        self._length = float(starts[-1])
        self._n = len(self._stages)
        latches.extend(starts[1:-1])
        self._latches = tuple(sorted(float(x) for x in latches))

    @property
    def length_m(self) -> float:
        """Sum of the stage lengths [m]."""
        return self._length

    @property
    def latches_s(self) -> tuple[float, ...]:
        """Arc lengths of the joins (and of the stages' own latches) [m]."""
        return self._latches

    @property
    def stages(self) -> tuple[ConstraintPath, ...]:
        """The stages, untranslated, in order."""
        return self._stages

    def join_turns_rad(self) -> tuple[float, ...]:
        """Angle [rad] between the tangents either side of each join ``S_1 .. S_{n-1}``.

        A join is a latch, so a kink there is allowed (the hybrid mode hands it to the
        operator); in automatic mode the force along the new stage right after the join is
        about ``|Fd| cos(turn)``, which must exceed the latch release force and friction.
        """
        turns = []
        for before, after in zip(self._stages[:-1], self._stages[1:], strict=True):
            cos = float(before.tangent(before.length_m) @ after.tangent(0.0))
            turns.append(math.acos(min(1.0, max(-1.0, cos))))
        return tuple(turns)

    @property
    def stage_starts_s(self) -> tuple[float, ...]:
        """Arc length ``S_k`` at which each stage starts [m]."""
        return tuple(self._starts[:-1])

    def stage_index(self, s_m: float) -> int:
        """Index of the stage containing ``s`` (the later one at a join)."""
        s = clamp_s(s_m, self._length)
        k = bisect.bisect_right(self._starts, s) - 1
        return min(max(k, 0), self._n - 1)

    def _local(self, s_m: float) -> tuple[int, float]:
        s = clamp_s(s_m, self._length)
        k = bisect.bisect_right(self._starts, s) - 1
        if k >= self._n:
            k = self._n - 1
        return k, s - self._starts[k]

    def point(self, s_m: float) -> FloatArray:
        """``P(s) = P_k(s_k) + o_k`` [m]."""
        k, sk = self._local(s_m)
        p = self._stages[k].point(sk)
        o = self._offsets_t[k]
        p[0] += o[0]
        p[1] += o[1]
        p[2] += o[2]
        return p

    def tangent(self, s_m: float) -> FloatArray:
        """``T(s) = T_k(s_k)``."""
        k, sk = self._local(s_m)
        return self._stages[k].tangent(sk)

    def rotation(self, s_m: float) -> FloatArray:
        """``R(s) = R_k(s_k) Rend_{k-1}``."""
        k, sk = self._local(s_m)
        return self._stages[k].rotation(sk) @ self._rot_before[k]

    def point_tangent_rotation(self, s_m: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`point`, :meth:`tangent`, :meth:`rotation` from one stage look-up."""
        k, sk = self._local(s_m)
        p, tangent, rotation = self._stages[k].point_tangent_rotation(sk)
        o = self._offsets_t[k]
        p[0] += o[0]
        p[1] += o[1]
        p[2] += o[2]
        return p, tangent, rotation @ self._rot_before[k]

    def angular_rate_per_m(self, s_m: float) -> FloatArray:
        """``w_s(s) = w_k(s_k)`` [rad/m]."""
        k, sk = self._local(s_m)
        return self._stages[k].angular_rate_per_m(sk)

    def rigid_transform(self, s_m: float) -> tuple[FloatArray, FloatArray]:
        """Composed motion ``R = Rk Rprev``, ``t = Rk (tprev - o_k) + t_k + o_k``."""
        k, sk = self._local(s_m)
        Rk, tk = self._stages[k].rigid_transform(sk)
        Rprev, tprev = self._tf_before[k]
        o = self._offsets[k]
        return Rk @ Rprev, Rk @ (tprev - o) + tk + o

    def _split(self, s: ArrayLike) -> tuple[FloatArray, np.ndarray]:
        s_arr = clamp_s_array(s, self._length)
        k = np.clip(np.searchsorted(self._starts_arr, s_arr, side="right") - 1, 0, self._n - 1)
        return s_arr, k

    def points(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`point` (one vectorised call per stage)."""
        s_arr, k = self._split(s)
        out = np.empty((s_arr.shape[0], 3))
        for i, st in enumerate(self._stages):
            mask = k == i
            if mask.any():
                out[mask] = st.points(s_arr[mask] - self._starts[i]) + self._offsets[i]
        return out

    def tangents(self, s: ArrayLike) -> FloatArray:
        """Vectorised :meth:`tangent` (one vectorised call per stage)."""
        s_arr, k = self._split(s)
        out = np.empty((s_arr.shape[0], 3))
        for i, st in enumerate(self._stages):
            mask = k == i
            if mask.any():
                out[mask] = st.tangents(s_arr[mask] - self._starts[i])
        return out

    def __repr__(self) -> str:
        inner = ", ".join(repr(st) for st in self._stages)
        return f"CompoundPath([{inner}])"
