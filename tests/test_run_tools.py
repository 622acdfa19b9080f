"""The tools around a run folder: ``predforce plot``, ``predforce compare`` and the run
folders ``predforce sweep --keep-logs`` keeps (``check``, ``plot``, ``replay`` and
``compare`` work on them).

Runs are short (1-2 s simulated, about a second of wall time each).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from predforce.cli import main
from predforce.logschema import ACTION_LABELS, SWITCH_LABELS
from predforce.runlog import read_log_table
from predforce.scenario import load_scenario
from predforce.simulation import simulate
from predforce.viz.run_compare import COMPARE_METRICS, compare_figure, compare_table, read_runs
from predforce.viz.run_folder import read_run_folder, run_labels
from predforce.viz.run_report import run_report_figure

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """An auto run and a hybrid run, each in its own folder (as ``predforce run`` writes)."""
    root = tmp_path_factory.mktemp("runs")
    folders = {"auto": root / "auto", "hybrid": root / "hybrid"}
    simulate(load_scenario("hinge-panel").with_overrides(duration_s=1.5), out_dir=folders["auto"])
    hybrid = load_scenario("hinge-then-slide").with_overrides(mode="hybrid", duration_s=2.0)
    simulate(hybrid, out_dir=folders["hybrid"])
    return folders


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err


# ----------------------------------------------------------------------------- plot


def test_the_report_of_an_auto_run_has_four_panels_from_its_log(runs: dict[str, Path]) -> None:
    run = read_run_folder(runs["auto"])
    fig = run_report_figure(run)
    axes = fig.get_axes()
    assert len(axes) == 4
    along = axes[0].get_lines()[0]
    np.testing.assert_array_equal(along.get_ydata(), run.table["f_along"])
    target = [line for line in axes[0].get_lines() if "target" in str(line.get_label())]
    assert target and target[0].get_ydata()[0] == run.scenario.target_force_n
    progress = axes[1].get_lines()[0].get_ydata()
    assert progress[-1] == pytest.approx(100 * run.metrics["progress"], rel=1e-6)
    # One line per limited joint (the panda's 7), one per velocity dof, plus the limits.
    assert len(axes[2].get_lines()) == run.robot.nv + 2
    assert len(axes[3].get_lines()) == run.robot.nv + 2
    speeds = np.abs(np.vstack([line.get_ydata() for line in axes[3].get_lines()[: run.robot.nv]]))
    assert 0 < speeds.max() <= 100.0  # in % of each joint's limit
    assert "hinge-panel" in fig.get_suptitle()


def test_the_report_of_a_hybrid_run_adds_labelled_switch_and_supervisor_steps(
    runs: dict[str, Path],
) -> None:
    run = read_run_folder(runs["hybrid"])
    axes = run_report_figure(run).get_axes()
    assert len(axes) == 6
    switch, supervisor = axes[4], axes[5]
    assert [t.get_text() for t in switch.get_yticklabels()] == list(SWITCH_LABELS.values())
    assert [t.get_text() for t in supervisor.get_yticklabels()] == list(ACTION_LABELS.values())
    states = set(switch.get_lines()[0].get_ydata())
    assert len(states) >= 2  # the operator starts, the automation carries


def test_predforce_plot_writes_the_png(
    runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plot", str(runs["auto"])]) == 0
    default = runs["auto"] / "report.png"
    assert default.read_bytes()[:8] == PNG_MAGIC
    out = tmp_path / "figures" / "hybrid.png"
    assert main(["plot", str(runs["hybrid"]), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG_MAGIC
    assert f"wrote {out}" in capsys.readouterr().out


def test_a_run_that_never_moved_is_plotted_too(tmp_path: Path) -> None:
    """Friction above the target force: no working window, so no normal-force ratio."""
    folder = tmp_path / "stalled"
    stalled = load_scenario("hinge-panel").with_overrides(friction_n=12.0, duration_s=0.6)
    assert simulate(stalled, out_dir=folder).metrics["normal_force_ratio"] is None
    assert main(["plot", str(folder)]) == 0
    assert (
        "normal-force ratio n/a" in run_report_figure(read_run_folder(folder))._suptitle.get_text()
    )


# ----------------------------------------------------------------------------- compare


def test_predforce_compare_prints_each_runs_figures_and_overlays_them(
    runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "compare.png"
    assert main(["compare", str(runs["auto"]), str(runs["hybrid"]), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    lines = printed.splitlines()
    assert lines[0].startswith("| run | scenario | robot | mode | completed | progress")
    for name, folder in runs.items():
        metrics = json.loads((folder / "metrics.json").read_text())
        row = next(line for line in lines if line.startswith(f"| {name} |"))
        for key in ("normal_force_ratio", "tangent_force_error_ratio", "peak_force_n"):
            assert f" {metrics[key]:.4g} " in row, (key, row)
        assert f" {metrics['scenario']} " in row and f" {metrics['mode']} " in row
        assert metrics["completed"] is False  # short runs: the table says why
        assert lines[0].endswith(" why not completed |")
        assert row.endswith(f" {metrics['stall_reason'].replace('|', '/')} |")
    assert out.read_bytes()[:8] == PNG_MAGIC

    fig = compare_figure(read_runs([runs["auto"], runs["hybrid"]]))
    axes = fig.get_axes()
    assert len(axes) == 3
    for ax in axes:
        labels = [line.get_label() for line in ax.get_lines()]
        assert labels[:2] == ["auto", "hybrid"]
    colours = {line.get_color() for line in axes[0].get_lines()[:2]}
    assert len(colours) == 2
    assert [t.get_text() for t in axes[2].get_legend().get_texts()] == ["auto", "hybrid"]


def test_folders_of_the_same_name_are_told_apart(tmp_path: Path) -> None:
    assert run_labels([tmp_path / "a" / "run", tmp_path / "b" / "run"]) == ["a/run", "b/run"]
    assert run_labels([tmp_path / "x", tmp_path / "y"]) == ["x", "y"]


def test_a_table_without_metrics_says_so(runs: dict[str, Path], tmp_path: Path) -> None:
    bare = tmp_path / "bare"
    bare.mkdir()
    for name in ("log.csv", "scenario.json"):
        (bare / name).write_bytes((runs["auto"] / name).read_bytes())
    row = compare_table(read_runs([bare])).splitlines()[2]
    assert row.startswith("| bare | hinge-panel | panda | auto | n/a")
    assert row.count("n/a") == len(COMPARE_METRICS) - 3


# ----------------------------------------------------------------------------- errors


@pytest.mark.parametrize("command", ["plot", "compare"])
def test_a_folder_without_a_log_is_one_line_and_exit_status_2(
    command: str, runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    argv = [command, str(empty)] if command == "plot" else [command, str(runs["auto"]), str(empty)]
    argv += ["--out", str(tmp_path / "out.png")]
    assert main(argv) == 2
    line = _error_line(capsys)
    assert line.startswith("predforce: error: run_dir=") and "no log.csv" in line
    assert str(empty) in line
    assert not (tmp_path / "out.png").exists()


def test_other_bad_input_is_one_line_and_exit_status_2(
    runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plot", str(tmp_path / "missing")]) == 2
    assert "no such folder" in _error_line(capsys)
    assert main(["plot", str(runs["auto"]), "--out", str(tmp_path / "report.pdf")]) == 2
    assert "--out=" in _error_line(capsys)
    assert main(["compare", str(runs["auto"]), "--out", str(tmp_path)]) == 2
    assert "is a folder" in _error_line(capsys)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "log.csv").write_text("t,mode\n")
    assert main(["plot", str(broken)]) == 2
    assert "scenario.json" in _error_line(capsys)
    with pytest.raises(SystemExit) as exit_info:
        main(["compare"])
    assert exit_info.value.code == 2
    assert "run_dirs" in _error_line(capsys)


# ----------------------------------------------------------------------------- sweeps


def _kept_sweep(tmp_path: Path, spec: dict, *options: str) -> list[Path]:
    """Run the grid ``spec`` with ``predforce sweep --keep-logs [options]``; its run folders."""
    grid = tmp_path / "grid.yaml"
    grid.write_text(yaml.safe_dump(spec))
    out = tmp_path / "sweep"
    argv = ["sweep", str(grid), "--out", str(out), "--jobs", "1", "--quiet", "--keep-logs"]
    assert main([*argv, *options]) == 0
    return sorted((out / "runs").iterdir())


def _check_and_plot(folder: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`predforce check` finds every invariant holding and `plot` writes a PNG."""
    capsys.readouterr()
    assert main(["check", str(folder)]) == 0
    assert "every invariant holds" in capsys.readouterr().out
    assert main(["plot", str(folder)]) == 0
    assert (folder / "report.png").read_bytes()[:8] == PNG_MAGIC


def _replay(folder: Path, tmp_path: Path) -> None:
    """`predforce replay --html` writes an HTML page."""
    html = tmp_path / "replay.html"
    assert main(["replay", str(folder), "--html", str(html)]) == 0
    assert html.read_text().startswith("<!DOCTYPE html>")


def test_sweep_keep_logs_keeps_run_folders_that_check_and_plot_take(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = {"base": "hinge-panel", "overrides": {"duration_s": 0.5}, "grid": {"seed": [0, 1]}}
    folders = _kept_sweep(tmp_path, spec)
    assert len(folders) == 2
    for folder in folders:
        assert {"log.csv", "scenario.json", "metrics.json"} <= {p.name for p in folder.iterdir()}
        record = json.loads((folder / "metrics.json").read_text())
        assert record["status"] == "ok" and record["run_id"] == folder.name
        _check_and_plot(folder, capsys)
    _replay(folders[0], tmp_path)
    # The sweep's record holds the run's metrics: compare reads them from it.
    capsys.readouterr()
    assert main(["compare", *map(str, folders), "--out", str(tmp_path / "c.png")]) == 0
    table = capsys.readouterr().out
    for folder in folders:
        ratio = json.loads((folder / "metrics.json").read_text())["metrics"]["normal_force_ratio"]
        assert f"| {folder.name} | hinge-panel | panda | auto |" in table
        assert f" {ratio:.4g} " in table


def test_sweep_keeps_parquet_logs_that_check_plot_replay_and_compare_take(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = {"base": "hinge-then-slide", "overrides": {"duration_s": 0.5, "mode": "hybrid"}}
    (folder,) = _kept_sweep(tmp_path, spec, "--log-format", "parquet")
    names = {p.name for p in folder.iterdir()}
    assert "log.parquet" in names and "log.csv" not in names
    _check_and_plot(folder, capsys)
    _replay(folder, tmp_path)
    assert main(["compare", str(folder), "--out", str(tmp_path / "c.png")]) == 0


def test_a_parquet_log_holds_what_the_csv_log_holds(tmp_path: Path) -> None:
    """The same run in both formats: the same columns, modes and numbers (the CSV's 10
    digits; Parquet keeps every bit of the run's own rows)."""
    scenario = load_scenario("hinge-then-slide").with_overrides(mode="hybrid", duration_s=1.0)
    results = {
        f: simulate(scenario, out_dir=tmp_path / f, log_format=f) for f in ("csv", "parquet")
    }
    csv_table, csv_modes = read_log_table(tmp_path / "csv" / "log.csv")
    table, modes = read_log_table(tmp_path / "parquet" / "log.parquet")
    assert table.columns == csv_table.columns and modes == csv_modes
    assert len(set(modes)) > 1  # the hybrid run's sources, not one repeated label
    np.testing.assert_array_equal(table.numeric, results["parquet"].log.numeric)
    np.testing.assert_allclose(table.numeric, csv_table.numeric, rtol=1e-9, atol=1e-12)
    assert results["csv"].metrics["normal_force_ratio"] == pytest.approx(
        results["parquet"].metrics["normal_force_ratio"]
    )


def test_parquet_without_pyarrow_says_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow -> ImportError
    argv = ["run", "hinge-panel", "--out", str(tmp_path / "run"), "--quiet", "--no-plot"]
    assert main([*argv, "--log-format", "parquet"]) == 2
    line = _error_line(capsys)
    assert "log_format" in line and "pip install 'predforce[parquet]'" in line
    assert not (tmp_path / "run").exists()  # refused before the run folder is written
