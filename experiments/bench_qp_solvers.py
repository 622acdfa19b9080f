"""Benchmark: the QP back-ends side by side on the arm controller's real problem.

The problems are the Panda controller's own QPs (``ArmController.build_problem``: 7 joint
velocities, the position/velocity box) along a closed-loop run in which the tool follows a
5 cm circle at 0.1 m/s, each with 8 inequality rows as the whole-arm controller adds them:
6 velocity-damper collision rows ``-n' J_k v <= xi (d_k - d_s) / (d_i - d_s)`` for the
origins of panda_link3..7 and the hand against a sphere the hand's circle cuts 1 cm into
(the rows bind on about 30 % of the cycles; a row whose frame is beyond the influence
distance ``d_i`` is padded, G row = 0, h = 1.0, so the row count stays fixed), and 2
padding rows. The run integrates the DAQP solution, so every
back-end sees the same sequence of problems, in the same order (warm starts count).

Per cycle every back-end solves the cycle's problem once (``solve_finite``, what the
controller calls), in a rotating order, timed with ``time.perf_counter_ns``; the same is
done on the box-only problem (rows dropped). Reported per back-end: median and 99th
percentile solve time [us], failures, and the largest ``|v - v_daqp|``; then "alone":
the median when the back-end solves the whole sequence by itself (no other solver between
its calls: warmer caches, closer to a tight loop, further from a real cycle in which the
kinematics run between solves).

The machine is shared and noisy: medians, and the whole table comes from one run so the
back-ends are compared under the same load.

Usage::

    python experiments/bench_qp_solvers.py                 # 2000 cycles
    python experiments/bench_qp_solvers.py --cycles 500
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pinocchio as pin

from predforce.control.qp import ArmController, QPProblem, installed_solver_names, make_solver
from predforce.control.qp.backend import QPSolver
from predforce.robots.arm import load_robot

LINKS = ("panda_link3", "panda_link4", "panda_link5", "panda_link6", "panda_link7", "panda_hand")
PADDING_ROWS = 2
INFLUENCE_M = 0.15
SECURITY_M = 0.02
DAMPER_GAIN_PER_S = 1.0


def _problems(cycles: int, dt_s: float = 1e-3) -> list[QPProblem]:
    """The controller's QPs with collision rows along a closed-loop circle (see above)."""
    robot = load_robot("panda")
    controller = ArmController(robot, solver="daqp")
    model, data = robot.model, robot.model.createData()
    frames = [model.getFrameId(name) for name in LINKS]
    q = robot.q_home.copy()
    pose = robot.tool_pose(q)
    centre, rotation = pose.translation.copy(), pose.rotation
    # The obstacle: a sphere the circle cuts 1 cm into (the tool would have to penetrate),
    # so the damper rows bind and hold the hand off it over part of every lap.
    pin.framesForwardKinematics(model, data, q)
    radius_m = 0.03
    sphere = data.oMf[frames[-1]].translation + np.array([-0.05, 0.05 + radius_m - 0.01, 0.0])
    m = len(frames) + PADDING_ROWS
    problems = []
    solver = make_solver("daqp", robot.nv)
    for k in range(cycles):
        angle = 0.1 / 0.05 * k * dt_s
        target = centre + 0.05 * np.array([np.cos(angle) - 1.0, np.sin(angle), 0.0])
        box = controller.build_problem(q, target, rotation, dt_s)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        G, h = np.zeros((m, robot.nv)), np.ones(m)
        for row, frame in enumerate(frames):
            offset = data.oMf[frame].translation - sphere
            distance = float(np.linalg.norm(offset)) - radius_m
            if distance < INFLUENCE_M:
                J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
                G[row] = -(offset / np.linalg.norm(offset)) @ J
                h[row] = DAMPER_GAIN_PER_S * (distance - SECURITY_M) / (INFLUENCE_M - SECURITY_M)
        problem = QPProblem(box.H.copy(), box.c.copy(), box.lower.copy(), box.upper.copy(), G, h)
        problems.append(problem)
        result = solver.solve_finite(problem)
        q = controller.integrate(q, result.v, dt_s)
    return problems


def _time(solvers: dict[str, QPSolver], problems: list[QPProblem]) -> dict[str, dict]:
    """Solve every problem with every back-end (rotating order); timings and agreement."""
    names = list(solvers)
    times = {name: np.empty(len(problems)) for name in names}
    gaps = dict.fromkeys(names, 0.0)
    failures = dict.fromkeys(names, 0)
    for k, problem in enumerate(problems):
        order = names[k % len(names) :] + names[: k % len(names)]
        results = {}
        for name in order:
            t0 = time.perf_counter_ns()
            results[name] = solvers[name].solve_finite(problem)
            times[name][k] = (time.perf_counter_ns() - t0) / 1e3
        reference = results["daqp"].v
        for name, result in results.items():
            failures[name] += not result.success
            gaps[name] = max(gaps[name], float(np.max(np.abs(result.v - reference))))
    return {
        name: {
            "median_us": float(np.median(times[name])),
            "p99_us": float(np.percentile(times[name], 99)),
            "failures": failures[name],
            "max_gap_to_daqp": gaps[name],
        }
        for name in names
    }


def _time_alone(solver: QPSolver, problems: list[QPProblem]) -> float:
    """Median solve time [us] of one back-end running the whole sequence by itself."""
    times = np.empty(len(problems))
    for k, problem in enumerate(problems):
        t0 = time.perf_counter_ns()
        solver.solve_finite(problem)
        times[k] = (time.perf_counter_ns() - t0) / 1e3
    return float(np.median(times))


def main() -> None:
    """Build the problems, time every installed back-end, print a table and JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=2000)
    args = parser.parse_args()
    problems = _problems(args.cycles)
    rows_used = np.mean([np.count_nonzero(np.abs(p.G).sum(axis=1)) for p in problems])
    names = installed_solver_names()
    report = {}
    for label, batch in (
        ("box + 8 rows", problems),
        ("box only", [p._replace(G=None, h=None) for p in problems]),
    ):
        solvers = {name: make_solver(name, 7) for name in names}
        report[label] = _time(solvers, batch)
        for name in names:
            report[label][name]["alone_median_us"] = _time_alone(make_solver(name, 7), batch)
    binding = 0
    daqp = make_solver("daqp", 7)
    for p in problems:
        v = daqp.solve_finite(p).v
        binding += bool((p.G @ v > p.h - 1e-7).any())
    print(
        f"{len(problems)} cycles; non-padding collision rows per cycle: {rows_used:.1f} of 6; "
        f"cycles with a row binding at the optimum: {binding}"
    )
    print(
        "| back-end | rows: median [us] | p99 [us] | alone [us] | fails | max gap "
        "| box only: median [us] | alone [us] |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in names:
        r, b = report["box + 8 rows"][name], report["box only"][name]
        print(
            f"| {name} | {r['median_us']:.1f} | {r['p99_us']:.1f} | {r['alone_median_us']:.1f} "
            f"| {r['failures']} | {r['max_gap_to_daqp']:.1e} | {b['median_us']:.1f} "
            f"| {b['alone_median_us']:.1f} |"
        )
    print(json.dumps(report))


if __name__ == "__main__":
    main()
