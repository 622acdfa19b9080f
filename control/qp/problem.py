"""The box-constrained quadratic program solved every control cycle."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class QPProblem(NamedTuple):
    """Box QP in the joint velocity ``v`` (nv,):

    .. math::  \\min_v \\tfrac12 v^\\top H v + c^\\top v
               \\quad \\text{s.t.} \\quad \\text{lower} \\le v \\le \\text{upper}

    Attributes:
        H: symmetric positive-definite cost matrix (n, n).
        c: linear cost (n,).
        lower: lower bounds on v (n,) [rad/s].
        upper: upper bounds on v (n,) [rad/s].
    """

    H: np.ndarray
    c: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.c.shape[0])

    def is_feasible(self) -> bool:
        """Whether the box is non-empty: ``lower <= upper`` everywhere (NaN -> False)."""
        return bool((self.lower <= self.upper).all())

    def is_finite(self) -> bool:
        """Whether H and c are finite (bounds may be +-inf; NaN bounds fail ``is_feasible``).

        One reduction per array: a sum is finite iff every entry is (entries near the float
        limit, whose sum overflows, are rejected too).
        """
        return math.isfinite(float(self.H.sum()) + float(self.c.sum()))

    def cost(self, v: np.ndarray) -> float:
        """Objective value ``1/2 v'Hv + c'v``."""
        return float(0.5 * v @ self.H @ v + self.c @ v)
