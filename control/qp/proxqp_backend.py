"""ProxQP (proxsuite, from the Pinocchio team) as a native back-end: dense API, set up once
per row count and updated every cycle."""

from __future__ import annotations

from typing import Any

import numpy as np

from predforce.control.qp.backend import QPSolver
from predforce.control.qp.problem import QPProblem


class ProxqpSolver(QPSolver):
    """ProxQP's dense solver, one instance per row count, updated every cycle.

    The box goes in as ProxQP's box constraints, the rows as ``-inf <= G v <= h``. Stopping
    needs the duality gap too: with ProxQP's default (residuals only) a 7-variable QP can
    stop 0.5 rad/s from the optimum (measured, see :mod:`.qpsolvers_backend`). The
    preconditioner is computed once, at set-up (updating it every cycle made the solve 2.5x
    slower and changed no solution beyond 1e-8).

    Args:
        n: number of variables.
        eps_abs: absolute tolerance on the residuals and the duality gap.
        max_iter: iteration cap per solve.
    """

    name = "proxqp"

    def __init__(self, n: int, eps_abs: float = 1e-9, max_iter: int = 10000) -> None:
        super().__init__(n)
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._eps_abs = float(eps_abs)
        self._max_iter = int(max_iter)
        self._instances: dict[int, tuple[Any, np.ndarray]] = {}

    def _instance(self, problem: QPProblem) -> tuple[Any, np.ndarray]:
        m = problem.m
        qp = self._proxqp.dense.QP(self.n, 0, m, True)
        settings = qp.settings
        settings.eps_abs = self._eps_abs
        settings.eps_rel = 0.0
        settings.check_duality_gap = True
        settings.eps_duality_gap_abs = self._eps_abs
        settings.eps_duality_gap_rel = 0.0
        settings.max_iter = self._max_iter
        # ProxQP's default 1e-4 called 1 in 500 feasible QPs with rows scaled 1e-3..1e2
        # primal infeasible (15 in 500 through qpsolvers); 1e-9: none, and a truly empty
        # set is still found.
        settings.eps_primal_inf = 1e-9
        settings.verbose = False
        # No warm start: from the previous result, ProxQP called a quarter of a series of
        # random feasible QPs primal infeasible, and on the controller's own sequence it was
        # slower (median 19.8 us against 12.7 us with this guess, measured).
        settings.initial_guess = self._proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        no_lower = np.full(m, -np.inf)
        qp.init(
            problem.H,
            problem.c,
            None,
            None,
            problem.G,
            no_lower if m else None,
            problem.h,
            problem.lower,
            problem.upper,
        )
        self._instances[m] = (qp, no_lower)
        return qp, no_lower

    def _solve(self, problem: QPProblem) -> tuple[np.ndarray | None, str, bool]:
        found = self._instances.get(problem.m)
        if found is None:
            qp, _ = self._instance(problem)
        else:
            qp, no_lower = found
            if problem.m:
                qp.update(
                    H=problem.H,
                    g=problem.c,
                    C=problem.G,
                    l=no_lower,
                    u=problem.h,
                    l_box=problem.lower,
                    u_box=problem.upper,
                    update_preconditioner=False,
                )
            else:
                qp.update(
                    H=problem.H,
                    g=problem.c,
                    l_box=problem.lower,
                    u_box=problem.upper,
                    update_preconditioner=False,
                )
        qp.solve()
        results = qp.results
        solved = results.info.status == self._proxqp.QPSolverOutput.PROXQP_SOLVED
        status = "solved" if solved else str(results.info.status)
        return np.array(results.x, dtype=np.float64), status, bool(solved)
