"""Runs side by side (``predforce compare RUN_A RUN_B ...``): a Markdown table of their
metrics and one PNG of their forces and progress overlaid, one colour per run."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from predforce.viz.run_folder import RunFolder, read_run_folder, run_labels
from predforce.viz.run_report import line_style, progress_percent

#: (metrics.json key, column header) of the comparison table, in order.
COMPARE_METRICS = (
    ("scenario", "scenario"),
    ("robot", "robot"),
    ("mode", "mode"),
    ("completed", "completed"),
    ("progress", "progress"),
    ("duration_s", "duration [s]"),
    ("normal_force_ratio", "normal-force ratio"),
    ("tangent_force_error_ratio", "tangent-force error ratio"),
    ("peak_force_n", "peak force [N]"),
)
COMPARE_FILE = "compare.png"


def _cell(value: Any) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value).replace("|", "/")


def _run_metrics(run: RunFolder) -> Mapping[str, Any]:
    """metrics.json, with what the scenario says where metrics.json has nothing."""
    fallback = {"scenario": run.scenario.name, "robot": run.robot.name, "mode": run.scenario.mode}
    return {**fallback, **run.metrics}


def compare_table(runs: Sequence[RunFolder]) -> str:
    """A Markdown table: one row per run, one column per metric of :data:`COMPARE_METRICS`,
    and a last column with the ``stall_reason`` of the runs that did not complete (when any
    has one)."""
    stalled = any(run.metrics.get("stall_reason") for run in runs)
    header = ["run", *(title for _, title in COMPARE_METRICS)]
    header += ["why not completed"] if stalled else []
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for run in runs:
        metrics = _run_metrics(run)
        cells = [run.name, *(_cell(metrics.get(key)) for key, _ in COMPARE_METRICS)]
        if stalled:
            cells.append(_cell(metrics.get("stall_reason") or ""))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compare_figure(runs: Sequence[RunFolder]) -> Figure:
    """Three panels, one colour per run: force along the path, across it, and progress."""
    fig = Figure(figsize=(16.0, 4.8), layout="constrained")
    ax_along, ax_across, ax_progress = (fig.add_subplot(1, 3, i + 1) for i in range(3))
    for index, run in enumerate(runs):
        style = line_style(index)
        t = run.table["t"]
        ax_along.plot(t, run.table["f_along"], label=run.name, **style)
        ax_across.plot(t, run.table["f_across"], label=run.name, **style)
        ax_progress.plot(t, progress_percent(run), label=run.name, **style)
    targets = sorted({run.scenario.target_force_n for run in runs})
    for target in targets:
        ax_along.axhline(target, color="#000000", lw=0.8, ls=":")
    ax_along.set(
        ylabel="force [N]",
        title="force along the path (target " + ", ".join(f"{t:g}" for t in targets) + " N)",
    )
    ax_across.set(ylabel="force [N]", title="force across the path")
    ax_progress.set(ylabel="progress s / L [%]", title="progress")
    for ax in (ax_along, ax_across, ax_progress):
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    ax_progress.legend(loc="best", fontsize=8)
    return fig


def read_runs(run_dirs: Sequence[str | Path]) -> list[RunFolder]:
    """Read every folder, labelled by its name (with parents where names repeat).

    Raises:
        ConfigError: one of them is not a readable run folder.
    """
    return [
        read_run_folder(run_dir, name)
        for run_dir, name in zip(run_dirs, run_labels(run_dirs), strict=True)
    ]


def write_compare(runs: Sequence[RunFolder], out_file: str | Path) -> Path:
    """Write :func:`compare_figure` of ``runs`` to ``out_file`` (PNG)."""
    out = Path(out_file)
    out.parent.mkdir(parents=True, exist_ok=True)
    compare_figure(runs).savefig(out, dpi=100)
    return out
