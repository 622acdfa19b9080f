"""Shared helpers of the experiment scripts: run a scenario quietly, format tables."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from predforce.scenario import Scenario
from predforce.simulation import RunResult, simulate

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
