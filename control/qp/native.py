"""The native fast paths: OSQP, DAQP and quadprog through their own APIs.

- ``OsqpSolver`` (``"osqp"``): OSQP >= 1.0. The problem is set up once per row count
  (P = the full upper triangle of H as a fixed sparse pattern, A = ``[I; G]`` with a dense G
  block) and every cycle only ``(Px, q, l, u, A_x)`` are updated and solved with warm
  start. Tolerances of 1e-10 make ``v`` agree with the exact active-set solvers to about
  2e-7 even on random jumps of the target. Polishing is off by default: OSQP 1.1.3 prints
  "Polishing not needed" to stdout on every solve where no bound is active (most control
  cycles), regardless of ``verbose``.
- ``DaqpSolver`` (``"daqp"``): DAQP, exact dual active-set (bounds as simple bounds, rows
  as general constraints).
- ``QuadprogSolver`` (``"quadprog"``): Goldfarb-Idnani dual active set, bounds and rows
  stacked as ``[I; -I; -G] v >= [lower; -upper; -h]``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from predforce.control.qp.backend import QPSolver
from predforce.control.qp.problem import QPProblem

_OSQP_INFINITY = 1e30
"""OSQP reads a bound beyond +-1e30 as no bound (OSQP_INFTY)."""


class _OsqpSetup(NamedTuple):
    """One OSQP instance for a fixed row count ``m`` and its reused data buffers."""

    prob: Any
    fast: Any
    a_x: np.ndarray | None  # (n, m + 1), None when m = 0: column j of A = [I; G] is [1, G[:, j]]
    lower: np.ndarray  # (n + m,): [lower; -1e30], clipped to +-1e30
    upper: np.ndarray  # (n + m,): [upper; h], clipped to +-1e30


class OsqpSolver(QPSolver):
    """OSQP, set up once per row count and updated every cycle (warm start).

    The constraint matrix is ``A = [I; G]`` with G stored as a dense block, so its sparsity
    pattern does not change with the values of G (padded rows included): every cycle only
    ``(Px, q, l, u)`` and ``A_x`` are updated.

    Args:
        n: number of variables.
        eps_abs: absolute tolerance.
        eps_rel: relative tolerance.
        max_iter: iteration cap per solve.
        polishing: refine the ADMM solution on the detected active set (prints, see above).
    """

    name = "osqp"

    def __init__(
        self,
        n: int,
        eps_abs: float = 1e-10,
        eps_rel: float = 1e-10,
        max_iter: int = 4000,
        polishing: bool = False,
    ) -> None:
        super().__init__(n)
        # Imported here, not at module level: scipy.sparse alone is ~160 ms of import time,
        # and only the OSQP back-end needs it (importing predforce.control stays light).
        import osqp
        import scipy.sparse as sp

        self._osqp_module = osqp
        self._sparse = sp
        self._solved_value = osqp.SolverStatus.OSQP_SOLVED
        rows, cols = np.triu_indices(self.n)
        # CSC order of the full upper triangle: column by column, rows 0..j.
        order = np.lexsort((rows, cols))
        self._triu_rows = rows[order]
        self._triu_cols = cols[order]
        self._triu_flat = self._triu_rows * self.n + self._triu_cols
        indptr = np.concatenate(([0], np.cumsum(np.arange(1, self.n + 1))))
        pattern = sp.csc_matrix(
            (np.ones(self._triu_rows.size), self._triu_rows, indptr), shape=(self.n, self.n)
        )
        self._settings: dict[str, Any] = {
            "eps_abs": eps_abs,
            "eps_rel": eps_rel,
            "max_iter": max_iter,
            "warm_starting": True,
            "polishing": polishing,
            "verbose": False,
        }
        self._pattern = pattern
        self._setups: dict[int, _OsqpSetup] = {}

    def _constraint_matrix(self, m: int, a_x: np.ndarray) -> Any:
        """``A = [I; G]`` (n + m, n) in CSC with the dense G block, values from ``a_x``."""
        n = self.n
        indices = np.empty((n, m + 1), dtype=np.int64)
        indices[:, 0] = np.arange(n)
        indices[:, 1:] = np.arange(n, n + m)
        indptr = np.arange(0, n * (m + 1) + 1, m + 1)
        return self._sparse.csc_matrix((a_x.ravel(), indices.ravel(), indptr), shape=(n + m, n))

    def _setup(self, Px: np.ndarray, problem: QPProblem) -> _OsqpSetup:
        P = self._pattern.copy()
        P.data = Px.copy()
        m = problem.m
        lower = np.full(self.n + m, -_OSQP_INFINITY)  # the rows have no lower side
        upper = np.empty(self.n + m)
        a_x = np.ones((self.n, m + 1)) if m else None
        self._fill(problem, a_x, lower, upper)
        A = (
            self._constraint_matrix(m, a_x)
            if a_x is not None
            else self._sparse.identity(self.n, format="csc")
        )
        prob = self._osqp_module.OSQP()
        prob.setup(P=P, q=problem.c, A=A, l=lower, u=upper, **self._settings)
        # The public ``update`` and ``solve`` add ~10 us of Python bookkeeping per cycle
        # (derivative cache, a namespace of every info field); use the compiled solver
        # object directly when this OSQP build exposes it.
        fast = getattr(prob, "_solver", None)
        needed = ("update_data_vec", "update_data_mat", "solve", "info", "solution")
        fast = fast if fast is not None and all(hasattr(fast, a) for a in needed) else None
        setup = _OsqpSetup(prob, fast, a_x, lower, upper)
        self._setups[m] = setup
        return setup

    def _fill(
        self, problem: QPProblem, a_x: np.ndarray | None, lower: np.ndarray, upper: np.ndarray
    ) -> None:
        """Write the problem's data into an instance's buffers.

        Bounds are clipped to +-1e30 (OSQP's infinity): OSQP's compiled update does not
        clip them itself, and an inf there breaks every later solve of the instance.
        """
        n = self.n
        np.maximum(problem.lower, -_OSQP_INFINITY, out=lower[:n])
        np.minimum(problem.upper, _OSQP_INFINITY, out=upper[:n])
        if a_x is not None and problem.G is not None and problem.h is not None:
            a_x[:, 1:] = problem.G.T
            upper[n:] = problem.h

    def _solve(self, problem: QPProblem) -> tuple[np.ndarray | None, str, bool]:
        Px = problem.H.take(self._triu_flat)
        setup = self._setups.get(problem.m)
        if setup is None:
            setup = self._setup(Px, problem)
        else:
            self._fill(problem, setup.a_x, setup.lower, setup.upper)
            a_x = None if setup.a_x is None else setup.a_x.ravel()
            if setup.fast is not None:
                setup.fast.update_data_vec(q=problem.c, l=setup.lower, u=setup.upper)
                setup.fast.update_data_mat(P_x=Px, P_i=None, A_x=a_x, A_i=None)
            else:
                setup.prob.update(Px=Px, q=problem.c, l=setup.lower, u=setup.upper, Ax=a_x)
        if setup.fast is not None:
            setup.fast.solve()
            info = setup.fast.info
            solved = info.status_val == self._solved_value
            status = "solved" if solved else str(info.status)
            v = setup.fast.solution.x
            if not (isinstance(v, np.ndarray) and v.dtype == np.float64):
                v = np.array(v, dtype=np.float64)
        else:
            result = setup.prob.solve(raise_error=False)
            status = str(result.info.status)
            solved = result.info.status_val == self._osqp_module.SolverStatus.OSQP_SOLVED
            v = np.array(result.x, dtype=np.float64)
        return v, status, bool(solved)


class DaqpSolver(QPSolver):
    """DAQP dual active-set solver (exact); bounds as simple bounds, rows as general
    constraints ``-1e30 <= G v <= h``."""

    name = "daqp"

    def __init__(self, n: int) -> None:
        super().__init__(n)
        import daqp

        self._daqp = daqp
        self._no_rows = np.zeros((0, self.n))
        self._no_right_sides = np.zeros(0)
        self._buffers: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def _buffers_for(self, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(upper, lower, sense) of length n + m, the rows' lower side at -1e30 (= -inf)."""
        buffers = self._buffers.get(m)
        if buffers is None:
            lower = np.full(self.n + m, -1e30)
            buffers = (np.empty(self.n + m), lower, np.zeros(self.n + m, dtype=np.int32))
            self._buffers[m] = buffers
        return buffers

    def _solve(self, problem: QPProblem) -> tuple[np.ndarray | None, str, bool]:
        upper, lower, sense = self._buffers_for(problem.m)
        if problem.G is not None and problem.h is not None:
            A = np.ascontiguousarray(problem.G, dtype=np.float64)
            h = np.asarray(problem.h, dtype=np.float64)
        else:
            A, h = self._no_rows, self._no_right_sides
        self._kernels.daqp_bounds(
            np.asarray(problem.lower, np.float64),
            np.asarray(problem.upper, np.float64),
            h,
            lower,
            upper,
            sense,
        )
        x, _fval, exitflag, _info = self._daqp.solve(problem.H, problem.c, A, upper, lower, sense)
        success = exitflag >= 1
        status = "solved" if success else f"daqp exitflag {exitflag}"
        return np.array(x, dtype=np.float64), status, bool(success)


class QuadprogSolver(QPSolver):
    """quadprog (Goldfarb-Idnani); bounds and rows as ``[I; -I; -G] v >= [lower; -upper; -h]``."""

    name = "quadprog"

    def __init__(self, n: int) -> None:
        super().__init__(n)
        import quadprog

        self._quadprog = quadprog
        eye = np.eye(self.n)
        self._C = np.hstack((eye, -eye))

    def _solve(self, problem: QPProblem) -> tuple[np.ndarray | None, str, bool]:
        finite_lower = np.isfinite(problem.lower)
        finite_upper = np.isfinite(problem.upper)
        mask = np.concatenate((finite_lower, finite_upper))
        b = np.concatenate((problem.lower, -problem.upper))[mask]
        C = self._C if mask.all() else self._C[:, mask]
        if problem.G is not None and problem.h is not None:
            C = np.hstack((C, -problem.G.T))
            b = np.concatenate((b, -problem.h))
        try:
            if b.size == 0:
                x = self._quadprog.solve_qp(problem.H, -problem.c)[0]
            else:
                x = self._quadprog.solve_qp(problem.H, -problem.c, C, b, 0)[0]
        except ValueError as exc:  # quadprog signals infeasible / not PD this way
            return None, f"quadprog: {exc}", False
        return np.array(x, dtype=np.float64), "solved", True
