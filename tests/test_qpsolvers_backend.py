"""The ``qpsolvers:<name>`` back-end: any installed qpsolvers solver, against the native one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import qpsolvers
from hypothesis import given, settings
from hypothesis import strategies as st

from predforce.cli import main
from predforce.control.qp import ArmController, QPProblem, make_solver
from predforce.control.qp.solvers import SOLVER_CHOICES, installed_solver_names, require_solver
from predforce.errors import ConfigError
from predforce.robots.arm import load_robot
from predforce.scenario import scenario_from_dict

N = 7
# Installed by the test extra (proxsuite, clarabel, piqp: the solvers extra; quadprog).
NAMES = ("proxqp", "clarabel", "piqp", "osqp", "daqp", "quadprog")
SOLVERS = {name: make_solver(f"qpsolvers:{name}", N) for name in NAMES}
NATIVE = make_solver("daqp", N)
AGREE = 1e-6
"""Largest |v - v_daqp| accepted (measured worst over 300 random problems: piqp 2e-7,
clarabel 7e-8, proxqp 2e-9, osqp 9e-10, daqp and quadprog exact)."""


def _feasible_problem(seed: int, m: int) -> QPProblem:
    """A random strictly convex QP, box plus ``m`` rows that hold strictly inside the box
    (``m = 0``: a box QP, G = None)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(N + 2, N))
    lower, upper = -rng.uniform(0.1, 1.0, N), rng.uniform(0.1, 1.0, N)
    inside = rng.uniform(0.2, 0.8, N) * (upper - lower) + lower
    G = rng.normal(size=(m, N))
    h = G @ inside + rng.uniform(0.0, 0.3, m)
    H = A.T @ A + 1e-3 * np.eye(N)
    c = rng.normal(size=N) * 3
    return QPProblem(H, c, lower, upper, G if m else None, h if m else None)


def test_the_tested_solvers_are_installed() -> None:
    assert set(NAMES) <= set(qpsolvers.available_solvers)
    assert {f"qpsolvers:{n}" for n in NAMES} <= set(installed_solver_names())
    assert SOLVERS["proxqp"].name == "qpsolvers:proxqp"


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(0, 10), name=st.sampled_from(NAMES))
def test_agrees_with_the_native_solution(seed: int, m: int, name: str) -> None:
    problem = _feasible_problem(seed, m)
    expected = NATIVE.solve(problem)
    result = SOLVERS[name].solve(problem)
    assert expected.success and result.success, result.status
    assert np.max(np.abs(result.v - expected.v)) < AGREE
    assert problem.row_violation(result.v) < 1e-7


@pytest.mark.parametrize("name", NAMES)
def test_contradicting_rows_fail_with_zeros(name: str) -> None:
    ones = np.ones(N)
    bad = QPProblem(np.eye(N), np.zeros(N), -ones, ones, np.ones((1, N)), np.array([-10.0]))
    result = SOLVERS[name].solve(bad)
    assert not result.success and result.status == f"qpsolvers:{name}: no solution found"
    assert np.array_equal(result.v, np.zeros(N))


def test_default_settings_are_accurate_and_options_pass_through() -> None:
    """proxqp's own defaults (no duality-gap check) stop far from the optimum on this
    problem; the back-end's defaults do not, and a caller's loose setting is honoured."""
    problem = _feasible_problem(46, 1)
    expected = NATIVE.solve(problem).v
    assert np.max(np.abs(SOLVERS["proxqp"].solve(problem).v - expected)) < AGREE
    loose = make_solver("qpsolvers:proxqp", N, check_duality_gap=False, eps_abs=1e-5)
    assert np.max(np.abs(loose.solve(problem).v - expected)) > 0.1


def test_unknown_or_not_installed_names_list_the_installed_choices() -> None:
    with pytest.raises(ConfigError) as error:
        require_solver("qpsolvers:cplex")
    assert error.value.field == "solver" and error.value.value == "qpsolvers:cplex"
    for name in qpsolvers.available_solvers:
        assert f"qpsolvers:{name}" in error.value.reason
    assert "predforce[solvers]" in error.value.reason
    with pytest.raises(ConfigError, match="qpsolvers:cplex") as made:
        make_solver("qpsolvers:cplex", N)
    assert made.value.field == "solver"
    with pytest.raises(ConfigError) as native:
        require_solver("cplex")
    assert "qpsolvers:<name>" in native.value.reason and "qpsolvers:piqp" in native.value.reason


def test_a_bad_option_is_a_config_error_at_construction() -> None:
    with pytest.raises(ConfigError) as error:
        make_solver("qpsolvers:osqp", N, no_such_setting=1)
    assert error.value.field == "solver_options"
    assert "no_such_setting" in str(error.value)


def test_scenario_and_choices_accept_qpsolvers_names() -> None:
    assert "qpsolvers:proxqp" in SOLVER_CHOICES and "qpsolvers:anything" in SOLVER_CHOICES
    assert "qpsolvers:" not in SOLVER_CHOICES and "cplex" not in SOLVER_CHOICES
    path = {"type": "slide", "start": [0.4, 0.0, 0.3], "direction": [0, 1, 0], "length_m": 0.2}
    assert scenario_from_dict({"path": path, "solver": "qpsolvers:piqp"}).solver == "qpsolvers:piqp"
    with pytest.raises(ConfigError) as error:
        scenario_from_dict({"path": path, "solver": "qpsolvers:"})
    assert error.value.field == "solver" and "qpsolvers:<name>" in error.value.reason


def test_cli_names_the_installed_choices(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    short = ["--duration-s", "0.02", "--no-plot", "--quiet"]
    assert main(["run", "--out", str(tmp_path / "a"), *short, "--solver", "qpsolvers:x"]) == 2
    err = capsys.readouterr().err
    assert "--solver='qpsolvers:x'" in err and "qpsolvers:proxqp" in err
    assert main(["run", "--out", str(tmp_path / "b"), *short, "--solver", "qpsolvers:daqp"]) == 0
    assert (tmp_path / "b" / "log.csv").exists()


@pytest.mark.parametrize("name", ["proxqp", "piqp"])
def test_controller_agrees_with_daqp(name: str) -> None:
    """The arm controller on a qpsolvers back-end follows the same joint velocities as on
    DAQP over random target jumps."""
    robot = load_robot("panda")
    # Without the acceleration limits: each controller's box would follow its own last
    # solution, and the comparison is of the solvers on the same problems.
    ours = ArmController(robot, solver=f"qpsolvers:{name}", derivative_limits=False)
    reference = ArmController(robot, solver="daqp", derivative_limits=False)
    rng = np.random.default_rng(3)
    rotation = robot.tool_pose(robot.q_home).rotation
    q = robot.q_home.copy()
    for _ in range(40):
        target = robot.tool_pose(q).translation + rng.normal(scale=0.01, size=3)
        a, b = ours.step(q, target, rotation, 1e-3), reference.step(q, target, rotation, 1e-3)
        assert a.success and np.allclose(a.v, b.v, atol=AGREE)
        q = reference.integrate(q, b.v, 1e-3)
