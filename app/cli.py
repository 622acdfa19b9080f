"""The ``predforce`` command: a thin layer over the library."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from predforce.errors import PredforceError
from predforce.scenario import MODES, SOLVERS, builtin_scenario_names, load_scenario


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="predforce",
        description="Predictive-force control for constrained-trajectory work.",
    )
    commands = parser.add_subparsers(dest="command", required=True)

    run = commands.add_parser("run", help="run a scenario in closed-loop simulation")
    run.add_argument(
        "scenario",
        nargs="?",
        default=None,
        help="a scenario file (YAML/JSON) or a built-in name (default: hinge-panel)",
    )
    run.add_argument("--out", type=Path, default=Path("runs/latest"), help="output folder")
    run.add_argument("--mode", choices=MODES, help="override the scenario's mode")
    run.add_argument("--robot", help="override the robot (an example-robot-data name)")
    run.add_argument("--delay-s", type=float, help="override the one-way delay [s]")
    run.add_argument("--duration-s", type=float, help="override the simulated duration [s]")
    run.add_argument("--seed", type=int, help="override the random seed")
    run.add_argument("--solver", choices=SOLVERS, help="override the QP solver")
    run.add_argument("--noise-m", type=float, help="override the measurement noise [m]")
    run.add_argument("--no-plot", action="store_true", help="do not write plot.png")
    run.add_argument("--quiet", action="store_true", help="no progress bar")

    commands.add_parser("scenarios", help="list the built-in scenarios")
    return parser


def _cmd_scenarios() -> int:
    for name in builtin_scenario_names():
        scenario = load_scenario(name)
        print(f"{name:<22} {scenario.path['type']:<9} {scenario.robot:<6} {scenario.description}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from predforce.simulation import simulate
    from predforce.viz.plots import plot_run

    scenario = load_scenario(args.scenario).with_overrides(
        mode=args.mode,
        robot=args.robot,
        delay_s=args.delay_s,
        duration_s=args.duration_s,
        seed=args.seed,
        solver=args.solver,
        measurement_noise_m=args.noise_m,
    )
    total = round(scenario.duration_s / scenario.dt_s)
    with tqdm(total=total, unit="cycle", disable=args.quiet, leave=False) as bar:

        def progress(cycle: int, _total: int) -> None:
            bar.update(cycle - bar.n)

        result = simulate(scenario, out_dir=args.out, progress=progress)
    if not args.no_plot:
        log = result.log
        plot_run(
            result.true_path,
            log.column("t"),
            log.column("s"),
            log.numeric[:, 11:14],
            scenario.target_force_n,
            log.numeric[:, 2:5],
            args.out / "plot.png",
            title=f"{scenario.name}: {scenario.robot}, mode {scenario.mode}",
        )
    print(format_summary(result.metrics))
    print(f"wrote {args.out}/metrics.json, log.csv" + ("" if args.no_plot else ", plot.png"))
    return 0


def format_summary(metrics: dict) -> str:
    """A short two-column table of the headline metrics."""
    keys = (
        "scenario", "robot", "mode", "completed", "progress", "duration_s",
        "normal_force_ratio", "tangent_force_error_ratio", "normal_force_rms_n",
        "peak_force_n", "joint_limit_violations", "qp_failures", "cycles",
    )  # fmt: skip
    lines = [f"{'metric':<28} value", f"{'-' * 28} {'-' * 12}"]
    for key in keys:
        value = metrics.get(key)
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        lines.append(f"{key:<28} {text}")
    return "\n".join(lines)


def _terminate(signum: int, _frame: object) -> None:
    """SIGTERM ends a run like Ctrl-C does: the log is closed and metrics.json written."""
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``predforce`` console script."""
    args = _parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        if args.command == "scenarios":
            return _cmd_scenarios()
        return _cmd_run(args)
    except PredforceError as error:
        print(f"predforce: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("predforce: interrupted; log.csv and metrics.json were written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
