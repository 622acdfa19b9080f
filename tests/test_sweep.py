"""The sweep runner: grid expansion, stable ids, failed runs, resume after a kill, Dask.

Runs are short (1-3 s simulated, about 0.1-0.4 s of wall time each). The resume tests
start a real ``predforce sweep`` in its own process group, SIGKILL the group once some
runs are done, and run the same command again. The >= 200-run version is ``slow``.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from predforce import sweep as sweep_module
from predforce.cli import main
from predforce.errors import ConfigError
from predforce.sweep import (
    STATUS_FAILED,
    STATUS_OK,
    expand_grid,
    load_grid,
    read_record,
    record_path,
    run_sweep,
)

SHORT = {"duration_s": 1.0}
OUT_OF_REACH_M = [2.0, 0.0, 0.0]


def _grid(**grid: list[Any]) -> dict[str, Any]:
    return {"base": "hinge-panel", "overrides": SHORT, "grid": grid}


# ----------------------------------------------------------------------------- expansion


def test_product_union_and_seeds() -> None:
    spec = {
        "base": "hinge-panel",
        "grid": [
            {"mode": ["auto", "model-based"], "model_error.axis_tilt_deg": [0, 5, 10]},
            {"model_error.radius_error_ratio": [0.1, 0.2]},
        ],
        "seeds": 2,
    }
    sweep = expand_grid(spec)
    assert len(sweep.runs) == (2 * 3 + 2) * 2
    assert sweep.keys == (
        "mode",
        "model_error.axis_tilt_deg",
        "model_error.radius_error_ratio",
        "seed",
    )
    assert {run.point["seed"] for run in sweep.runs} == {0, 1}
    tilted = next(r for r in sweep.runs if r.point.get("model_error.axis_tilt_deg") == 10)
    assert tilted.scenario["model_error"]["axis_tilt_deg"] == 10.0
    assert tilted.scenario["mode"] == tilted.point["mode"]


def test_dotted_keys_reach_nested_fields() -> None:
    spec = {
        "base": "hinge-then-slide",
        "grid": {
            "path.stages.1.length_m": [0.05],
            "estimator_params.window_m": [0.03],
            "model_error.offset_m": [[0.0, 0.0, 0.01]],
        },
    }
    (run,) = expand_grid(spec).runs
    assert run.scenario["path"]["stages"][1]["length_m"] == 0.05
    assert run.scenario["estimator_params"] == {"window_m": 0.03}
    assert run.scenario["model_error"]["offset_m"] == [0.0, 0.0, 0.01]


def test_ids_are_stable_and_distinct(tmp_path: Path) -> None:
    spec = _grid(mode=["auto", "model-based"], target_force_n=[5.0, 10.0])
    reordered = _grid(target_force_n=[10.0, 5.0], mode=["model-based", "auto"])
    grid_file = tmp_path / "grid.json"
    grid_file.write_text(json.dumps(spec))
    ids = [run.run_id for run in expand_grid(spec).runs]
    assert len(set(ids)) == 4
    assert ids == [run.run_id for run in load_grid(grid_file).runs]
    assert sorted(ids) == sorted(run.run_id for run in expand_grid(reordered).runs)
    assert all(
        run_id.replace("-", "").replace("_", "").replace(".", "").isalnum() for run_id in ids
    )
    changed_base = {**spec, "overrides": {"duration_s": 2.0}}
    assert not set(ids) & {run.run_id for run in expand_grid(changed_base).runs}


def test_base_from_file_and_inline(tmp_path: Path) -> None:
    scenario = yaml.safe_load(
        (Path(__file__).parents[1] / "runner/scenarios/hinge-panel.yaml").read_text()
    )
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(scenario))
    (tmp_path / "grid.yaml").write_text(
        yaml.safe_dump({"base": "mine.yaml", "grid": {"seed": [3]}})
    )
    from_file = load_grid(tmp_path / "grid.yaml").runs[0]
    inline = expand_grid({"base": {**scenario, "name": "mine"}, "grid": {"seed": [3]}}).runs[0]
    assert from_file.run_id == inline.run_id
    assert from_file.scenario["seed"] == 3


@pytest.mark.parametrize(
    ("spec", "field", "words"),
    [
        (_grid(stifness_n_per_m=[1.0]), "grid.stifness_n_per_m", "unknown scenario field"),
        (_grid(**{"model_error.tilt": [1.0]}), "model_error.tilt", "unknown key"),
        (_grid(**{"mode.x": [1]}), "grid.mode.x", "no such nested field"),
        (_grid(**{"path.sweep": [10]}), "path.sweep", "unknown key for hinge"),
        (_grid(mode="auto"), "grid.mode", "non-empty list"),
        (_grid(mode=[]), "grid.mode", "non-empty list"),
        (_grid(stiffness_n_per_m=[100.0, -5.0]), "stiffness_n_per_m", "must be > 0"),
        (_grid(mode=["auto", "manual-ish"]), "mode", "valid values"),
        ({"base": "hinge-panel", "grid": {}, "runs": 3}, "runs", "unknown grid-file key"),
        ({"base": "no-such-scenario"}, "scenario", "not a built-in"),
        ({"grid": {"seed": [1]}, "seeds": 2}, "seeds", "not both"),
        ({"seeds": [1, -1]}, "seeds", "integers >= 0"),
        ({"grid": [3]}, "grid[0]", "mapping"),
        ([1, 2], "grid", "mapping"),
    ],
)
def test_bad_grids_are_config_errors(spec: Any, field: str, words: str) -> None:
    with pytest.raises(ConfigError) as caught:
        expand_grid(spec)
    assert caught.value.field == field
    assert words in str(caught.value)


def test_non_text_grid_file_is_a_config_error(tmp_path: Path) -> None:
    grid = tmp_path / "grid.yaml"
    grid.write_bytes(b"seeds: \xff\xfe\x00")
    with pytest.raises(ConfigError, match=r"not a UTF-8 text file \(byte 7\)") as caught:
        load_grid(grid)
    assert caught.value.field == "grid"
    grid.write_text("base: hinge-panel\nseeds: 2\n", encoding="utf-8")
    assert len(load_grid(grid).runs) == 2


def test_cli_reports_bad_grid(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    grid = tmp_path / "grid.yaml"
    grid.write_text(yaml.safe_dump(_grid(robbot=["ur5"])))
    assert main(["sweep", str(grid), "--out", str(tmp_path / "out")]) == 2
    assert "grid.robbot" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "missing.yaml"), "--out", str(tmp_path)]) == 2


# ----------------------------------------------------------------------------- running


def test_failed_runs_are_recorded_not_fatal(tmp_path: Path) -> None:
    spec = _grid(**{"model_error.offset_m": [[0.0, 0.0, 0.0], OUT_OF_REACH_M]})
    sweep = expand_grid(spec)
    outcome = run_sweep(sweep, tmp_path, jobs=2, progress=False)
    assert (outcome.ran, outcome.failed) == (2, 1)
    ok, failed = (read_record(tmp_path, run) for run in sweep.runs)
    assert ok is not None and ok["status"] == STATUS_OK
    assert ok["metrics"]["cycles"] == 1000
    assert 0.0 <= ok["metrics"]["tangent_error_deg_rms"] < 1.0
    assert failed is not None and failed["status"] == STATUS_FAILED
    assert "out of reach" in failed["error"] and failed["metrics"] is None
    rows = list(csv.DictReader(outcome.csv_path.open()))
    assert [row["status"] for row in rows] == [STATUS_OK, STATUS_FAILED]
    assert "out of reach" in rows[1]["error"]
    assert "2 runs: 1 ok, 1 failed" in outcome.md_path.read_text()


def test_bad_jobs_and_scheduler(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sweep_module, "SCHEDULER_TIMEOUT_S", 1.0)
    sweep = expand_grid(_grid(seed=[0]))
    with pytest.raises(ConfigError, match="jobs"):
        run_sweep(sweep, tmp_path, jobs=0, progress=False)
    with pytest.raises(ConfigError, match="cannot connect"):
        run_sweep(sweep, tmp_path / "d", scheduler="tcp://127.0.0.1:9", progress=False)


def _kill_and_resume(tmp_path: Path, spec: dict[str, Any], kill_after: int, jobs: int) -> None:
    """Start ``predforce sweep``, SIGKILL it after ``kill_after`` runs, resume, check."""
    grid, out = tmp_path / "grid.yaml", tmp_path / "out"
    grid.write_text(yaml.safe_dump(spec))
    sweep = load_grid(grid)
    total = len(sweep.runs)
    command = [sys.executable, "-m", "predforce.cli", "sweep", str(grid), "--out", str(out)]
    command += ["--jobs", str(jobs)]
    with (tmp_path / "first.log").open("w") as log:
        process = subprocess.Popen(command, stdout=log, stderr=log, start_new_session=True)
        try:
            deadline = time.monotonic() + 240
            while sum(read_record(out, r) is not None for r in sweep.runs) < kill_after:
                assert process.poll() is None, (tmp_path / "first.log").read_text()
                assert time.monotonic() < deadline, "the sweep made no progress"
                time.sleep(0.05)
        finally:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)
    finished = {
        r.run_id: record_path(out, r).stat().st_mtime_ns for r in sweep.runs if read_record(out, r)
    }
    assert kill_after <= len(finished) < total, "kill the sweep before it finishes"
    assert not (out / "results.csv").exists()

    second = subprocess.run(command, capture_output=True, text=True, timeout=300, check=False)
    assert second.returncode == 0, second.stderr
    assert (
        f"{total} runs, {len(finished)} already done, {total - len(finished)} to run"
        in second.stdout
    )
    for run_id, mtime_ns in finished.items():
        assert (out / "runs" / run_id / "metrics.json").stat().st_mtime_ns == mtime_ns
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [row["run_id"] for row in rows] == [r.run_id for r in sweep.runs]
    assert all(row["status"] == STATUS_OK for row in rows)


def test_resume_after_kill(tmp_path: Path) -> None:
    spec = {
        "base": "hinge-panel",
        "overrides": {"duration_s": 3.0},
        "grid": {"target_force_n": [6.0, 8.0, 10.0, 12.0]},
        "seeds": 3,
    }
    _kill_and_resume(tmp_path, spec, kill_after=3, jobs=1)


@pytest.mark.slow
def test_resume_after_kill_200_runs(tmp_path: Path) -> None:
    spec = {
        "base": "hinge-panel",
        "overrides": {"duration_s": 2.0},
        "grid": {
            "mode": ["auto", "model-based"],
            "model_error.axis_tilt_deg": [0.0, 2.5, 5.0, 7.5, 10.0],
            "measurement_noise_m": [0.0, 0.0005],
        },
        "seeds": 10,
    }
    _kill_and_resume(tmp_path, spec, kill_after=100, jobs=os.cpu_count() or 1)


def test_dask_local_cluster(tmp_path: Path) -> None:
    distributed = pytest.importorskip("dask.distributed")
    spec = _grid(**{"model_error.offset_m": [[0.0, 0.0, 0.0], OUT_OF_REACH_M]}, seed=[0, 1])
    sweep = expand_grid(spec)
    cluster = distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    )
    try:
        outcome = run_sweep(sweep, tmp_path, scheduler=cluster.scheduler_address, progress=False)
    finally:
        cluster.close(timeout=30)
    assert (outcome.ran, outcome.failed) == (4, 2)
    local = tmp_path / "local"
    run_sweep(sweep, local, jobs=1, progress=False)
    assert (tmp_path / "results.csv").read_text().count("\n") == 5
    for run in sweep.runs:
        on_dask, here = read_record(tmp_path, run), read_record(local, run)
        assert on_dask is not None and here is not None
        assert on_dask["status"] == here["status"]
        if here["metrics"]:
            assert on_dask["metrics"]["normal_force_ratio"] == here["metrics"]["normal_force_ratio"]
