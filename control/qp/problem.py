"""The quadratic program solved every control cycle: a box and optional inequality rows."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class QPProblem(NamedTuple):
    """QP in the joint velocity ``v`` (n,):

    .. math::  \\min_v \\tfrac12 v^\\top H v + c^\\top v
               \\quad \\text{s.t.} \\quad \\text{lower} \\le v \\le \\text{upper},
               \\quad G v \\le h \\ \\text{(when G is not None)}

    A caller keeps its row count fixed from cycle to cycle by padding rows it wants inactive
    as ``G`` row = 0, ``h`` = 1.0 (finite, never inf): back-ends may then set up once per row
    count.

    Attributes:
        H: symmetric positive-definite cost matrix (n, n).
        c: linear cost (n,).
        lower: lower bounds on v (n,) [rad/s].
        upper: upper bounds on v (n,) [rad/s].
        G: inequality rows (m, n), or None for a box QP.
        h: right-hand sides of the rows (m,), or None (together with G).
    """

    H: np.ndarray
    c: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    G: np.ndarray | None = None
    h: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.c.shape[0])

    @property
    def m(self) -> int:
        """Number of inequality rows (0 when G is None)."""
        return 0 if self.G is None else int(self.G.shape[0])

    def has_valid_rows(self) -> bool:
        """Whether G and h are both None, or G is (m, n) and h is (m,)."""
        if self.G is None or self.h is None:
            return self.G is None and self.h is None
        m = self.G.shape[0] if self.G.ndim == 2 else -1
        return self.G.shape == (m, self.n) and self.h.shape == (m,)

    def is_feasible(self) -> bool:
        """Whether the box is non-empty: ``lower <= upper`` everywhere (NaN -> False).

        Rows are not checked here (that needs a solve): an empty intersection of box and
        rows is reported by the solver as a failed result.
        """
        return bool((self.lower <= self.upper).all())

    def is_finite(self) -> bool:
        """Whether H, c and (when present) G and h are finite (bounds may be +-inf; NaN
        bounds fail ``is_feasible``).

        One reduction per array: a sum is finite iff every entry is (entries near the float
        limit, whose sum overflows, are rejected too).
        """
        total = float(self.H.sum()) + float(self.c.sum())
        if self.G is not None:
            total += float(self.G.sum())
        if self.h is not None:
            total += float(self.h.sum())
        return math.isfinite(total)

    def cost(self, v: np.ndarray) -> float:
        """Objective value ``1/2 v'Hv + c'v``."""
        return float(0.5 * v @ self.H @ v + self.c @ v)

    def row_violation(self, v: np.ndarray) -> float:
        """Largest ``G v - h`` (0.0 without rows); positive where a row is violated."""
        if self.G is None or self.h is None or self.m == 0:
            return 0.0
        return max(0.0, float((self.G @ v - self.h).max()))
