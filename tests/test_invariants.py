"""The invariant checker: silent on a good run, and each invariant caught when broken.

A checker that never complains would make the fuzz tests vacuous: every invariant is
broken on purpose here, in a copy of a real log, in memory and in a run folder on disk.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from predforce.errors import ConfigError
from predforce.invariants import check_log, check_run_dir
from predforce.logschema import LogTable
from predforce.robots.arm import Robot
from predforce.runlog import log_columns
from predforce.scenario import load_scenario
from predforce.simulation import RunResult, simulate

SCENARIO = load_scenario("hinge-panel").with_overrides(duration_s=1.0)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[RunResult, Path]:
    folder = tmp_path_factory.mktemp("run")
    return simulate(SCENARIO, out_dir=folder), folder


def _column(name: str, nq: int = 7) -> int:
    return log_columns(nq).index(name) - 1  # numeric columns skip "mode"


def _broken(numeric: np.ndarray, how: str, robot: Robot) -> np.ndarray:
    bad = numeric.copy()
    k = 500
    if how == "finite":
        bad[k, _column("fy")] = math.nan
    elif how == "cycle_clock":
        bad = np.delete(bad, k, axis=0)  # a lost row
    elif how == "joint_limits":  # the joint nearest a limit drifts past it
        q = bad[:, _column("q0") : _column("q0") + robot.nq]
        margin = np.minimum(q[k] - robot.q_min, robot.q_max - q[k])
        j = int(np.argmin(margin))
        toward = 1.0 if robot.q_max[j] - q[k, j] < q[k, j] - robot.q_min[j] else -1.0
        # speeding up just within its acceleration limit to 0.9 v_max: only the limit breaks
        cycles = np.arange(len(bad) - k)
        speed = np.minimum(0.99 * robot.a_max[j] * SCENARIO.dt_s * cycles, 0.9 * robot.v_max[j])
        q[k:, j] += toward * np.cumsum(speed) * SCENARIO.dt_s
        assert ((q[:, j] < robot.q_min[j]) | (q[:, j] > robot.q_max[j])).any()  # it crosses
    elif how == "joint_speed":
        bad[k:, _column("q1")] += 0.01  # a 0.01 rad jump in one cycle: 10 rad/s
    elif how == "command_step":
        bad[k:, _column("cmd_x")] += 0.001  # 1 mm in one cycle, 4 x the rate limit
    elif how == "joint_acceleration":  # a 0.1 mm-rad blip: 0.1 rad/s, 100 rad/s^2
        bad[k, _column("q2")] += 1e-4
    elif how == "force_limit":
        bad[k : k + 400, _column("fx")] = 30.0  # 400 cycles above 20 N
    return bad


INVARIANTS = (
    "finite",
    "cycle_clock",
    "joint_limits",
    "joint_speed",
    "joint_acceleration",
    "command_step",
    "force_limit",
)


def test_a_good_run_keeps_every_invariant(run: tuple[RunResult, Path]) -> None:
    result, folder = run
    assert check_log(result.scenario, result.robot, result.log.table) == []
    cycles, violations = check_run_dir(folder)
    assert cycles == len(result.log) and violations == []


@pytest.mark.parametrize("how", INVARIANTS)
def test_each_broken_invariant_is_reported_where_it_breaks(
    run: tuple[RunResult, Path], how: str
) -> None:
    result, _ = run
    bad = _broken(result.log.numeric, how, result.robot)
    violations = check_log(result.scenario, result.robot, LogTable(result.log.columns, bad))
    # A joint that jumps in one cycle also jumps in speed from one cycle to the next.
    also = ["joint_acceleration"] if how == "joint_speed" else []
    assert [v.invariant for v in violations] == [how, *also]
    assert violations[0].cycle >= 500 - (how == "joint_speed")


@pytest.mark.parametrize("how", ["joint_limits", "command_step"])
def test_predforce_check_exits_1_on_a_tampered_log(
    run: tuple[RunResult, Path], tmp_path: Path, how: str
) -> None:
    result, folder = run
    (tmp_path / "scenario.json").write_text((folder / "scenario.json").read_text())
    bad = _broken(result.log.numeric, how, result.robot)
    columns = log_columns(result.robot.nq)
    with (tmp_path / "log.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for mode, row in zip(result.log.modes, bad, strict=True):
            writer.writerow([f"{row[0]:.10g}", mode, *(f"{v:.10g}" for v in row[1:])])
    done = subprocess.run(
        [sys.executable, "-m", "predforce.cli", "check", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 1
    assert f"{how}: first at cycle" in done.stdout


def test_a_folder_without_a_run_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"scenario\.json"):
        check_run_dir(tmp_path)
