"""Study 5, robots: every built-in task on every registered robot, in automatic mode.

Each built-in scenario (``hinge-panel-tilted`` too, run in ``auto``: its hinge is 3 deg
off the design, which the rule does not need to know) on each robot of the registry, at
the scenario's own placement. A path out of a robot's reach is reported as such. Prints
one table (rows: tasks; per robot: completed, normal_force_ratio, peak force) and writes
``table.md``/``table.csv`` and ``robots.png``. 28 runs; about 1 minute on 2 cores.

    python experiments/study_robots.py [--out results/study_robots] [--jobs 2]
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from _common import metric, run_grid, study_arguments, write_table

from predforce.robots.arm import ROBOT_NAMES
from predforce.scenario import builtin_scenario_names


def cell(record: Mapping[str, Any]) -> str:
    """'yes 0.0012 / 10.0 N', or why the run did not happen."""
    if record.get("status") != "ok":
        reason = str(record.get("error", ""))
        return "out of reach" if "out of reach" in reason else f"failed: {reason}"
    done = "yes" if metric(record, "completed") else "no"
    ratio, peak = metric(record, "normal_force_ratio"), metric(record, "peak_force_n")
    ratio_text = "n/a" if ratio is None else f"{ratio:.3g}"
    return f"{done}, {ratio_text}, {peak:.3g} N"


def main() -> None:
    args = study_arguments(__doc__.splitlines()[0], "study_robots").parse_args()
    names = builtin_scenario_names()
    results: dict[tuple[str, str], dict[str, Any]] = {}
    for name in names:
        spec = {
            "base": name,
            "overrides": {"mode": "auto", "supervised": False},
            "grid": {"robot": list(ROBOT_NAMES)},
        }
        for point, record in run_grid(spec, args.out / "sweeps" / name, args.jobs, args.resume):
            results[(name, point["robot"])] = record
    headers = ["task", *(f"{robot}: done, normal ratio, peak" for robot in ROBOT_NAMES)]
    rows = [[name, *(cell(results[(name, r)]) for r in ROBOT_NAMES)] for name in names]
    table = write_table(args.out, "table", headers, rows)
    print(table)
    plot(results, names, args.out / "robots.png")
    print(f"wrote {args.out}/table.md, table.csv, robots.png")


def plot(
    results: Mapping[tuple[str, str], dict[str, Any]], names: tuple[str, ...], path: Path
) -> None:
    """normal_force_ratio per task, one bar per robot (a missing bar: out of reach)."""
    fig, ax = plt.subplots(figsize=(11, 4), layout="constrained")
    width = 0.8 / len(ROBOT_NAMES)
    x = np.arange(len(names))
    for i, robot in enumerate(ROBOT_NAMES):
        ratios = [metric(results[(n, robot)], "normal_force_ratio") for n in names]
        heights = [np.nan if r is None else r for r in ratios]
        ax.bar(x + (i - (len(ROBOT_NAMES) - 1) / 2) * width, heights, width, label=robot)
    ax.set_xticks(x, names, rotation=20, ha="right")
    ax.set_yscale("log")
    ax.set_ylabel("normal force ratio")
    ax.set_title("auto mode, every task on every robot (no bar: out of reach)")
    ax.grid(alpha=0.3, axis="y", which="both")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
