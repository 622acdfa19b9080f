"""The same controller in the kinematic and the MuJoCo world, and fp / grasp stiffness.

Runs every built-in mechanism scenario in auto, manual (the simulated assisted operator)
and hybrid, in both worlds, and prints one Markdown table (normal_force_ratio, tangent
error, peak force, completion time); then the simulated cycles per second of each world,
measured in this run (medians over its runs). ``--study`` adds the hinged panel in the
MuJoCo world over the grasp stiffness fp and the grasp weld's time constant. ``--speed``
only times the default scenario (auto, 3 s) in the two worlds, interleaved, 5 repeats.

    python experiments/compare_worlds.py [--modes auto manual hybrid] [--study] [--speed]
                                         [--out results/compare_worlds]

With ``--out`` the printed tables are also written to ``OUT/table.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import statistics
import sys
from pathlib import Path

from _common import fmt, markdown_table, run_quiet
from tqdm import tqdm

from predforce.scenario import builtin_scenario_names, load_scenario

MECHANISMS = ("hinge", "slide", "screw", "compound")
WORLDS = ("kinematic", "mujoco")
COLUMNS = (
    ("normal_force_ratio", "normal ratio"),
    ("tangent_force_error_ratio", "tangent err ratio"),
    ("peak_force_n", "peak [N]"),
    ("duration_s", "time [s]"),
)


def mechanism_scenarios() -> list[str]:
    """The built-in scenarios whose path is a mechanism (the MuJoCo world's)."""
    return [n for n in builtin_scenario_names() if load_scenario(n).path["type"] in MECHANISMS]


def compare(modes: list[str]) -> None:
    """The worlds table and the speed line."""
    rows, speed = [], {world: [] for world in WORLDS}
    cases = [(n, m) for n in mechanism_scenarios() for m in modes]
    for name, mode in tqdm(cases, desc="runs", leave=False):
        cells = []
        for world in WORLDS:
            metrics = run_quiet(load_scenario(name).with_overrides(mode=mode, world=world)).metrics
            speed[world].append(metrics["loop_cycles_per_s"])
            done = metrics["completed"]
            cells.append([fmt(metrics[key]) if done or key != "duration_s" else "not done"
                          for key, _ in COLUMNS])  # fmt: skip
        rows.append([name, mode, *(f"{k} / {m}" for k, m in zip(*cells, strict=True))])
    headers = ["scenario", "mode", *(f"{h} (kin / mujoco)" for _, h in COLUMNS)]
    print(markdown_table(headers, rows))
    print()
    for world in WORLDS:
        median = statistics.median(speed[world])
        print(f"{world}: {median:.0f} simulated cycles/s, median of {len(speed[world])} runs"
              " (real time: 1000 cycles/s at dt_s = 0.001)")  # fmt: skip


def study() -> None:
    """fp and the grasp weld's time constant against the force quality (hinge-panel, auto)."""
    rows = []
    for fp in (1000.0, 2000.0, 4000.0):
        for grasp_s in (0.005, 0.01, 0.03):
            scenario = load_scenario("hinge-panel").with_overrides(
                world="mujoco", stiffness_n_per_m=fp, mujoco={"grasp_time_constant_s": grasp_s}
            )
            metrics = run_quiet(scenario).metrics
            rows.append([fmt(fp), fmt(grasp_s), fmt(metrics["completed"]),
                         *(fmt(metrics[key]) for key, _ in COLUMNS)])  # fmt: skip
    print(markdown_table(["fp [N/m]", "grasp time constant [s]", "done",
                          *(h for _, h in COLUMNS)], rows))  # fmt: skip


def speed(repeats: int = 5) -> None:
    """Simulated cycles per second of each world on the default scenario, interleaved."""
    rates: dict[str, list[float]] = {world: [] for world in WORLDS}
    for _ in range(repeats):
        for world in WORLDS:
            scenario = load_scenario("hinge-panel").with_overrides(world=world, duration_s=3.0)
            rates[world].append(run_quiet(scenario).metrics["loop_cycles_per_s"])
    for world in WORLDS:
        values = ", ".join(f"{r:.0f}" for r in rates[world])
        median = statistics.median(rates[world])
        print(f"{world}: median {median:.0f} simulated cycles/s ({values})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", nargs="+", default=["auto", "manual", "hybrid"])
    parser.add_argument("--study", action="store_true", help="add the fp / grasp study")
    parser.add_argument("--speed", action="store_true", help="only the speed of each world")
    parser.add_argument("--out", type=Path, help="also write the tables to OUT/table.md")
    args = parser.parse_args()
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        if args.speed:
            speed()
        else:
            compare(args.modes)
            if args.study:
                print()
                study()
    sys.stdout.write(text.getvalue())
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "table.md").write_text(text.getvalue())
        print(f"wrote {args.out}/table.md")


if __name__ == "__main__":
    main()
