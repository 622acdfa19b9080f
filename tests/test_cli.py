"""The CLI contract of docs/method.md 5.2/5.3: files, columns, keys, and metrics that recompute."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from predforce.build import build_paths
from predforce.cli import main
from predforce.metrics import METRIC_KEYS, compute_metrics
from predforce.robots.arm import load_robot
from predforce.runlog import BASE_COLUMNS, read_log_csv
from predforce.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]
POLYLINE = REPO / "experiments" / "scenarios" / "polyline-arc.yaml"


@pytest.fixture(scope="module")
def polyline_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("polyline")
    completed = subprocess.run(
        [sys.executable, "-m", "predforce.cli", "run", str(POLYLINE), "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert completed.returncode == 0, completed.stderr
    assert "normal_force_ratio" in completed.stdout
    return out


def test_outputs_exist(polyline_run: Path) -> None:
    for name in ("metrics.json", "log.csv", "plot.png"):
        assert (polyline_run / name).is_file(), name


def test_log_columns_follow_the_contract(polyline_run: Path) -> None:
    columns, values, modes = read_log_csv(polyline_run / "log.csv")
    nq = load_robot("panda").nq
    assert tuple(columns[: len(BASE_COLUMNS)]) == BASE_COLUMNS
    assert columns[len(BASE_COLUMNS) : len(BASE_COLUMNS) + nq] == [f"q{i}" for i in range(nq)]
    assert set(modes) == {"auto"}
    dt = np.diff(values["t"])
    np.testing.assert_allclose(dt, 0.001, atol=1e-9)  # one row per cycle, no gaps
    header_and_first = (polyline_run / "log.csv").read_text().splitlines()[1].split(",")
    assert len(header_and_first) == len(columns)


def test_force_column_is_stiffness_times_d(polyline_run: Path) -> None:
    _, v, _ = read_log_csv(polyline_run / "log.csv")
    for axis in "xyz":
        np.testing.assert_allclose(
            v[f"f{axis}"], 2000.0 * (v[f"pc_{axis}"] - v[f"pt_{axis}"]), atol=1e-5
        )


def test_metrics_recompute_from_the_log(polyline_run: Path) -> None:
    metrics = json.loads((polyline_run / "metrics.json").read_text())
    assert set(METRIC_KEYS) <= set(metrics)
    scenario = load_scenario(POLYLINE)
    _, true_path = build_paths(scenario)
    _, v, _ = read_log_csv(polyline_run / "log.csv")
    robot = load_robot("panda")
    q = np.column_stack([v[f"q{i}"] for i in range(robot.nq)])
    force = np.column_stack([v["fx"], v["fy"], v["fz"]])
    recomputed = compute_metrics(
        true_path, v["t"], v["s"], force, q, robot.q_min, robot.q_max, scenario.target_force_n
    )
    for key in METRIC_KEYS:
        if isinstance(recomputed[key], float):
            assert metrics[key] == pytest.approx(recomputed[key], rel=1e-6, abs=1e-9), key
        else:
            assert metrics[key] == recomputed[key], key


def test_polyline_run_completes_without_limit_violations(polyline_run: Path) -> None:
    metrics = json.loads((polyline_run / "metrics.json").read_text())
    assert metrics["completed"] is True
    assert metrics["joint_limit_violations"] == 0
    assert metrics["qp_failures"] == 0


def test_scenarios_command_lists_builtins(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in (
        "hinge-panel",
        "sliding-mast",
        "coilable-mast",
        "spline-track",
        "hinge-then-slide",
    ):
        assert name in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--robot", "r2d2"], "robot"),
        (["run", "no-such-scenario"], "scenario"),
        (["run", "--delay-s", "-1"], "delay_s"),
    ],
)
def test_bad_cli_input_is_a_clear_error(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*argv, "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


def test_terminated_run_leaves_a_readable_log_and_says_why(tmp_path: Path) -> None:
    import signal
    import time

    process = subprocess.Popen(
        [sys.executable, "-m", "predforce.cli", "run", "--out", str(tmp_path), "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 120
        log = tmp_path / "log.csv"
        while time.monotonic() < deadline:  # wait for the first flushed chunk of rows
            if log.is_file() and len(log.read_text().splitlines()) > 1000:
                break
            time.sleep(0.05)
        process.send_signal(signal.SIGTERM)
        _, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 130, err
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["interrupted"] is True
    assert "SIGTERM" in metrics["interrupt_reason"]
    _, values, _ = read_log_csv(log)
    assert len(values["t"]) == metrics["cycles"]
    assert metrics["cycles"] > 1000
    assert not any(np.isnan(v).any() for v in values.values())
