"""Shared helpers of the experiment scripts: run a scenario or a grid, format tables."""

from __future__ import annotations

import argparse
import csv
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from predforce.scenario import Scenario
from predforce.simulation import RunResult, simulate
from predforce.sweep import expand_grid, run_sweep

COLUMNS = (
    ("completed", "done"),
    ("progress", "progress"),
    ("normal_force_ratio", "normal ratio"),
    ("tangent_force_error_ratio", "tangent err ratio"),
    ("peak_force_n", "peak [N]"),
    ("duration_s", "time [s]"),
    ("joint_limit_violations", "limit viol."),
    ("qp_failures", "QP fail"),
)


def run_quiet(scenario: Scenario) -> RunResult:
    """Run a scenario without files or progress output."""
    return simulate(scenario)


def fmt(value: Any) -> str:
    """A table cell: floats to 3 significant digits, None as 'n/a'."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub Markdown table."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def run_grid(
    spec: Mapping[str, Any], folder: Path, jobs: int | None, resume: bool
) -> list[tuple[Mapping[str, Any], dict[str, Any]]]:
    """Run a grid (see :mod:`predforce.sweep`) in ``folder``; (point, record) per run.

    Without ``resume`` the folder's earlier runs are deleted first, so every run is fresh.
    """
    if not resume and folder.exists():
        shutil.rmtree(folder)
    sweep = expand_grid(spec)
    outcome = run_sweep(sweep, folder, jobs=jobs)
    return [(run.point, record) for run, record in zip(sweep.runs, outcome.records, strict=True)]


def metric(record: Mapping[str, Any], key: str) -> Any:
    """A metric of a sweep record; None for a failed run."""
    return (record.get("metrics") or {}).get(key)


def write_table(
    out_dir: Path, name: str, headers: Sequence[str], rows: Sequence[Sequence[Any]]
) -> str:
    """Write ``name``.md and ``name``.csv into ``out_dir``; return the Markdown table."""
    out_dir.mkdir(parents=True, exist_ok=True)
    table = markdown_table(headers, rows)
    (out_dir / f"{name}.md").write_text(table + "\n")
    with (out_dir / f"{name}.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(headers)
        writer.writerows([["" if v is None else v for v in row] for row in rows])
    return table


def study_arguments(description: str, default_out: str) -> argparse.ArgumentParser:
    """The options every study shares: --out, --jobs, --resume."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=Path, default=Path("results") / default_out)
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (all cores)")
    parser.add_argument(
        "--resume", action="store_true", help="keep finished runs of an earlier invocation"
    )
    return parser
