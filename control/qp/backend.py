"""The back-end contract: every QP solver takes a :class:`QPProblem`, returns a
:class:`QPResult` and never raises on a bad problem.

An empty box (``lower > upper`` somewhere), rows that no ``v`` in the box satisfies,
non-finite data or a solver failure give ``success=False`` and ``v = 0``. After a
successful solve ``v`` is clipped into ``[lower, upper]`` (removes the solver's
tolerance-level violations).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from predforce.control.qp.problem import QPProblem
from predforce.errors import ConfigError


class QPResult(NamedTuple):
    """Outcome of one QP solve.

    Attributes:
        v: joint velocity (n,) [rad/s]; zeros when ``success`` is False.
        status: solver status text (``"solved"``, ``"infeasible"``, ``"invalid"``, ...).
        success: whether ``v`` is the optimum of ``problem``.
        problem: the problem that was solved (for inspection and logging).
    """

    v: np.ndarray
    status: str
    success: bool
    problem: QPProblem


class QPSolver(ABC):
    """A QP back-end for QPs of fixed size ``n``, with or without rows."""

    name: str = ""

    def __init__(self, n: int) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n <= 0:
            raise ConfigError("nv", n, "must be a positive integer")
        self.n = int(n)
        # numba (and the scipy it loads) come with the first solver, not with the import
        from predforce.control.qp import kernels

        self._kernels = kernels

    def solve(self, problem: QPProblem) -> QPResult:
        """Solve ``problem``; never raises for a bad problem (see module docstring)."""
        if (
            problem.c.shape != (self.n,)
            or problem.H.shape != (self.n, self.n)
            or not problem.has_valid_rows()
        ):
            return self._failure(problem, "invalid: wrong size")
        if not problem.is_finite():
            return self._failure(problem, "invalid: non-finite data")
        return self.solve_finite(problem)

    def solve_finite(self, problem: QPProblem) -> QPResult:
        """``solve`` for a problem of the right size whose data are known to be finite.

        Skips the size and finiteness checks (the controller has done them); the box is
        still checked and a failed solve still gives ``success=False`` and ``v = 0``.
        """
        lower = problem.lower
        upper = problem.upper
        compiled = _is_float_vector(lower, self.n) and _is_float_vector(upper, self.n)
        ordered = self._kernels.box_is_ordered(lower, upper) if compiled else (lower <= upper).all()
        if not ordered:  # (NaN fails both ways)
            return self._failure(problem, "infeasible")
        try:
            v, status, success = self._solve(problem)
        except Exception as exc:  # back-end errors become a failed result, by contract
            return self._failure(problem, f"error: {type(exc).__name__}: {exc}")
        if not success or v is None:
            return self._failure(problem, status)
        if compiled and _is_float_vector(v, self.n):
            finite = self._kernels.clip_into_box(v, lower, upper)
        else:
            finite = math.isfinite(v.sum())
            if finite:
                v = np.minimum(np.maximum(v, lower), upper)
        if not finite:
            return self._failure(problem, status)
        return QPResult(v, status, True, problem)

    def _failure(self, problem: QPProblem, status: str) -> QPResult:
        return QPResult(np.zeros(self.n), status, False, problem)

    @abstractmethod
    def _solve(self, problem: QPProblem) -> tuple[np.ndarray | None, str, bool]:
        """Back-end call on a valid, feasible problem -> (v, status, success)."""


def _is_float_vector(value: np.ndarray, n: int) -> bool:
    """Whether ``value`` is a float64 (n,) array (what the compiled checks take)."""
    return isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == (n,)
