"""The commands around a run folder: ``predforce plot`` and ``predforce compare``.

Their figures and table are :mod:`predforce.viz.run_report` and
:mod:`predforce.viz.run_compare`; this module adds their options to the CLI and runs them.
A folder that is not a run folder (no ``log.csv``) is a :class:`~predforce.errors.ConfigError`,
which the CLI prints as one line with exit status 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from predforce.errors import ConfigError


def add_plot_parser(commands: argparse._SubParsersAction) -> None:
    """``predforce plot RUN_DIR [--out FILE]``."""
    plot = commands.add_parser(
        "plot",
        help="write the standard figures of a run folder (forces, progress, joints) to a PNG",
    )
    plot.add_argument("run_dir", type=Path, help="a folder written by predforce run")
    plot.add_argument("--out", type=Path, help="the PNG to write (default: RUN_DIR/report.png)")


def add_compare_parser(commands: argparse._SubParsersAction) -> None:
    """``predforce compare RUN_A RUN_B ... [--out FILE]``."""
    compare = commands.add_parser(
        "compare", help="print the metrics of run folders side by side and overlay their plots"
    )
    compare.add_argument("run_dirs", type=Path, nargs="+", help="folders written by predforce run")
    compare.add_argument(
        "--out", type=Path, default=Path("compare.png"), help="the PNG to write (compare.png)"
    )


def _check_png(path: Path, option: str) -> None:
    from predforce.cli import _check_out_file

    _check_out_file(path, option)
    if path.suffix.lower() != ".png":
        raise ConfigError(option, str(path), "must be a .png file")


def cmd_plot(args: argparse.Namespace) -> int:
    """Run ``predforce plot``."""
    from predforce.viz.run_report import REPORT_FILE, write_run_report

    out = args.out if args.out is not None else args.run_dir / REPORT_FILE
    _check_png(out, "--out")
    print(f"wrote {write_run_report(args.run_dir, out)}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """Run ``predforce compare``."""
    from predforce.viz.run_compare import compare_table, read_runs, write_compare

    _check_png(args.out, "--out")
    runs = read_runs(args.run_dirs)
    print(compare_table(runs))
    print(f"wrote {write_compare(runs, args.out)}")
    return 0
