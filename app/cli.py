"""The ``predforce`` command: a thin layer over the library."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from predforce.control.operators import OPERATOR_MODELS
from predforce.errors import PredforceError
from predforce.scenario import (
    MODES,
    OPERATORS,
    PLACEMENTS,
    SOLVERS,
    builtin_scenario_names,
    load_scenario,
)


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
    run.add_argument(
        "--operator", choices=OPERATORS, help="manual mode: simulated operator or input device"
    )
    run.add_argument(
        "--device-rotation-deg", type=float, help="view-device misalignment of the input [deg]"
    )
    run.add_argument(
        "--delay-compensation",
        choices=("on", "off"),
        help="pair Pt with the Pc in force and look ahead (default on)",
    )
    run.add_argument("--placement", choices=PLACEMENTS, help="where the automatic generator runs")
    run.add_argument("--no-plot", action="store_true", help="do not write plot.png")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--viz", action="store_true", help="stream the run to a meshcat page")
    run.add_argument("--host", default="127.0.0.1", help="address of the --viz page")
    run.add_argument("--port", type=int, help="port of the --viz page (default: first free)")
    run.add_argument("--realtime", action="store_true", help="with --viz: pace to the clock")
    run.add_argument("--html", type=Path, help="write an HTML replay of the run to this file")

    replay = commands.add_parser("replay", help="write an HTML replay of a run folder")
    replay.add_argument("run_dir", type=Path, help="a folder written by predforce run")
    replay.add_argument("--html", type=Path, required=True, help="the HTML file to write")

    commands.add_parser("scenarios", help="list the built-in scenarios")

    sweep = commands.add_parser(
        "sweep", help="run a grid of scenario overrides and seeds in parallel (resumable)"
    )
    sweep.add_argument("grid", type=Path, help="a grid file (YAML/JSON): base, grid, seeds")
    sweep.add_argument("--out", type=Path, required=True, help="output folder")
    sweep.add_argument("--jobs", type=int, help="local worker processes (default: all cores)")
    sweep.add_argument(
        "--scheduler", help="run on a dask.distributed cluster, e.g. tcp://10.0.0.5:8786"
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def _cmd_scenarios() -> int:
    for name in builtin_scenario_names():
        scenario = load_scenario(name)
        print(f"{name:<22} {scenario.path['type']:<9} {scenario.robot:<6} {scenario.description}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from predforce.sweep import load_grid, run_sweep

    sweep = load_grid(args.grid)

    def on_start(done: int, to_run: int) -> None:
        print(f"sweep: {len(sweep.runs)} runs, {done} already done, {to_run} to run", flush=True)

    try:
        outcome = run_sweep(
            sweep, args.out, args.jobs, args.scheduler, not args.quiet, on_start=on_start
        )
    except KeyboardInterrupt:
        print(
            f"predforce: interrupted; finished runs are kept in {args.out}/runs, "
            "run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    print(
        f"sweep: {len(outcome.records)} runs ({outcome.ran} ran now), {outcome.failed} failed; "
        f"wrote {outcome.csv_path}, {outcome.md_path}"
    )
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
        operator=args.operator,
        device_rotation_deg=args.device_rotation_deg,
        delay_compensation=None
        if args.delay_compensation is None
        else args.delay_compensation == "on",
        generator_placement=args.placement,
    )
    total = round(scenario.duration_s / scenario.dt_s)
    live = None
    if args.viz:
        from predforce.viz.live import LiveSession

        live = LiveSession(scenario, host=args.host, port=args.port, realtime=args.realtime)
        live.start()
        print(f"viewer: {live.web_url}", flush=True)
    try:
        # A person at the keyboard or pad drives in real time: no progress bar on the tty.
        person = scenario.mode == "manual" and scenario.operator not in OPERATOR_MODELS
        with tqdm(total=total, unit="cycle", disable=args.quiet or person, leave=False) as bar:

            def progress(cycle: int, _total: int) -> None:
                bar.update(cycle - bar.n)

            observer = live.observe if live is not None else None
            result = simulate(scenario, out_dir=args.out, progress=progress, observer=observer)
        if live is not None and sys.stdin.isatty():
            input(f"viewer still at {live.web_url}: press Enter to stop it ")
    finally:
        if live is not None:
            live.close()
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
    if args.html is not None:
        from predforce.viz.replay import write_replay

        print(f"wrote {write_replay(args.out, args.html)}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from predforce.viz.replay import write_replay

    print(f"wrote {write_replay(args.run_dir, args.html)}")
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
        if args.command == "replay":
            return _cmd_replay(args)
        if args.command == "sweep":
            return _cmd_sweep(args)
        return _cmd_run(args)
    except PredforceError as error:
        print(f"predforce: error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (e.g. `predforce scenarios | head`): not an error.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("predforce: interrupted; log.csv and metrics.json were written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
