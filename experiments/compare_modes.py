"""The predictive-force rule against the two baselines on the default hinged panel.

Runs, on the default scenario (Panda, hinged truss panel, 90 deg):
  - auto (predictive force) with the exact hinge and with a 3 deg hinge-axis error,
  - model-based (program control along the designed path) with the 3 deg error,
  - force-accommodation (a force vector sent once along the initial tangent).
Prints a Markdown table and writes it with a plot of the force across the path over time.

    python experiments/compare_modes.py [--out results/compare_modes] [--robot panda]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from _common import COLUMNS, markdown_table, run_quiet
from tqdm import tqdm

from predforce.metrics import split_forces
from predforce.scenario import ModelError, load_scenario

CASES = (
    ("auto", 0.0),
    ("auto", 3.0),
    ("model-based", 0.0),
    ("model-based", 3.0),
    ("force-accommodation", 0.0),
)
STYLES = {"auto": "-", "model-based": "--", "force-accommodation": ":"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/compare_modes"))
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--scenario", default="hinge-panel")
    args = parser.parse_args()
    base = load_scenario(args.scenario).with_overrides(robot=args.robot, supervised=False)
    rows, runs = [], []
    for mode, tilt_deg in tqdm(CASES, desc="runs", leave=False):
        scenario = base.with_overrides(mode=mode, model_error=ModelError(axis_tilt_deg=tilt_deg))
        result = run_quiet(scenario)
        runs.append((mode, tilt_deg, result))
        rows.append([mode, tilt_deg, *(result.metrics[key] for key, _ in COLUMNS)])
    table = markdown_table(["mode", "axis tilt [deg]", *(h for _, h in COLUMNS)], rows)
    print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(table + "\n")

    fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
    for mode, tilt_deg, result in runs:
        log = result.log
        split = split_forces(result.true_path, log.column("s"), log.table.vector("f"))
        ax.plot(
            log.column("t"),
            split.normal_n,
            ls=STYLES[mode],
            label=f"{mode}, tilt {tilt_deg:g} deg",
        )
    ax.axhline(base.target_force_n, color="k", lw=0.8, ls=":", label="target force along path")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force across the path $F_n$ [N]")
    ax.set_title(f"{args.scenario} on {args.robot}: cross-path force by method")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(args.out / "normal_force.png", dpi=110)
    print(f"wrote {args.out}/table.md, normal_force.png")


if __name__ == "__main__":
    main()
