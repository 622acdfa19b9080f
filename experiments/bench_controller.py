"""Benchmark: predforce's whole-arm controller cycle vs a minimal cycle and pink's ``solve_ik``.

What is measured, on each robot, on the default ``hinge-panel`` scenario (robot overridden),
side by side in one run:

1. **whole-arm cycle** [us] (``cycle_us_median/p99``): the public :meth:`OnboardLoop.step`
   (measurement guard, point filter, tangent estimator, predictive-force rule, rate limits,
   supervisor, ``ArmController.step``: kinematics, collision distances and damper rows,
   acceleration and jerk limits with the lag shaping, QP build, daqp solve) plus the
   ``pin.integrate`` that applies it, with the controller exactly as a scenario builds it
   (``build_onboard``: collision rows on, the arm's acceleration and jerk limits, the default
   solver daqp). The world (sensor, grasp spring, truss, its clearance) runs outside the
   timer. Timed with ``time.perf_counter_ns`` on every cycle of a real closed-loop run of
   exactly ``--cycles`` cycles (it does not stop when the panel reaches its end stop).
2. **box cycle** [us]: the same with ``collision_avoidance: false`` (no collision rows), for
   reference.
3. **minimal cycle** [us]: a hand-written differential-IK cycle (:func:`run_minimal`):
   tool placement and Jacobian, ``H = J^T W J + lambda I``, ``c``, the position and
   velocity box, ``daqp.solve``, ``pin.integrate``, replaying the whole-arm run's target
   sequence ``(p_target, R_target)`` from the same start; the floor of any Python cycle.
4. **simulation throughput** [cycles/s]: full ``simulate()`` cycles per second (plant,
   measurement, controller, clearance, logging), measured between the first and the last
   progress callback, so setup (reach-check IK) and the metrics are excluded.
5. **pink** [us]: ``pink.solve_ik`` on the same replayed targets, from the same start
   configuration. Tasks mirror predforce's QP term by term: pink squares its task costs,
   so cost = sqrt(predforce weight) (frame: position 1, orientation sqrt(0.1); posture
   sqrt(1e-3) toward ``q_home`` with gain ``k_q dt``; Tikhonov damping 1e-6); limits are
   pink's defaults (configuration limit, gain 0.5, and velocity limit, with the model's
   velocity limits set to predforce's ``v_max``); pink has no acceleration limits and no
   collision rows (plain IK). Only ``solve_ik`` + the configuration update
   (``integrate_inplace``: integrate + forward kinematics) are timed. Every solver in
   ``qpsolvers.available_solvers`` is run; "fastest" is the one with the lowest median.
   pink+OSQP runs with qpsolvers' defaults and once more with predforce's tolerances
   (``eps_abs = eps_rel = 1e-10``). The largest tool-position gap between a replay and the
   whole-arm run is printed (the whole-arm arm lags a little where its acceleration
   limits bind, which the replays do not have).
6. **ratios**: whole-arm / pink's fastest (target < 1), whole-arm / minimal (target <= 2),
   and the simulated cycle (``1 / sim cycles/s``) / whole-arm median (target <= 1.5): what
   the world, the link, the ground station and the log add to the controller.
7. **where the time goes** (panda, else the first robot; whole-arm): separate timers around
   the estimator, the orientation follower, the kinematics, the collision distances (coal)
   and rows, the pseudo-inverses, the acceleration and lag shaping, the rest of the QP
   build, the solve and the integration (instance-level wrappers, in a separate run, so
   their small overhead does not touch the numbers above).
8. **memory** (panda, else the first robot): peak resident memory (``ru_maxrss``) of a
   fresh process that runs ``simulate()`` for 60 s of simulated time at 1 kHz (60 000
   cycles, ``stop_on_completion`` off) with the log streamed to ``log.csv``, next to the
   same process's peak after imports and set-up, before the run (``--quick``: 3 s).

The machine is shared and noisy, so every measurement is repeated ``--repeats`` times
(default 3), interleaved (whole-arm, box, minimal, simulate, breakdown, pink, then again),
and the repeat with the lowest median is reported: the loop is deterministic, so each
repeat does the same work and background load can only add time.

The printed tables are Markdown; the last line of output is one JSON object mapping each
robot to its numbers (``docs/method.md`` 5.8: ``cycle_us_median``, ``cycle_us_p99``,
``pink_osqp_us_median``, ``pink_fastest_us_median``, ``sim_cycles_per_s``, and
``box_cycle_us_median/p99``, ``minimal_cycle_us_median``, ``cycle_over_pink_fastest``,
``cycle_over_minimal``, ``sim_cycle_over_cycle``, the breakdown robot's
``breakdown_us_mean``). pink is optional
(``pip install '.[bench]'``); without it the pink columns are null.

Usage::

    python experiments/bench_controller.py            # 5000 cycles, all robots
    python experiments/bench_controller.py --quick    # short smoke run
    python experiments/bench_controller.py --robots panda ur5 --cycles 20000
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import math
import os
import platform
import subprocess
import sys
import time
import types
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from tqdm import tqdm

from predforce.build import build_onboard, build_world, robot_base_pose, setup_run
from predforce.control.qp import ArmController
from predforce.errors import PredforceError
from predforce.robots.arm import ROBOT_NAMES, load_robot
from predforce.scenario import Scenario, load_scenario
from predforce.simulation import simulate

try:
    import pink
    import qpsolvers
    from pink.exceptions import PinkError

    PINK_IMPORT_ERROR: str | None = None
except ImportError as _error:  # pink is the optional 'bench' extra
    pink = None
    qpsolvers = None
    PinkError = Exception
    PINK_IMPORT_ERROR = (
        f"pink is not importable ({_error}); it is the optional 'bench' extra: "
        "pip install '.[bench]'. Reporting predforce numbers only (pink columns null)."
    )

SCENARIO_NAME = "hinge-panel"
QUICK_CYCLES = 300
MEMORY_RUN_S, QUICK_MEMORY_RUN_S = 60.0, 3.0
# Runs in a fresh interpreter: prints the peak RSS [kB] before and after a logged run.
_MEMORY_CHILD = """
import resource, sys, tempfile
from pathlib import Path
from predforce.scenario import load_scenario
from predforce.build import setup_run
from predforce.simulation import simulate
scenario = load_scenario(sys.argv[1]).with_overrides(
    robot=sys.argv[2], duration_s=float(sys.argv[3]), stop_on_completion=False
)
setup_run(scenario)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
with tempfile.TemporaryDirectory() as folder:
    result = simulate(scenario, out_dir=Path(folder))
    log_bytes = (Path(folder) / "log.csv").stat().st_size
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(before, after, result.metrics["cycles"], log_bytes)
"""
# The controllers timed, as (label, scenario overrides): the whole-arm QP as a scenario gives
# it (collision rows, acceleration and jerk limits, the default solver daqp) and the same
# without the collision rows (the box QP with the acceleration limits).
VARIANTS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("whole-arm", {}),
    ("box", {"collision_avoidance": False}),
)
# The ArmController methods that shaped the command for the acceleration limits in Python
# before the compiled build (timed when a --baseline version has them; the pseudo-inverses
# apart).
SHAPING_METHODS = (
    "_approach_within_braking",
    "_brake_before_limits",
    "_limit_acceleration",
    "_braking_reach_m",
    "_brake_before_contact",
)
BREAKDOWN_LABELS = {
    "estimator": "tangent estimator update",
    "predict": "tangent estimator predict (lead ahead)",
    "orientation": "orientation follower (update + predict)",
    "rest": "guard, filter, rest of rule, rate limits, supervisor, collision observe",
    "kinematics": "kinematics (joint Jacobians, tool placement, tool Jacobian)",
    "distances": "collision distances (capsule placements + coal distances; the nearest "
    "pair alone when no pair is within reach)",
    "rows": "collision rows (nearest pairs, witness points, G and h)",
    "pseudo_inverse": "pseudo-inverses (null space, capability)",
    "shaping": "Python acceleration and lag shaping (twist, braking bounds, narrowing, rows)",
    "compiled": "compiled QP build (pseudo-inverses, twist, H, c, box; row braking)",
    "build": "rest of the QP build (H, c, bounds, checks)",
    "solve": "QP solve (daqp + clip)",
    "integrate": "pin.integrate",
}
# predforce's OSQP tolerances (see predforce.control.qp.solvers.OsqpSolver).
TIGHT_OSQP_OPTIONS = {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 4000, "polishing": False}
PACKAGES = (
    "predforce",
    "pin",
    "pin-pink",
    "qpsolvers",
    "osqp",
    "daqp",
    "quadprog",
    "numpy",
    "scipy",
)


# ----------------------------------------------------------------------------- helpers


def _us(values_ns: Sequence[int] | np.ndarray) -> np.ndarray:
    return np.asarray(values_ns, dtype=np.float64) * 1e-3


def _median_us(values_ns: Sequence[int] | np.ndarray) -> float:
    return float(np.median(_us(values_ns)))


def _p99_us(values_ns: Sequence[int] | np.ndarray) -> float:
    return float(np.percentile(_us(values_ns), 99.0))


def _fmt(value: float | None, digits: int = 1) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def _round(value: float | None, digits: int = 2) -> float | None:
    return None if value is None or not math.isfinite(value) else round(value, digits)


def machine_lines() -> list[str]:
    """Describe the machine and the software versions the numbers come from."""
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count() or 0
    versions = []
    for package in PACKAGES:
        try:
            versions.append(f"{package} {importlib.metadata.version(package)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{package} (not installed)")
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return [
        f"- CPU: {cpu}; nproc {os.cpu_count()} (usable by this process: {usable})",
        f"- load average at start: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}",
        f"- Python {platform.python_version()} ({platform.python_implementation()}), "
        f"{platform.system()} {platform.release()}",
        f"- packages: {', '.join(versions)}",
        "- note: a shared, virtualised machine; other jobs run alongside, so medians are the "
        "figures to trust and p99 values are noisy (expect run-to-run spread of 10-30 %).",
    ]


def _nothing() -> None:
    """Stands in for a part that this version of the code does not have (never called)."""


class _Stopwatch:
    """Wraps a callable and adds the time of each call to ``elapsed_ns`` (reset per cycle)."""

    def __init__(self, function: Callable[..., Any]) -> None:
        self.function = function
        self.elapsed_ns = 0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter_ns()
        try:
            return self.function(*args, **kwargs)
        finally:
            self.elapsed_ns += time.perf_counter_ns() - start

    def take(self) -> int:
        """Time accumulated since the last ``take`` [ns]."""
        elapsed, self.elapsed_ns = self.elapsed_ns, 0
        return elapsed


# ----------------------------------------------------------------------------- predforce


@dataclass
class LoopRun:
    """Per-cycle timings (and, if recorded, the sequences) of one closed-loop run."""

    cycle_ns: np.ndarray
    qp_failures: int
    q_start: np.ndarray
    targets: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    tool_positions: np.ndarray | None = None
    q: np.ndarray | None = None
    parts_ns: dict[str, np.ndarray] = field(default_factory=dict)


def _kernels_module() -> Any:
    """predforce's compiled cycle module, or a stand-in without its functions for a
    version that has none (``--baseline`` of older code)."""
    try:
        return importlib.import_module("predforce.control.qp.kernels")
    except ImportError:
        return types.SimpleNamespace()


def run_closed_loop(
    scenario: Scenario, label: str, cycles: int, record: bool = False, breakdown: bool = False
) -> LoopRun:
    """Drive the public on-board loop in the kinematic world for ``cycles`` cycles and time it.

    Timed per cycle: :meth:`OnboardLoop.step` (measurement guard, point filter, the
    predictive-force generator, rate limit, supervisor, QP), as a user's loop calls it, plus
    the ``pin.integrate`` that applies its joint velocities, with the controller
    ``build_onboard`` makes of ``scenario`` (its solver, its collision rows). The world
    (sensor, grasp spring, truss) runs outside the timer. With ``breakdown`` the estimator,
    orientation follower, kinematics, collision distances and rows, pseudo-inverses,
    acceleration and lag shaping and the QP solve are also timed separately (wrappers).
    """
    if scenario.delay_s != 0.0:
        raise PredforceError("the benchmark times the controller without link delay")
    scenario = scenario.with_overrides(generator_placement="onboard")
    setup = setup_run(scenario)
    robot = setup.robot
    dt_s = scenario.dt_s
    world = build_world(scenario, setup)
    onboard = build_onboard(scenario, setup)
    onboard.reset(setup.q_start, world.state.point, world.grasp_rotation_now())
    generator = onboard.generator
    assert generator is not None
    controller = onboard.arm
    watches: dict[str, _Stopwatch] = {}
    restore: list[tuple[str, Any]] = []
    kernels = _kernels_module()
    if breakdown:
        # Instance-level wrappers (the classes are untouched); each adds ~0.2 us.
        wrapped: list[tuple[str, Any, str]] = [
            ("estimator", generator.estimator, "update"),
            ("predict", generator.estimator, "predict"),
            ("orientation_update", generator.orientation, "update"),
            ("orientation_predict", generator.orientation, "predict"),
            ("kinematics", controller.configuration, "_update_unchecked"),
            ("pseudo_inverse", controller, "_pseudo_inverse"),
            ("pseudo_inverses", controller, "_pseudo_inverses"),
            *((name, controller, name) for name in SHAPING_METHODS),
            ("compiled_build", kernels, "build_cycle"),
            ("compiled_rows", kernels, "brake_before_contact"),
            ("solve", controller.solver, "solve_finite"),
            ("arm_step", controller, "step"),
        ]
        if controller.collision is not None:
            wrapped += [
                ("distances", controller.collision.scene, "update"),
                ("nearest", controller.collision.scene, "clearance"),
                ("rows", controller.collision, "rows"),
            ]
        for name, owner, attribute in wrapped:
            watches[name] = _Stopwatch(getattr(owner, attribute, _nothing))
            if hasattr(owner, attribute):  # an older version may lack a part
                setattr(owner, attribute, watches[name])
                if owner is kernels:  # a module: put the function back after the run
                    restore.append((attribute, watches[name].function))
    parts: dict[str, list[int]] = {name: [] for name in BREAKDOWN_LABELS} if breakdown else {}
    cycle_ns = np.empty(cycles, dtype=np.int64)
    targets: list[tuple[np.ndarray, np.ndarray]] = []
    tool_positions = np.empty((cycles, 3)) if record else None
    q_log = np.empty((cycles, robot.nq)) if record else None
    qp_failures = 0
    clock = time.perf_counter_ns
    model = robot.model
    for k in tqdm(range(cycles), desc=f"{robot.name} {label}", leave=False, mininterval=0.5):
        t_s = k * dt_s
        sample = world.measure(t_s)
        q = world.q
        t0 = clock()
        out = onboard.step(t_s, q, sample)
        t1 = clock()
        q_next = pin.integrate(model, q, out.v * dt_s)
        t2 = clock()
        cycle_ns[k] = t2 - t0
        if not out.qp_ok:
            qp_failures += 1
        if breakdown:
            took = {name: watch.take() for name, watch in watches.items()}
            orientation_ns = took["orientation_update"] + took["orientation_predict"]
            shaping_ns = sum(took[name] for name in SHAPING_METHODS)
            compiled_ns = took["compiled_build"] + took["compiled_rows"]
            distances_ns = took.get("distances", 0) + took.get("nearest", 0)
            rows_ns = took.get("rows", 0) - distances_ns
            arm_ns = took["arm_step"]
            parts["estimator"].append(took["estimator"])
            parts["predict"].append(took["predict"])
            parts["orientation"].append(orientation_ns)
            parts["kinematics"].append(took["kinematics"])
            parts["distances"].append(distances_ns)
            parts["rows"].append(rows_ns)
            pseudo_inverse_ns = took["pseudo_inverse"] + took["pseudo_inverses"]
            parts["pseudo_inverse"].append(pseudo_inverse_ns)
            parts["shaping"].append(shaping_ns)
            parts["compiled"].append(compiled_ns)
            parts["build"].append(
                arm_ns
                - took["kinematics"]
                - took.get("rows", 0)
                - pseudo_inverse_ns
                - shaping_ns
                - compiled_ns
                - took["solve"]
            )
            parts["solve"].append(took["solve"])
            rest = t1 - t0 - took["estimator"] - took["predict"] - orientation_ns - arm_ns
            parts["rest"].append(rest)
            parts["integrate"].append(t2 - t1)
        world.step(out.v, dt_s)  # integrates again, outside the timer (the world's arm)
        if record:
            targets.append((np.array(out.p_cmd), np.array(out.rotation_cmd)))
            tool_positions[k] = world.p_tool
            q_log[k] = q_next
        world.advance(dt_s)
    for attribute, function in restore:
        setattr(kernels, attribute, function)
    return LoopRun(
        cycle_ns=cycle_ns,
        qp_failures=qp_failures,
        q_start=setup.q_start.copy(),
        targets=targets,
        tool_positions=tool_positions,
        q=q_log,
        parts_ns={name: np.asarray(v) for name, v in parts.items() if v},
    )


def sim_throughput(scenario: Scenario, cycles: int) -> tuple[float, int]:
    """Full ``simulate()`` cycles per second, setup and metrics excluded; (rate, cycles run)."""
    marks: list[tuple[int, int]] = []
    bar = tqdm(total=cycles, desc=f"{scenario.robot} simulate", leave=False, mininterval=0.5)

    def progress(cycle: int, _total: int) -> None:
        marks.append((cycle, time.perf_counter_ns()))
        bar.update(cycle - bar.n)

    try:
        result = simulate(
            scenario.with_overrides(duration_s=cycles * scenario.dt_s), None, progress
        )
    finally:
        bar.close()
    if len(marks) < 2:  # too short for two progress marks: fall back to the whole wall time
        return result.metrics["cycles"] / result.metrics["wall_time_s"], result.metrics["cycles"]
    (k0, t0), (k1, t1) = marks[0], marks[-1]
    return (k1 - k0) / ((t1 - t0) * 1e-9), result.metrics["cycles"]


def peak_memory(robot: str, duration_s: float) -> dict[str, float]:
    """Peak RSS [MB] of a fresh process before and after a logged ``simulate()`` run."""
    completed = subprocess.run(
        [sys.executable, "-c", _MEMORY_CHILD, SCENARIO_NAME, robot, str(duration_s)],
        capture_output=True,
        text=True,
        timeout=1800,
        check=True,
    )
    before_kb, after_kb, cycles, log_bytes = completed.stdout.split()[-4:]
    return {
        "setup_peak_mb": int(before_kb) / 1024,
        "run_peak_mb": int(after_kb) / 1024,
        "cycles": int(cycles),
        "log_mb": int(log_bytes) / 2**20,
    }


# ----------------------------------------------------------------------------- minimal


def run_minimal(scenario: Scenario, loop: LoopRun) -> tuple[np.ndarray, float]:
    """A hand-written minimal cycle on predforce's target sequence: (cycle times, tool gap).

    Per cycle, timed: the tool placement and Jacobian (``pin.computeJointJacobians``,
    ``updateFramePlacement``, ``getFrameJacobian``: the cheapest sequence), the twist
    reaching the target in one cycle, the box QP ``H = J^T W J + lambda I``, ``c = -J^T W
    xi`` under the position (gain ``g``) and velocity box, ``daqp.solve`` and
    ``pin.integrate``: what any differential-IK cycle must do, no more. The largest tool
    gap [m] to predforce's trajectory shows it does the same task.
    """
    import daqp

    robot = load_robot(scenario.robot, base_pose=robot_base_pose(scenario))
    model, data = robot.model, robot.data
    if robot.nq != robot.nv:
        raise PredforceError("the minimal cycle is written for arms with nq == nv")
    controller = ArmController(robot)  # only to read predforce's weights and gains
    frame = robot.tool_frame_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    dt_s = scenario.dt_s
    inv_dt = 1.0 / dt_s
    weights = controller.frame_task.weights()[:, None]
    damping = np.eye(robot.nv) * controller.damping_task.weight
    gain = controller.configuration_limit.gain * inv_dt
    q_min, q_max, v_max = robot.q_min, robot.q_max, robot.v_max
    no_rows = np.zeros((0, robot.nv))
    sense = np.zeros(robot.nv, dtype=np.int32)
    twist = np.empty(6)
    q = loop.q_start.copy()
    cycles = len(loop.targets)
    cycle_ns = np.empty(cycles, dtype=np.int64)
    max_gap_m = 0.0
    clock = time.perf_counter_ns
    log3, integrate = pin.log3, pin.integrate
    for k in tqdm(range(cycles), desc=f"{robot.name} minimal", leave=False, mininterval=0.5):
        p_target, rotation_target = loop.targets[k]
        t0 = clock()
        pin.computeJointJacobians(model, data, q)
        placement = pin.updateFramePlacement(model, data, frame)
        J = pin.getFrameJacobian(model, data, frame, lwa)
        twist[:3] = p_target - placement.translation
        twist[3:] = log3(rotation_target.dot(placement.rotation.T))
        WJ = J * weights
        H = J.T.dot(WJ)
        H += damping
        c = twist.dot(WJ)
        c *= -inv_dt
        upper = np.minimum((q_max - q) * gain, v_max)
        lower = np.maximum((q_min - q) * gain, -v_max)
        v = daqp.solve(H, c, no_rows, upper, lower, sense)[0]
        q = integrate(model, q, v * dt_s)
        cycle_ns[k] = clock() - t0
        pin.framesForwardKinematics(model, data, q)  # outside the timer: the gap check
        gap = np.linalg.norm(data.oMf[frame].translation - loop.tool_positions[k])
        max_gap_m = max(max_gap_m, float(gap))
    return cycle_ns, max_gap_m


# ----------------------------------------------------------------------------- pink


@dataclass
class PinkRun:
    """Per-cycle ``solve_ik`` + update timings of one replay, and how well it tracked."""

    solver: str
    cycle_ns: np.ndarray
    failures: int
    max_tool_gap_m: float
    label: str


def run_pink(
    scenario: Scenario,
    loop: LoopRun,
    solver: str,
    label: str | None = None,
    solver_options: dict[str, Any] | None = None,
) -> PinkRun:
    """Replay predforce's target sequence through ``pink.solve_ik`` (see module docstring).

    A failed solve (pink raises) counts as a failure and leaves the configuration unchanged.
    """
    robot = load_robot(scenario.robot, base_pose=robot_base_pose(scenario))
    model = robot.model  # our own copy: pink adds attributes to the model it is given
    model.velocityLimit = robot.v_max.copy()
    controller = ArmController(robot)  # only to read predforce's weights
    dt_s = scenario.dt_s
    frame_task = pink.tasks.FrameTask(
        robot.tool_frame_name,
        position_cost=math.sqrt(controller.frame_task.position_weight),
        orientation_cost=math.sqrt(controller.frame_task.orientation_weight),
    )
    posture_task = pink.tasks.PostureTask(
        cost=math.sqrt(controller.posture_task.weight),
        gain=controller.posture_task.gain * dt_s,
    )
    posture_task.set_target(robot.q_home)
    tasks = [frame_task, posture_task]
    damping = controller.damping_task.weight
    configuration = pink.Configuration(model, model.createData(), loop.q_start)
    options = solver_options or {}
    cycles = len(loop.targets)
    cycle_ns = np.empty(cycles, dtype=np.int64)
    failures = 0
    max_gap_m = 0.0
    clock = time.perf_counter_ns
    name = label or solver
    for k in tqdm(range(cycles), desc=f"{robot.name} pink {name}", leave=False, mininterval=0.5):
        p_target, rotation_target = loop.targets[k]
        frame_task.set_target(pin.SE3(rotation_target, p_target))
        t0 = clock()
        try:
            v = pink.solve_ik(configuration, tasks, dt_s, solver=solver, damping=damping, **options)
            configuration.integrate_inplace(v, dt_s)
        except PinkError:
            failures += 1
        cycle_ns[k] = clock() - t0
        p_tool = configuration.get_transform_frame_to_world(robot.tool_frame_name).translation
        gap = float(np.linalg.norm(p_tool - loop.tool_positions[k]))
        max_gap_m = max(max_gap_m, gap)
    return PinkRun(solver, cycle_ns, failures, max_gap_m, name)


def pink_solver_candidates(requested: Sequence[str] | None) -> list[str]:
    """The qpsolvers back-ends to try with pink (all available, OSQP first)."""
    available = list(qpsolvers.available_solvers)
    names = [s for s in (requested or available) if s in available]
    return sorted(names, key=lambda s: (s != "osqp", s))


# ----------------------------------------------------------------------------- one robot


@dataclass
class RobotMeasurements:
    """Best-of-repeats measurements of one robot (the repeat with the lowest median wins)."""

    loops: dict[str, LoopRun]
    minimal_ns: np.ndarray
    minimal_gap_m: float
    sim_cycles_per_s: float
    sim_cycles: int
    pink_runs: list[PinkRun]
    parts_ns: dict[str, np.ndarray]
    notes: list[str]


def _faster(best: Any, candidate: Any) -> Any:
    """The run with the lower median cycle time (``best`` may be None)."""
    if best is None or _median_us(candidate.cycle_ns) < _median_us(best.cycle_ns):
        return candidate
    return best


def measure_robot(
    scenario: Scenario,
    cycles: int,
    repeats: int,
    pink_solvers: Sequence[str],
    breakdown: bool,
) -> RobotMeasurements:
    """Every measurement of one robot, ``repeats`` times, interleaved, best median kept.

    The loop is deterministic (seeded, noise-free scenario), so every repeat computes the same
    cycles; background load only ever adds time, so the lowest median is the least disturbed.
    The minimal cycle and pink replay the whole-arm run's targets.
    """
    loops: dict[str, LoopRun] = {}
    recorded: LoopRun | None = None
    minimal_ns: np.ndarray | None = None
    minimal_gap_m = float("nan")
    best_rate, sim_cycles = 0.0, 0
    pink_best: dict[str, PinkRun] = {}
    failed_pink: dict[str, str] = {}
    parts: dict[str, np.ndarray] = {}
    pink_jobs: list[tuple[str, str, dict[str, Any] | None]] = [(s, s, None) for s in pink_solvers]
    if "osqp" in pink_solvers:
        pink_jobs.append(("osqp", "osqp-tight", TIGHT_OSQP_OPTIONS))
    for _ in tqdm(range(repeats), desc=f"{scenario.robot} repeats", leave=False):
        for label, overrides in VARIANTS:
            record = label == "whole-arm" and recorded is None
            loop = run_closed_loop(scenario.with_overrides(**overrides), label, cycles, record)
            if record:
                recorded = loop
            loops[label] = _faster(loops.get(label), loop)
        assert recorded is not None
        run_ns, minimal_gap_m = run_minimal(scenario, recorded)
        if minimal_ns is None or _median_us(run_ns) < _median_us(minimal_ns):
            minimal_ns = run_ns
        rate, sim_cycles = sim_throughput(scenario, cycles)
        best_rate = max(best_rate, rate)
        if breakdown:
            run_parts = run_closed_loop(scenario, "breakdown", cycles, breakdown=True).parts_ns
            total = sum(float(np.mean(v)) for v in run_parts.values())
            if not parts or total < sum(float(np.mean(v)) for v in parts.values()):
                parts = run_parts
        for solver, label, options in pink_jobs:
            if label in failed_pink:
                continue
            try:
                run = run_pink(scenario, recorded, solver, label=label, solver_options=options)
            except Exception as error:  # a back-end that cannot take this problem: report it
                failed_pink[label] = f"{type(error).__name__}: {error}"
                continue
            pink_best[label] = _faster(pink_best.get(label), run)
    assert minimal_ns is not None
    notes = [f"pink {label}: failed ({reason})" for label, reason in failed_pink.items()]
    notes += [
        f"predforce {label}: {loop.qp_failures} failed QP solves"
        for label, loop in loops.items()
        if loop.qp_failures
    ]
    return RobotMeasurements(
        loops=loops,
        minimal_ns=minimal_ns,
        minimal_gap_m=minimal_gap_m,
        sim_cycles_per_s=best_rate,
        sim_cycles=sim_cycles,
        pink_runs=[pink_best[label] for _, label, _ in pink_jobs if label in pink_best],
        parts_ns=parts,
        notes=notes,
    )


# ----------------------------------------------------------------------------- report


def breakdown_table(robot: str, parts_ns: dict[str, np.ndarray]) -> list[str]:
    """Markdown table of the per-part medians and means of one breakdown run."""
    total_mean = sum(float(np.mean(v)) for v in parts_ns.values())
    lines = [
        f"### Where the time goes: {robot}, whole-arm cycle (separate run, per-part timers)",
        "",
        "| part | median us | mean us | share of mean |",
        "|---|---|---|---|",
    ]
    for name, values in parts_ns.items():
        mean_us = float(np.mean(values)) * 1e-3
        lines.append(
            f"| {BREAKDOWN_LABELS[name]} | {_median_us(values):.1f} | {mean_us:.1f} | "
            f"{100.0 * float(np.mean(values)) / total_mean:.0f} % |"
        )
    lines.append(f"| **sum** | | {total_mean * 1e-3:.1f} | 100 % |")
    return lines


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument(
        "--cycles", type=int, default=5000, help="timed control cycles per run (default 5000)"
    )
    parser.add_argument(
        "--robots",
        nargs="+",
        choices=ROBOT_NAMES,
        default=list(ROBOT_NAMES),
        help="robots to benchmark (default: all)",
    )
    parser.add_argument(
        "--pink-solvers",
        nargs="+",
        default=None,
        help="qpsolvers back-ends to try with pink (default: every available one)",
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="repeat every measurement, keep the lowest median (default 3; noisy machines)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"smoke run: {QUICK_CYCLES} cycles per run, one repeat",
    )
    args = parser.parse_args(argv)
    if args.quick:
        args.cycles = QUICK_CYCLES
        args.repeats = 1
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {args.repeats}")
    if args.cycles < 2:
        parser.error(f"--cycles must be >= 2, got {args.cycles}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Run every measurement, print the tables and end with one JSON line."""
    args = parse_args(argv)
    print("# predforce controller benchmark")
    print()
    print(
        f"Scenario `{SCENARIO_NAME}` (robot overridden), {args.cycles} cycles per run, "
        f"{args.repeats} repeat(s) of every measurement interleaved; each figure is from the "
        "repeat with the lowest median (sim cycles/s: the highest rate)."
    )
    print()
    print("## Machine")
    print()
    print("\n".join(machine_lines()))
    print()
    if PINK_IMPORT_ERROR is not None:
        print(f"WARNING: {PINK_IMPORT_ERROR}", file=sys.stderr)
        print(f"> {PINK_IMPORT_ERROR}")
        print()
        pink_solvers: list[str] = []
    else:
        pink_solvers = pink_solver_candidates(args.pink_solvers)
        print(f"pink {pink.__version__}, qpsolvers available: {list(qpsolvers.available_solvers)}")
        print()

    base = load_scenario(SCENARIO_NAME)
    summary: dict[str, dict[str, float | None]] = {}
    rows: list[str] = []
    pink_rows: list[str] = []
    breakdown_lines: list[str] = []
    notes: list[str] = []
    breakdown_robot = "panda" if "panda" in args.robots else args.robots[0]
    for name in tqdm(args.robots, desc="robots", leave=False):
        scenario = base.with_overrides(robot=name)
        try:
            measured = measure_robot(
                scenario, args.cycles, args.repeats, pink_solvers, breakdown=name == breakdown_robot
            )
        except PredforceError as error:
            notes.append(f"- {name}: skipped ({error})")
            continue
        loops, pink_runs = measured.loops, measured.pink_runs
        rate_per_s, sim_cycles = measured.sim_cycles_per_s, measured.sim_cycles
        if measured.parts_ns:
            breakdown_lines = breakdown_table(name, measured.parts_ns)
        notes.extend(f"- {name} {note}" for note in measured.notes)
        ours = loops["whole-arm"].cycle_ns
        ours_med = _median_us(ours)
        box = loops["box"].cycle_ns
        minimal_med = _median_us(measured.minimal_ns)
        pink_osqp = next((r for r in pink_runs if r.label == "osqp"), None)
        plain = [r for r in pink_runs if r.label == r.solver]
        fastest = min(plain, key=lambda r: _median_us(r.cycle_ns)) if plain else None
        pink_osqp_med = _median_us(pink_osqp.cycle_ns) if pink_osqp else None
        fastest_med = _median_us(fastest.cycle_ns) if fastest else None
        over_pink = ours_med / fastest_med if fastest_med else None
        over_minimal = ours_med / minimal_med
        sim_over_cycle = 1e6 / rate_per_s / ours_med if rate_per_s > 0 else None
        rows.append(
            f"| {name} | {ours_med:.1f} / {_p99_us(ours):.1f} | "
            f"{_median_us(box):.1f} / {_p99_us(box):.1f} | "
            f"{minimal_med:.1f} / {_p99_us(measured.minimal_ns):.1f} | {_fmt(pink_osqp_med)} | "
            + (f"{fastest_med:.1f} ({fastest.solver}) | " if fastest else "n/a | ")
            + f"{_fmt(over_pink, 2)} | {over_minimal:.2f} | {rate_per_s:.0f} | "
            + f"{_fmt(sim_over_cycle, 2)} |"
        )
        pink_rows.append(
            f"| {name} | predforce minimal (daqp) | {minimal_med:.1f} | "
            f"{_p99_us(measured.minimal_ns):.1f} | {measured.minimal_gap_m * 1e6:.3g} | 0 |"
        )
        for run in pink_runs:
            pink_rows.append(
                f"| {name} | pink {run.label} | {_median_us(run.cycle_ns):.1f} | "
                f"{_p99_us(run.cycle_ns):.1f} | {run.max_tool_gap_m * 1e6:.3g} | {run.failures} |"
            )
        if sim_cycles < args.cycles:
            notes.append(f"- {name}: simulate() stopped on completion after {sim_cycles} cycles")
        summary[name] = {
            "cycle_us_median": _round(ours_med),
            "cycle_us_p99": _round(_p99_us(ours)),
            "pink_osqp_us_median": _round(pink_osqp_med),
            "pink_fastest_us_median": _round(fastest_med),
            "sim_cycles_per_s": _round(rate_per_s, 0),
            "box_cycle_us_median": _round(_median_us(box)),
            "box_cycle_us_p99": _round(_p99_us(box)),
            "minimal_cycle_us_median": _round(minimal_med),
            "cycle_over_pink_fastest": _round(over_pink, 3),
            "cycle_over_minimal": _round(over_minimal, 3),
            "sim_cycle_over_cycle": _round(sim_over_cycle, 3),
        }
        if measured.parts_ns:
            summary[name]["breakdown_us_mean"] = {  # type: ignore[assignment]
                part: _round(float(np.mean(values)) * 1e-3)
                for part, values in measured.parts_ns.items()
            }

    print("## Per-cycle controller time (median / p99, microseconds)")
    print()
    print(
        "| robot | whole-arm median/p99 us | box (no collision rows) median/p99 us | "
        "minimal median/p99 us | pink+osqp median us | pink+fastest (name) median us | "
        "whole-arm/pink_fastest | whole-arm/minimal | sim cycles/s | sim cycle/whole-arm |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print()
    print(
        "whole-arm: the public OnboardLoop.step (measurement guard, point filter, tangent "
        "estimator, rule, rate limits, supervisor, kinematics, collision distances and rows, "
        "acceleration and jerk limits, QP build and daqp solve) + integrate, as a scenario "
        "builds it; box: the same with `collision_avoidance: false`. minimal: hand-written "
        "kinematics + box QP + daqp + integrate on the same targets. pink: solve_ik + "
        "integrate_inplace (integrate + FK); pink+osqp uses qpsolvers' defaults. Targets: "
        "whole-arm/pink_fastest < 1, whole-arm/minimal <= 2, sim cycle/whole-arm <= 1.5. "
        "sim cycles/s is full simulate() (plant, link, ground station, clearance, logging); "
        "sim cycle/whole-arm is its cycle (1 / sim cycles/s) over the whole-arm median."
    )
    print()
    if pink_rows:
        print("## Replays of the whole-arm run's targets: minimal cycle and pink, every solver")
        print()
        print("| robot | cycle | median us | p99 us | max tool gap to whole-arm um | failures |")
        print("|---|---|---|---|---|---|")
        print("\n".join(pink_rows))
        print()
        print(
            "osqp-tight: OSQP with predforce's tolerances (eps_abs = eps_rel = 1e-10). The tool "
            "gap is the largest distance between the replay's and the whole-arm run's tool "
            "positions (both start from the same configuration and get the same targets)."
        )
        print()
    if breakdown_lines:
        print("\n".join(breakdown_lines))
        print()
        print(
            "Not in the cycle: the force FK after integrate (pin.framesForwardKinematics), the "
            "plant step, the delay lines and logging."
        )
        print()
    memory_robot = "panda" if "panda" in args.robots else args.robots[0]
    memory_s = QUICK_MEMORY_RUN_S if args.quick else MEMORY_RUN_S
    memory = peak_memory(memory_robot, memory_s)
    print(f"## Memory: {memory_s:g} s at 1 kHz with logging ({memory_robot})")
    print()
    print("| cycles | peak RSS after set-up MB | peak RSS of the run MB | log.csv MB |")
    print("|---|---|---|---|")
    print(
        f"| {memory['cycles']} | {memory['setup_peak_mb']:.0f} | {memory['run_peak_mb']:.0f} "
        f"| {memory['log_mb']:.1f} |"
    )
    print()
    summary.setdefault(memory_robot, {})["peak_rss_mb_logged_run"] = _round(
        memory["run_peak_mb"], 0
    )
    if notes:
        print("## Notes")
        print()
        print("\n".join(notes))
        print()
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
