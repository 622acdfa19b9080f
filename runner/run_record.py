"""The run folder's records beside log.csv: scenario.json, and metrics.json kept current.

``metrics.json`` is always a whole JSON record, replaced atomically (a temporary file, then
a rename). While the run goes it is a *provisional* record (``"checkpoint": true``), written
when the run starts and then at most every ``CHECKPOINT_EVERY_S`` of wall time from the rows
already in log.csv, that says the run was interrupted: it is what remains when the process
dies without a chance to write (SIGKILL, the OOM killer, a power cut of the process). The
end of the run, finished or interrupted by an exception, replaces it with the final record
(``"checkpoint": false``). ``scenario.json`` is written at the start, so a killed run still
says what it ran.

Both metrics records name the robot (``robot``) and the URDF file its model was parsed
from (``robot_urdf``; "" for a model built in Python): a name alone can mislead, since
example-robot-data 5.0 maps ``ur3`` to ``ur5_robot.urdf`` (a UR5; ``ur3_limited`` and
``ur3_gripper`` are real UR3s).
"""

from __future__ import annotations

import importlib.metadata
import json
import math
import os
import platform
import subprocess
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from predforce.robots.arm import robot_urdf
from predforce.runlog import RunLog
from predforce.scenario import Scenario, scenario_to_dict

CHECKPOINT_EVERY_S = 1.0
"""Least wall time between two provisional records [s]."""
CHECKPOINT_MAX_SHARE = 0.02
"""Wall time share the provisional records may take: on a long log, where one record costs
more than this share of ``CHECKPOINT_EVERY_S``, they are spaced further apart."""
NO_FINAL_RECORD = (
    "no final record: the process stopped before the run finished (killed?); "
    "last checkpoint at cycle {cycles}"
)
"""The ``interrupt_reason`` of a provisional record (``cycles``: rows logged by then)."""


def write_json_atomic(path: Path, payload: Mapping[str, Any]) -> None:
    """Write ``payload`` as JSON to ``path`` through a temporary file and a rename."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(payload, indent=2) + "\n")
    os.replace(tmp, path)


class RunRecord:
    """The records of one run in ``out_dir`` (created; scenario.json written at once).

    Args:
        out_dir: the run folder.
        scenario: the scenario being run.
        robot_name: the robot's name for the records (its URDF file is found from
            ``scenario.robot``).
        metrics: the docs/method.md 5.3 metrics of the rows of a log.
        stall: ``stall_reason`` and ``stalled_at_s`` of the rows of a log (a stall so far;
            None: both null).
        every_s: least wall time between two provisional records [s].
        clock: the wall clock [s].
    """

    def __init__(
        self,
        out_dir: Path,
        scenario: Scenario,
        robot_name: str,
        metrics: Callable[[RunLog], dict[str, Any]],
        every_s: float = CHECKPOINT_EVERY_S,
        clock: Callable[[], float] = time.monotonic,
        stall: Callable[[RunLog], dict[str, Any]] | None = None,
    ) -> None:
        out_dir.mkdir(parents=True, exist_ok=True)
        self.out_dir = out_dir
        self.log_path = out_dir / "log.csv"
        self.metrics_path = out_dir / "metrics.json"
        self._scenario = scenario
        self._robot_name = robot_name
        self.robot_urdf = robot_urdf(scenario.robot)
        self._metrics = metrics
        self._stall = stall
        self._every_s = every_s
        self._clock = clock
        self._next_s = -math.inf
        write_json_atomic(out_dir / "scenario.json", scenario_to_dict(scenario))
        write_json_atomic(out_dir / "provenance.json", provenance(scenario.solver))

    def checkpoint(self, log: RunLog) -> None:
        """Write the provisional record of ``log`` if one is due (the RunLog ``on_flush``)."""
        now = self._clock()
        if now < self._next_s:
            return
        write_json_atomic(self.metrics_path, self.provisional(log))
        cost_s = self._clock() - now
        self._next_s = now + max(self._every_s, cost_s / CHECKPOINT_MAX_SHARE)

    def provisional(self, log: RunLog) -> dict[str, Any]:
        """The record of a run that stops after the rows of ``log``: interrupted, checkpoint.

        The keys of the final record; those the log does not tell are null
        (``packets_lost``, ``wall_time_s``, ``loop_cycles_per_s``) or empty (``events``).
        """
        scenario = self._scenario
        cycles = len(log)
        record = self._metrics(log)
        record.update(
            {
                "mode": scenario.mode,
                "robot": self._robot_name,
                "robot_urdf": self.robot_urdf,
                "scenario": scenario.name,
                "cycles": cycles,
                "qp_failures": int(np.count_nonzero(log.column("qp_ok") == 0)),
                "interrupted": True,
                "interrupt_reason": NO_FINAL_RECORD.format(cycles=cycles),
                "wall_time_s": None,
                "loop_cycles_per_s": None,
                "operator": scenario.operator if scenario.mode in ("manual", "hybrid") else None,
                "packets_lost": None,
                "device_events": int(np.count_nonzero(log.column("device_ok") == 0)),
                "events": [],
                "stall_reason": None,
                "stalled_at_s": None,
                "checkpoint": True,
            }
        )
        if self._stall is not None:
            record.update(self._stall(log))
        return record

    def finish(self, metrics: Mapping[str, Any]) -> None:
        """Replace the provisional record with the final one (``"checkpoint": false``),
        with ``robot_urdf``."""
        record = {**metrics, "robot_urdf": self.robot_urdf, "checkpoint": False}
        write_json_atomic(self.metrics_path, record)


PROVENANCE_PACKAGES = (
    "predforce",
    "pin",
    "example-robot-data",
    "numpy",
    "osqp",
    "daqp",
    "quadprog",
    "qpsolvers",
)


def provenance(solver: str) -> dict[str, Any]:
    """What produced a run: package versions, the QP solver, Python, and the git commit of
    the source tree when predforce runs from a checkout (None otherwise)."""
    versions: dict[str, str | None] = {}
    for package in PROVENANCE_PACKAGES:
        try:
            versions[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            versions[package] = None
    return {
        "packages": versions,
        "solver": solver,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "git_commit": _git_commit(Path(__file__).resolve().parent),
    }


def _git_commit(folder: Path) -> str | None:
    """The commit checked out at ``folder`` (with ``+dirty`` for local changes), or None."""
    try:
        head = subprocess.run(
            ["git", "-C", str(folder), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=2.0,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(folder), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=2.0,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "") if head else None
