"""Study 2, tangent estimators: curvature and measurement noise.

The three estimators (``displacement``, the patent's; ``window``, a line fit over a window;
``circle``, a circle fit) in automatic mode on hinge arcs of radius 0.1-2 m with
measurement noise 0-2 mm (per axis, Gaussian, 2 seeds). Every arc is 0.2 m long, so the
large radii fit in the Panda's reach: the arc starts at (0.45, 0.10, 0.35) heading -y,
about a vertical hinge axis on the +x side, and sweeps 0.2 m / r.

Reported per case (means over the seeds): the tangent angle error (RMS, over the working
window, between the logged estimated tangent ``tan_x/y/z`` and the true tangent) and the
normal_force_ratio; the winner (lowest normal_force_ratio) of each radius and noise.
Writes ``table.md``/``table.csv``, ``winners.md`` and ``estimators.png`` into the results
folder. 120 runs through the sweep runner; about 1.5 minutes on 2 cores.

    python experiments/study_estimators.py [--out results/study_estimators] [--jobs 2]
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from _common import fmt, markdown_table, metric, run_grid, study_arguments, write_table

from predforce.scenario import ESTIMATORS

RADII_M = (0.1, 0.2, 0.5, 1.0, 2.0)
NOISES_M = (0.0, 0.0005, 0.001, 0.002)
SEEDS = 2
ARC_LENGTH_M = 0.2
START_POINT = (0.45, 0.10, 0.35)


def hinge_path(radius_m: float) -> dict[str, Any]:
    """A 0.2 m arc of radius ``radius_m`` starting at START_POINT, heading -y."""
    x, y, z = START_POINT
    return {
        "type": "hinge",
        "axis_point": [x + radius_m, y, z],
        "axis_direction": [0.0, 0.0, 1.0],
        "start_point": list(START_POINT),
        "sweep_deg": math.degrees(ARC_LENGTH_M / radius_m),
    }


def grid_spec() -> dict[str, Any]:
    """Every estimator, radius and noise level; one grid block per radius."""
    return {
        "base": "hinge-panel",
        "overrides": {"duration_s": 15.0, "supervised": False},
        "grid": [
            {
                "path": [hinge_path(r)],
                "estimator": list(ESTIMATORS),
                "measurement_noise_m": list(NOISES_M),
            }
            for r in RADII_M
        ],
        "seeds": SEEDS,
    }


def radius_of(point: Mapping[str, Any]) -> float:
    """The radius of a grid point's hinge path [m]."""
    return round(point["path"]["axis_point"][0] - START_POINT[0], 6)


Results = dict[tuple[float, float, str], dict[str, float | None]]


def collect(out: Path, jobs: int | None, resume: bool) -> Results:
    """Means over the seeds, keyed by (radius, noise, estimator)."""
    groups: dict[tuple[float, float, str], list[dict[str, Any]]] = {}
    for point, record in run_grid(grid_spec(), out / "sweeps", jobs, resume):
        key = (radius_of(point), point["measurement_noise_m"], point["estimator"])
        groups.setdefault(key, []).append(record)
    results: Results = {}
    for key, records in groups.items():
        summary: dict[str, float | None] = {}
        for name in ("tangent_error_deg_rms", "normal_force_ratio", "completed"):
            values = [metric(r, name) for r in records]
            values = [float(v) for v in values if v is not None]
            summary[name] = float(np.mean(values)) if len(values) == len(records) else None
        results[key] = summary
    return results


def main() -> None:
    args = study_arguments(__doc__.splitlines()[0], "study_estimators").parse_args()
    results = collect(args.out, args.jobs, args.resume)
    rows, winners = [], []
    for radius in RADII_M:
        for noise in NOISES_M:
            cells = [results[(radius, noise, e)] for e in ESTIMATORS]
            ratios = {e: c["normal_force_ratio"] for e, c in zip(ESTIMATORS, cells, strict=True)}
            valid = {e: v for e, v in ratios.items() if v is not None}
            best = min(valid, key=valid.__getitem__) if valid else "none"
            rows.append(
                [
                    radius,
                    noise * 1e3,
                    *(c["tangent_error_deg_rms"] for c in cells),
                    *(c["normal_force_ratio"] for c in cells),
                    best,
                ]
            )
            winners.append((radius, noise, best))
    headers = [
        "radius [m]",
        "noise [mm]",
        *(f"{e} tangent err [deg]" for e in ESTIMATORS),
        *(f"{e} normal ratio" for e in ESTIMATORS),
        "lowest normal ratio",
    ]
    table = write_table(args.out, "table", headers, rows)
    print(table)
    winner_rows = [
        [
            f"{r:g}",
            *(next(w for rr, n, w in winners if rr == r and n == noise) for noise in NOISES_M),
        ]
        for r in RADII_M
    ]
    winner_table = markdown_table(
        ["radius [m] \\ noise [mm]", *(fmt(n * 1e3) for n in NOISES_M)], winner_rows
    )
    (args.out / "winners.md").write_text(winner_table + "\n")
    print()
    print("Lowest normal_force_ratio per case:")
    print(winner_table)
    plot(results, args.out / "estimators.png")
    print(f"wrote {args.out}/table.md, table.csv, winners.md, estimators.png")


def plot(results: Results, path: Path) -> None:
    """Tangent error and normal ratio vs noise, one panel per radius, a line per estimator."""
    fig, axes = plt.subplots(2, len(RADII_M), figsize=(14, 6), sharey="row", layout="constrained")
    noise_mm = [n * 1e3 for n in NOISES_M]
    for j, radius in enumerate(RADII_M):
        for estimator in ESTIMATORS:
            for i, name in enumerate(("tangent_error_deg_rms", "normal_force_ratio")):
                ys = [results[(radius, n, estimator)][name] for n in NOISES_M]
                ys_plot = [np.nan if y is None else y for y in ys]
                axes[i, j].plot(noise_mm, ys_plot, "o-", ms=3, label=estimator)
        axes[0, j].set_title(f"radius {radius:g} m")
        axes[1, j].set_xlabel("noise [mm]")
        for ax in axes[:, j]:
            ax.set_yscale("log")
            ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("tangent error RMS [deg]")
    axes[1, 0].set_ylabel("normal force ratio")
    axes[0, 0].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
