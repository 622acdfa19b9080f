"""QPProblem's general inequality rows ``G v <= h`` on every native back-end."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from predforce.control.qp import SOLVER_NAMES, QPProblem, make_solver

N = 7
ROW_TOL = 1e-7
"""Largest row violation accepted (OSQP's 1e-10 tolerances, scaled; the active-set
solvers are exact to rounding)."""

# One instance per back-end for the whole module: the solvers are reused across problems of
# different row counts, as the set-up-once OSQP path must allow.
SOLVERS = {name: make_solver(name, N) for name in SOLVER_NAMES}


def _feasible_problem(seed: int, m: int, n: int = N) -> QPProblem:
    """A random strictly convex QP whose rows hold strictly at a point inside the box (so
    it is feasible), with a cost that pulls ``v`` across some of them."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n + 2, n))
    H = A.T @ A + 1e-3 * np.eye(n)
    lower, upper = -rng.uniform(0.1, 1.0, n), rng.uniform(0.1, 1.0, n)
    inside = rng.uniform(0.2, 0.8, n) * (upper - lower) + lower
    G = rng.normal(size=(m, n))
    h = G @ inside + rng.uniform(0.0, 0.3, m)
    return QPProblem(H, rng.normal(size=n) * 3, lower, upper, G, h)


def _padded(problem: QPProblem, extra: int) -> QPProblem:
    """``problem`` with ``extra`` inactive rows appended (G row = 0, h = 1.0)."""
    G = np.zeros((0, problem.n)) if problem.G is None else problem.G
    h = np.zeros(0) if problem.h is None else problem.h
    return problem._replace(
        G=np.vstack((G, np.zeros((extra, problem.n)))), h=np.concatenate((h, np.ones(extra)))
    )


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 12))
def test_back_ends_agree_and_respect_rows(seed: int, m: int) -> None:
    problem = _feasible_problem(seed, m)
    results = {name: s.solve(problem) for name, s in SOLVERS.items()}
    for name, r in results.items():
        assert r.success, (name, r.status)
        assert problem.row_violation(r.v) <= ROW_TOL, name
        assert np.all(r.v >= problem.lower) and np.all(r.v <= problem.upper), name
    assert np.allclose(results["quadprog"].v, results["daqp"].v, atol=1e-8)
    assert np.allclose(results["osqp"].v, results["daqp"].v, atol=1e-6)


def test_rows_bind_where_the_box_optimum_crosses_them() -> None:
    """Rows are not ignored: on problems whose box-only optimum violates a row, the solution
    moves onto the row (active: G v = h there) and costs more than the box-only one."""
    checked = 0
    for seed in range(40):
        problem = _feasible_problem(seed, 4)
        box_only = SOLVERS["daqp"].solve(problem._replace(G=None, h=None))
        if problem.row_violation(box_only.v) < 1e-3:
            continue
        checked += 1
        for name, s in SOLVERS.items():
            r = s.solve(problem)
            assert r.success and problem.row_violation(r.v) <= ROW_TOL, name
            assert problem.G is not None and problem.h is not None
            assert np.min(np.abs(problem.G @ r.v - problem.h)) < 1e-6, name
            assert problem.cost(r.v) > problem.cost(box_only.v), name
    assert checked >= 10


@pytest.mark.parametrize("solver", SOLVER_NAMES)
def test_rows_contradicting_the_box_fail_with_zeros(solver: str) -> None:
    """sum(v) <= -10 with |v_i| <= 1 on 7 joints has no solution: a failed result, v = 0,
    no exception; the same instance then solves a feasible problem again."""
    s = make_solver(solver, N)
    ones = np.ones(N)
    bad = QPProblem(np.eye(N), np.zeros(N), -ones, ones, np.ones((1, N)), np.array([-10.0]))
    result = s.solve(bad)
    assert not result.success and result.problem is bad
    assert np.array_equal(result.v, np.zeros(N))
    good = bad._replace(h=np.array([-3.0]))
    after = s.solve(good)
    assert after.success and abs(after.v.sum() + 3.0) < 1e-6  # the row binds: v = -3/7 each


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(0, 6), extra=st.integers(1, 8))
def test_padded_rows_change_nothing(seed: int, m: int, extra: int) -> None:
    problem = _feasible_problem(seed, m)
    if m == 0:
        problem = problem._replace(G=None, h=None)
    padded = _padded(problem, extra)
    assert padded.m == problem.m + extra
    for name, s in SOLVERS.items():
        plain, with_padding = s.solve(problem), s.solve(padded)
        assert plain.success and with_padding.success, name
        tol = 1e-6 if name == "osqp" else 1e-9
        assert np.allclose(plain.v, with_padding.v, atol=tol), name


@pytest.mark.parametrize("solver", SOLVER_NAMES)
def test_bad_rows_are_invalid_not_raised(solver: str) -> None:
    s = make_solver(solver, N)
    problem = _feasible_problem(0, 3)
    assert problem.G is not None and problem.h is not None
    for bad in (
        problem._replace(h=None),
        problem._replace(G=None),
        problem._replace(h=problem.h[:2]),
        problem._replace(G=problem.G[:, :3]),
        problem._replace(G=problem.G[0]),
    ):
        r = s.solve(bad)
        assert not r.success and r.status == "invalid: wrong size"
        assert np.array_equal(r.v, np.zeros(N))
    G = problem.G.copy()
    G[1, 2] = np.nan
    assert not problem._replace(G=G).is_finite()
    assert s.solve(problem._replace(G=G)).status == "invalid: non-finite data"
    h = problem.h.copy()
    h[0] = np.inf  # padding is 1.0, never inf: an inf h is bad data
    assert s.solve(problem._replace(h=h)).status == "invalid: non-finite data"


def test_row_count_and_violation() -> None:
    problem = _feasible_problem(1, 5)
    assert problem.m == 5 and problem._replace(G=None, h=None).m == 0
    assert problem.row_violation(np.zeros(N)) >= 0.0
    assert problem._replace(G=None, h=None).row_violation(np.full(N, 1e3)) == 0.0
    far = np.full(N, 1e3) * np.sign(problem.G[0])  # type: ignore[index]
    assert problem.row_violation(far) > 1.0
