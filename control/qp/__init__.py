"""Differential inverse kinematics as a QP (a box and optional inequality rows):
configuration, tasks, limits, solvers."""

from predforce.control.qp.configuration import Configuration
from predforce.control.qp.controller import ArmController
from predforce.control.qp.ik import solve_ik
from predforce.control.qp.limits import Bounds, ConfigurationLimit, VelocityLimit, intersect_bounds
from predforce.control.qp.problem import QPProblem
from predforce.control.qp.solvers import (
    SOLVER_CHOICES,
    SOLVER_NAMES,
    QPResult,
    QPSolver,
    installed_solver_names,
    make_solver,
    require_solver,
)
from predforce.control.qp.tasks import DampingTask, FrameTask, PostureTask

__all__ = [
    "SOLVER_CHOICES",
    "SOLVER_NAMES",
    "ArmController",
    "Bounds",
    "Configuration",
    "ConfigurationLimit",
    "DampingTask",
    "FrameTask",
    "PostureTask",
    "QPProblem",
    "QPResult",
    "QPSolver",
    "VelocityLimit",
    "installed_solver_names",
    "intersect_bounds",
    "make_solver",
    "require_solver",
    "solve_ik",
]
