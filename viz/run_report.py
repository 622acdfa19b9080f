"""The standard figures of a run folder, in one PNG (``predforce plot RUN_DIR``).

Panels: the force along and across the true path with the target; progress ``s / L``; each
joint's position within its limits; each joint's speed (consecutive ``q`` over ``dt_s``)
against its limit; and, for manual and hybrid runs, the supervisor's actions (and for hybrid
runs the command switch's states) as labelled step plots. Everything is read from the folder
(``log.csv``, ``scenario.json``, ``metrics.json``): the robot's limits come from the
scenario's ``robot`` field.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from predforce.logschema import ACTION_LABELS, SWITCH_LABELS
from predforce.viz.plots import ACROSS_COLOUR, ALONG_COLOUR, PATH_COLOUR, TARGET_COLOUR
from predforce.viz.run_folder import RunFolder, read_run_folder

#: Okabe-Ito, ordered for lines on white (yellow last): safe for colour-vision deficiencies.
PALETTE = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#000000", "#F0E442")
LINE_STYLES = ("-", "--", ":", "-.")
REPORT_FILE = "report.png"


def line_style(index: int) -> dict[str, Any]:
    """Colour and dash of line ``index``: the palette, then the same colours dashed."""
    return {
        "color": PALETTE[index % len(PALETTE)],
        "ls": LINE_STYLES[(index // len(PALETTE)) % len(LINE_STYLES)],
    }


def progress_percent(run: RunFolder) -> np.ndarray:
    """``100 s / L`` of every cycle (L: the true path's length)."""
    return 100.0 * run.table["s"] / run.true_path.length_m


def _force_panel(ax: Axes, run: RunFolder) -> None:
    t = run.table["t"]
    ax.plot(t, run.table["f_along"], color=ALONG_COLOUR, label="along the path")
    ax.plot(t, run.table["f_across"], color=ACROSS_COLOUR, ls="--", label="across the path")
    target = run.scenario.target_force_n
    ax.axhline(target, color=TARGET_COLOUR, lw=0.8, ls=":", label=f"target {target:g} N")
    ax.set(xlabel="time [s]", ylabel="force [N]", title="force on the true path")
    ax.legend(loc="best", fontsize=8)


def _progress_panel(ax: Axes, run: RunFolder) -> None:
    ax.plot(run.table["t"], progress_percent(run), color=PATH_COLOUR)
    ax.axhline(99.0, color=TARGET_COLOUR, lw=0.8, ls=":", label="done (99 %)")
    ax.set(
        xlabel="time [s]",
        ylabel="progress s / L [%]",
        title=f"progress (L = {run.true_path.length_m:.3f} m)",
    )
    ax.legend(loc="lower right", fontsize=8)


def _joint_panel(ax: Axes, run: RunFolder) -> None:
    robot = run.robot
    position = robot.dof_positions(run.table.joints)
    low, high = robot.dof_q_min, robot.dof_q_max
    limited = np.isfinite(low) & np.isfinite(high) & (high > low)
    t = run.table["t"]
    for dof in np.flatnonzero(limited):
        share = 100.0 * (position[:, dof] - low[dof]) / (high[dof] - low[dof])
        ax.plot(t, share, lw=1.2, label=robot.joint_names[dof], **line_style(int(dof)))
    for limit in (0.0, 100.0):
        ax.axhline(limit, color=TARGET_COLOUR, lw=1.0)
    free = [robot.joint_names[d] for d in np.flatnonzero(~limited)]
    note = f"; no limits: {', '.join(free)}" if free else ""
    ax.set(
        xlabel="time [s]",
        ylabel="position in range [%]",
        title=f"joints: 0 % = lower limit, 100 % = upper{note}",
        ylim=(-5.0, 105.0),
    )
    ax.legend(loc="best", fontsize=7, ncol=2)


def _speed_panel(ax: Axes, run: RunFolder) -> None:
    robot = run.robot
    t = run.table["t"]
    dt = np.diff(t)
    speed = robot.dof_steps(run.table.joints) / np.where(dt > 0, dt, np.nan)[:, None]
    share = 100.0 * speed / robot.v_max
    for dof in range(robot.nv):
        ax.plot(t[1:], share[:, dof], lw=1.0, label=robot.joint_names[dof], **line_style(dof))
    for limit in (-100.0, 100.0):
        ax.axhline(limit, color=TARGET_COLOUR, lw=1.0)
    peak = float(np.nanmax(np.abs(share))) if share.size else 0.0
    ax.set(
        xlabel="time [s]",
        ylabel="speed / limit [%]",
        title=f"joint speeds (colours as joints): limits ±100 %, peak {peak:.0f} %",
        ylim=(-110.0, 110.0),
    )


def _state_panel(
    ax: Axes, t: np.ndarray, codes: np.ndarray, labels: Mapping[int, str], title: str
) -> None:
    ax.step(t, codes, where="post", color=ALONG_COLOUR)
    ax.set_yticks(sorted(labels), [labels[code] for code in sorted(labels)])
    ax.set_ylim(min(labels) - 0.5, max(labels) + 0.5)
    ax.set(xlabel="time [s]", title=title)


def _panel_count(run: RunFolder) -> int:
    return {"hybrid": 6, "manual": 5}.get(run.scenario.mode, 4)


def run_report_figure(run: RunFolder) -> Figure:
    """The report of ``run`` as a matplotlib figure (not drawn on any screen).

    Four panels (force, progress, joint positions, joint speeds); manual runs add the
    supervisor's actions, hybrid runs also the command switch's states.
    """
    count = _panel_count(run)
    columns = 2 if count == 4 else 3
    fig = Figure(figsize=(6.0 * columns, 8.0), layout="constrained")
    axes = [fig.add_subplot(2, columns, i + 1) for i in range(count)]
    _force_panel(axes[0], run)
    _progress_panel(axes[1], run)
    _joint_panel(axes[2], run)
    _speed_panel(axes[3], run)
    t = run.table["t"]
    if run.scenario.mode == "hybrid":
        _state_panel(axes[4], t, run.table["switch_state"], SWITCH_LABELS, "command switch")
    if run.scenario.mode in ("manual", "hybrid"):
        _state_panel(axes[-1], t, run.table["sup_action"], ACTION_LABELS, "supervisor action")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(report_title(run))
    return fig


def report_title(run: RunFolder) -> str:
    """``name: scenario, robot, mode`` and, when metrics.json has them, the headline figures."""
    scenario = run.scenario
    title = f"{run.name}: {scenario.name}, {run.robot.name}, mode {scenario.mode}"
    metrics = run.metrics
    if "normal_force_ratio" in metrics:
        done = "completed" if metrics.get("completed") else "not completed"
        ratio = metrics["normal_force_ratio"]  # None: the run never reached its working window
        title += (
            f" | {done}, progress {100 * float(metrics.get('progress') or 0):.0f} %,"
            f" normal-force ratio {'n/a' if ratio is None else f'{float(ratio):.3g}'},"
            f" peak {float(metrics.get('peak_force_n') or 0):.3g} N"
        )
    return title


def write_run_report(run_dir: str | Path, out_file: str | Path | None = None) -> Path:
    """Write the report PNG of the run in ``run_dir`` (default ``run_dir/report.png``).

    Raises:
        ConfigError: ``run_dir`` is not a readable run folder.
    """
    run = read_run_folder(run_dir)
    out = Path(out_file) if out_file is not None else run.path / REPORT_FILE
    out.parent.mkdir(parents=True, exist_ok=True)
    run_report_figure(run).savefig(out, dpi=100)
    return out
