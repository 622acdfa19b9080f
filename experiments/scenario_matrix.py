"""Every built-in scenario in automatic mode on several robots: does each complete?

    python experiments/scenario_matrix.py [--robots panda ur5 ur10 xarm7] [--out DIR]

Prints a Markdown table (one row per scenario and robot) and writes it to DIR/table.md.
A scenario whose path is out of a robot's reach is reported as such, not skipped.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from _common import COLUMNS, markdown_table, run_quiet
from tqdm import tqdm

from predforce.errors import ConfigError
from predforce.scenario import builtin_scenario_names, load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["panda", "ur5"])
    parser.add_argument("--out", type=Path, default=Path("results/scenario_matrix"))
    args = parser.parse_args()
    names = [n for n in builtin_scenario_names() if load_scenario(n).mode == "auto"]
    jobs = [(name, robot) for name in names for robot in args.robots]
    rows = []
    for name, robot in tqdm(jobs, desc="runs", leave=False):
        scenario = load_scenario(name).with_overrides(robot=robot, supervised=False)
        try:
            metrics = run_quiet(scenario).metrics
        except ConfigError as error:
            rows.append([name, scenario.path["type"], robot, f"not run: {error.reason}"])
            continue
        rows.append([name, scenario.path["type"], robot, *(metrics[k] for k, _ in COLUMNS)])
    table = markdown_table(["scenario", "path", "robot", *(h for _, h in COLUMNS)], rows)
    print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(table + "\n")
    print(f"wrote {args.out}/table.md")


if __name__ == "__main__":
    main()
