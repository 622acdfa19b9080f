"""Study 1, model error: predictive force vs model-based vs force accommodation.

On the hinged panel, the coilable mast and the spline track (Panda), the true path is the
designed one with one error at a time: hinge-axis tilt 0-10 deg, radius (or scale) error
5-20 %, position offset 1-5 cm (along (1, 1, 1)/sqrt 3). Each method runs on each case:

- ``auto``: the predictive-force rule, model-free (tangent from the measured points);
- ``model-based``: the command follows the designed path, pushed |Fd|/fp along it;
- ``force-accommodation``: a force vector sent once, along the designed start tangent.

The claim tested: the predictive-force rule's cross-path force (normal_force_ratio) stays
flat, <= 0.05, over the whole error range, while the model-based method's grows with the
error. Prints one table (the three methods side by side per path and error) and writes
``table.md``/``table.csv``, ``normal_force_ratio.png`` and ``peak_force.png`` into the
results folder. 117 runs through the sweep runner; about 5 minutes on 2 cores.

    python experiments/study_model_error.py [--out results/study_model_error] [--jobs 2]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from _common import metric, run_grid, study_arguments, write_table

SCENARIOS = ("hinge-panel", "coilable-mast", "spline-track")
METHODS = ("auto", "model-based", "force-accommodation")
SHORT = {"auto": "auto", "model-based": "model-based", "force-accommodation": "force-acc."}
TILTS_DEG = (0.0, 2.5, 5.0, 7.5, 10.0)
RADIUS_RATIOS = (0.05, 0.10, 0.15, 0.20)
OFFSETS_M = (0.01, 0.02, 0.03, 0.05)
#: (grid key, label, unit label, values; the zero-error case is the first tilt)
ERRORS: tuple[tuple[str, str, str, tuple[float, ...]], ...] = (
    ("model_error.axis_tilt_deg", "axis tilt", "deg", TILTS_DEG),
    ("model_error.radius_error_ratio", "radius error", "%", RADIUS_RATIOS),
    ("model_error.offset_m", "offset", "cm", OFFSETS_M),
)
CLAIM_RATIO = 0.05


def offset_vector(distance_m: float) -> list[float]:
    """An offset of ``distance_m`` along (1, 1, 1)/sqrt 3."""
    return [distance_m / math.sqrt(3.0)] * 3


def grid_spec(scenario: str) -> dict[str, Any]:
    """One error axis at a time, every method."""
    modes = list(METHODS)
    return {
        "base": scenario,
        "overrides": {"supervised": False},  # each method's own forces, without the net
        "grid": [
            {"mode": modes, "model_error.axis_tilt_deg": list(TILTS_DEG)},
            {"mode": modes, "model_error.radius_error_ratio": list(RADIUS_RATIOS)},
            {"mode": modes, "model_error.offset_m": [offset_vector(d) for d in OFFSETS_M]},
        ],
    }


def error_case(point: Mapping[str, Any]) -> tuple[str, float]:
    """(error key, size in the table's unit) of a grid point; the zero case is 'none'."""
    if "model_error.offset_m" in point:
        size = math.hypot(*point["model_error.offset_m"])
        return "model_error.offset_m", round(size, 4)
    if "model_error.radius_error_ratio" in point:
        return "model_error.radius_error_ratio", point["model_error.radius_error_ratio"]
    tilt = point["model_error.axis_tilt_deg"]
    return ("none", 0.0) if tilt == 0 else ("model_error.axis_tilt_deg", tilt)


def display_size(key: str, size: float) -> str:
    """The error size as the table shows it."""
    if key == "model_error.radius_error_ratio":
        return f"{100 * size:g} %"
    if key == "model_error.offset_m":
        return f"{100 * size:g} cm"
    if key == "model_error.axis_tilt_deg":
        return f"{size:g} deg"
    return "-"


def collect(
    out: Path, jobs: int | None, resume: bool
) -> dict[tuple[str, str, float, str], dict[str, Any]]:
    """Run every grid; records keyed by (scenario, error key, size, method)."""
    results = {}
    for scenario in SCENARIOS:
        for point, record in run_grid(grid_spec(scenario), out / "sweeps" / scenario, jobs, resume):
            key, size = error_case(point)
            results[(scenario, key, size, point["mode"])] = record
    return results


def table_rows(results: Mapping[tuple[str, str, float, str], dict[str, Any]]) -> list[list[Any]]:
    """One row per path and error: the methods side by side."""
    rows = []
    cases = [("none", 0.0)] + [(key, v) for key, _, _, values in ERRORS for v in values if v]
    labels = {key: label for key, label, _, _ in ERRORS} | {"none": "none"}
    for scenario in SCENARIOS:
        for key, value in cases:
            size = round(value, 4)
            records = [results[(scenario, key, size, method)] for method in METHODS]
            rows.append(
                [
                    scenario,
                    labels[key],
                    display_size(key, size),
                    *(metric(r, "normal_force_ratio") for r in records),
                    *(metric(r, "peak_force_n") for r in records),
                    "/".join(_done(r) for r in records),
                ]
            )
    return rows


def _done(record: Mapping[str, Any]) -> str:
    if record.get("status") != "ok":
        return "failed"
    return "yes" if metric(record, "completed") else "no"


def plot(
    results: Mapping[tuple[str, str, float, str], dict[str, Any]],
    key_metric: str,
    ylabel: str,
    path: Path,
    claim: float | None,
) -> None:
    """Rows: path types; columns: error kinds; one line per method."""
    fig, axes = plt.subplots(
        len(SCENARIOS), len(ERRORS), figsize=(12, 9), sharey=True, layout="constrained"
    )
    for i, scenario in enumerate(SCENARIOS):
        for j, (key, label, unit, values) in enumerate(ERRORS):
            ax = axes[i, j]
            sizes = [0.0] + [round(v, 4) for v in values if v]
            scale = {"%": 100.0, "cm": 100.0}.get(unit, 1.0)
            for method in METHODS:
                ys = [
                    metric(results[(scenario, key if s else "none", s, method)], key_metric)
                    for s in sizes
                ]
                xs = [scale * s for s, y in zip(sizes, ys, strict=True) if y is not None]
                ax.plot(xs, [y for y in ys if y is not None], "o-", ms=3, label=SHORT[method])
            if claim is not None:
                ax.axhline(claim, color="k", lw=0.8, ls=":", label=f"{claim:g}")
            ax.set_yscale("log")
            ax.grid(alpha=0.3, which="both")
            if i == len(SCENARIOS) - 1:
                ax.set_xlabel(f"{label} [{unit}]")
            if j == 0:
                ax.set_ylabel(f"{scenario}\n{ylabel}")
    axes[0, 0].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def claim_lines(rows: Sequence[Sequence[Any]]) -> list[str]:
    """Whether auto's normal_force_ratio stays <= 0.05 everywhere, and the worst cases."""
    auto = [(row[3], row[0], row[1], row[2]) for row in rows if row[3] is not None]
    worst = max(auto)
    model_based = max((row[4], row[0], row[1], row[2]) for row in rows if row[4] is not None)
    return [
        f"auto normal_force_ratio <= {CLAIM_RATIO}: "
        f"{'yes' if all(r[0] <= CLAIM_RATIO for r in auto) and len(auto) == len(rows) else 'no'}"
        f" (worst {worst[0]:.3g}: {worst[1]}, {worst[2]} {worst[3]})",
        f"model-based worst normal_force_ratio {model_based[0]:.3g}: "
        f"{model_based[1]}, {model_based[2]} {model_based[3]}",
    ]


def main() -> None:
    args = study_arguments(__doc__.splitlines()[0], "study_model_error").parse_args()
    results = collect(args.out, args.jobs, args.resume)
    rows = table_rows(results)
    headers = [
        "path",
        "error",
        "size",
        *(f"{SHORT[m]} normal ratio" for m in METHODS),
        *(f"{SHORT[m]} peak [N]" for m in METHODS),
        "completed (a/m/f)",
    ]
    table = write_table(args.out, "table", headers, rows)
    print(table)
    print()
    print("\n".join(claim_lines(rows)))
    plot(
        results,
        "normal_force_ratio",
        "normal force ratio",
        args.out / "normal_force_ratio.png",
        CLAIM_RATIO,
    )
    plot(results, "peak_force_n", "peak force [N]", args.out / "peak_force.png", None)
    print(f"wrote {args.out}/table.md, table.csv, normal_force_ratio.png, peak_force.png")


if __name__ == "__main__":
    main()
