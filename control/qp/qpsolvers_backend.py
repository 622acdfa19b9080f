"""The general QP back-end: any solver installed for the ``qpsolvers`` package, by name.

``make_solver("qpsolvers:<name>", nv)`` solves through ``qpsolvers.solve_problem`` with the
solver ``<name>``, imported only when one is made (qpsolvers loads every installed solver,
~0.35 s) (proxqp, clarabel, piqp, osqp, daqp, quadprog, ...). It rebuilds the
problem every call (no set-up-once, no warm start): the native back-ends are the fast
paths, this one is for choosing any solver. Matrices are passed as ``scipy.sparse`` CSC to
solvers that take only sparse input (qpsolvers would convert them with a warning every
call). The solver's own warnings (a failed solve, conversions) are silenced: the outcome
is in the result's ``status``.

Options are the solver's own settings, passed through. For the iterative solvers whose
defaults stop far from the optimum, :data:`ACCURATE_SETTINGS` are the defaults instead
(the caller's options override them). Measured on random 7-variable QPs with up to 8
rows against DAQP: qpsolvers' proxqp defaults (no duality-gap check) returned ``v`` up to
0.59 off, OSQP's up to 1e-2; with these settings every one agrees to 2e-7 or better.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from predforce.control.qp.backend import QPSolver
from predforce.control.qp.problem import QPProblem
from predforce.errors import ConfigError

QPSOLVERS_PREFIX = "qpsolvers:"
"""``solver`` names of this back-end: the prefix, then the qpsolvers name of the solver."""

ACCURATE_SETTINGS: dict[str, dict[str, Any]] = {
    "osqp": {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 20000},
    "proxqp": {
        "eps_abs": 1e-9,
        "eps_rel": 0.0,
        "check_duality_gap": True,
        "eps_duality_gap_abs": 1e-9,
        "eps_duality_gap_rel": 0.0,
    },
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "piqp": {
        "eps_abs": 1e-10,
        "eps_rel": 1e-10,
        "eps_duality_gap_abs": 1e-10,
        "eps_duality_gap_rel": 1e-10,
    },
}
"""Default settings per qpsolvers solver name (others: the solver's own defaults)."""


class QpsolversSolver(QPSolver):
    """The qpsolvers solver ``solver`` (one of ``qpsolvers.available_solvers``).

    Args:
        n: number of variables.
        solver: the qpsolvers name of the solver.
        **options: the solver's settings, passed to every solve (over
            :data:`ACCURATE_SETTINGS`).

    Raises:
        ConfigError: ``solver_options`` when the solver rejects an option (found by one
            trial solve of a small box QP at construction, not mid-run).
    """

    def __init__(self, n: int, solver: str, **options: Any) -> None:
        super().__init__(n)
        import qpsolvers

        self.name = QPSOLVERS_PREFIX + solver
        self._qpsolvers = qpsolvers
        self._solver = solver
        self._options = {**ACCURATE_SETTINGS.get(solver, {}), **options}
        self._sparse = solver not in qpsolvers.dense_solvers
        if self._sparse:
            import scipy.sparse as sp

            self._csc = sp.csc_matrix
        ones = np.ones(self.n)
        trial = QPProblem(np.eye(self.n), ones, -ones, ones)
        try:
            self._solve(trial)
        except Exception as exc:  # a bad setting is found here, not mid-run
            text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ConfigError("solver_options", options, f"{self.name}: {text}") from None

    def _solve(self, problem: QPProblem) -> tuple[np.ndarray | None, str, bool]:
        P, G = problem.H, problem.G
        if self._sparse:
            P = self._csc(P)
            G = None if G is None else self._csc(G)
        qp = self._qpsolvers.Problem(P, problem.c, G, problem.h, lb=problem.lower, ub=problem.upper)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            solution = self._qpsolvers.solve_problem(qp, solver=self._solver, **self._options)
        if not solution.found or solution.x is None:
            return None, f"{self.name}: no solution found", False
        return np.array(solution.x, dtype=np.float64), "solved", True
