"""Study: collision avoidance on and off, and the damper's parameters.

Every built-in scenario (and ``experiments/scenarios/hinge-near-boom.yaml``) on one arm, run
with the QP's collision rows (the default) and without (``collision_avoidance: false``):
the smallest ``clearance_m`` of log.csv, normal_force_ratio, completion and collision
holds. With ``--sweep``, the damper's (d_i, d_s, xi) on the near-boom scenario too. Prints
Markdown tables; about 2 minutes per arm on 2 cores.

    python experiments/study_collision.py [--robot panda] [--sweep]
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from _common import markdown_table

from predforce.control.qp.collision import CollisionConstraint
from predforce.errors import ConfigError
from predforce.scenario import Scenario, builtin_scenario_names, load_scenario
from predforce.simulation import SimulatedSystem, simulate

NEAR_BOOM = Path(__file__).parent / "scenarios" / "hinge-near-boom.yaml"
KEYS = ("min_clearance_m", "normal_force_ratio", "completed", "collision_hold_cycles")
SWEEP = (
    (0.06, 0.01, 0.5),
    (0.05, 0.005, 0.5),
    (0.03, 0.005, 1.0),
    (0.04, 0.005, 1.0),  # the default
    (0.05, 0.005, 1.0),
    (0.1, 0.01, 1.0),
)


def metrics_of(
    scenario: Scenario, damper: tuple[float, float, float] | None = None
) -> dict[str, Any]:
    """The run's metrics; ``damper`` replaces the controller's (d_i, d_s, xi)."""

    def prepare(system: SimulatedSystem) -> None:
        arm = system.onboard.arm
        if damper is not None and arm.collision is not None:
            d_i, d_s, xi = damper
            arm.collision = CollisionConstraint(
                arm.robot,
                arm.collision.scene.obstacles,
                influence_distance_m=d_i,
                security_margin_m=d_s,
                gain_m_per_s=xi,
            )

    return simulate(scenario, prepare=prepare).metrics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--sweep", action="store_true", help="also sweep the damper")
    args = parser.parse_args()
    rows = []
    scenarios = [(name, load_scenario(name)) for name in builtin_scenario_names()]
    scenarios.append((NEAR_BOOM.stem, load_scenario(NEAR_BOOM)))
    for name, scenario in scenarios:
        try:
            on = metrics_of(scenario.with_overrides(robot=args.robot))
            off = metrics_of(scenario.with_overrides(robot=args.robot, collision_avoidance=False))
        except ConfigError as error:
            rows.append([name, f"not run: {error}", "", "", "", "", ""])
            continue
        ratio = (
            on["normal_force_ratio"] / off["normal_force_ratio"]
            if on["normal_force_ratio"] and off["normal_force_ratio"]
            else None
        )
        rows.append(
            [
                name,
                off["min_clearance_m"],
                on["min_clearance_m"],
                off["normal_force_ratio"],
                on["normal_force_ratio"],
                ratio,
                f"{off['completed']}/{on['completed']}",
                on["collision_hold_cycles"],
            ]
        )
    print(f"robot {args.robot}: clearance [m] and normal_force_ratio, collision rows off / on")
    print(
        markdown_table(
            [
                "scenario",
                "clearance off",
                "clearance on",
                "ratio off",
                "ratio on",
                "on/off",
                "completed off/on",
                "hold cycles",
            ],
            rows,
        )
    )
    if args.sweep:
        scenario = load_scenario(NEAR_BOOM).with_overrides(robot=args.robot)
        default = load_scenario(None).with_overrides(robot=args.robot)
        sweep_rows = []
        for damper in SWEEP:
            boom, base = metrics_of(scenario, damper), metrics_of(default, damper)
            sweep_rows.append(
                [
                    *damper,
                    *(boom[k] for k in KEYS),
                    base["normal_force_ratio"],
                    base["collision_hold_cycles"],
                ]
            )
        print("damper sweep: near-boom scenario, then the default hinge")
        print(
            markdown_table(
                [
                    "d_i [m]",
                    "d_s [m]",
                    "xi [m/s]",
                    "clearance",
                    "ratio",
                    "completed",
                    "holds",
                    "default ratio",
                    "default holds",
                ],
                sweep_rows,
            )
        )


if __name__ == "__main__":
    main()
