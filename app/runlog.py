"""The per-cycle run log (METHOD.md 5.2): kept in memory and streamed to log.csv in chunks."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import TextIO

import numpy as np

BASE_COLUMNS = (
    "t", "mode", "s",
    "pt_x", "pt_y", "pt_z",
    "pc_x", "pc_y", "pc_z",
    "pd_x", "pd_y", "pd_z",
    "fx", "fy", "fz",
)  # fmt: skip
EXTRA_COLUMNS = (
    "tan_x", "tan_y", "tan_z",
    "tangent_valid", "qp_ok", "latched",
    "torque_x", "torque_y", "torque_z",
)  # fmt: skip
ASSIST_COLUMNS = (
    "t_meas", "dm_x", "dm_y", "dm_z",
    "cue_cancel_x", "cue_cancel_y", "cue_cancel_z", "cue_cancel_ok",
    "cue_drive_x", "cue_drive_y", "cue_drive_z", "cue_drive_amount", "cue_drive_ok",
    "cue_torque_x", "cue_torque_y", "cue_torque_z", "cue_torque_ok",
    "defl_x", "defl_y", "defl_z", "defl_rx", "defl_ry", "defl_rz", "device_ok",
)  # fmt: skip
"""The assist (predforce.control.assist), after the extras: ``t_meas`` and ``dm_*`` are the
telemetry time and D paired with the Pc in force then [m]; ``cue_cancel_*`` the cancel
motion and ``cue_torque_*`` the torque-cancel rotation in the device frame; ``cue_drive_*``
the drive direction (unit, device frame) and its signed amount [m]; ``*_ok`` the satisfied
flags; ``defl_*`` the device deflections; ``device_ok`` 0 on a cycle with a device event."""


HYBRID_COLUMNS = ("switch_state", "handover", "sup_action", "sup_event")
"""Hybrid operation, after the assist: ``switch_state`` the command switch's state
(``predforce.control.switch.SwitchState``: 1 start, 2 carry, 3 discontinuity, 4 end,
5 operator, 6 safety; 0 outside hybrid mode), ``handover`` the weight of the incoming source
in a handover (1 when none), ``sup_action`` the supervisor's action (0 none, 1 relax,
2 hold, 3 stop) and ``sup_event`` the trigger that began this cycle (0 none, else
``predforce.control.supervisor.CAUSES.index(cause) + 1``)."""


def log_columns(nq: int) -> tuple[str, ...]:
    """Column names: the contract's columns, then q0..q{nq-1}, then predforce's extras."""
    return (
        BASE_COLUMNS
        + tuple(f"q{i}" for i in range(nq))
        + EXTRA_COLUMNS
        + ASSIST_COLUMNS
        + HYBRID_COLUMNS
    )


class RunLog:
    """Rows of numbers (every column but ``mode``) plus the mode of each row.

    Rows are stored in a growing array and, when a file is attached, written every
    ``flush_every`` rows and flushed, so an interrupted run leaves a readable log.
    Numbers are written with 10 significant digits.
    """

    def __init__(
        self, nq: int, path: Path | None = None, flush_every: int = 1000, capacity: int = 4096
    ) -> None:
        self.columns = log_columns(nq)
        self._numeric_width = len(self.columns) - 1
        self._data = np.empty((capacity, self._numeric_width))
        self._modes: list[str] = []
        self._written = 0
        self._flush_every = flush_every
        self._file: TextIO | None = None
        if path is not None:
            self._file = path.open("w", newline="")
            self._file.write(",".join(self.columns) + "\n")
            self._file.flush()
        self._row_format = "%.10g," + "%s," + ",".join(["%.10g"] * (self._numeric_width - 1))

    def __len__(self) -> int:
        return len(self._modes)

    def append(self, mode: str, values: np.ndarray) -> None:
        """Add one row: ``values`` holds every column but ``mode``, in column order."""
        row = len(self._modes)
        if row == self._data.shape[0]:
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        self._data[row] = values
        self._modes.append(mode)
        if self._file is not None and row + 1 - self._written >= self._flush_every:
            self.flush()

    def flush(self) -> None:
        """Write the rows not yet written and flush the file."""
        if self._file is None:
            return
        end = len(self._modes)
        lines = []
        for row in range(self._written, end):
            values = self._data[row]
            lines.append(self._row_format % (values[0], self._modes[row], *values[1:]))
        if lines:
            self._file.write("\n".join(lines) + "\n")
        self._file.flush()
        self._written = end

    def close(self) -> None:
        """Write what is left and close the file."""
        self.flush()
        if self._file is not None:
            self._file.close()
            self._file = None

    @property
    def numeric(self) -> np.ndarray:
        """(rows, columns - 1) array of every column but ``mode`` (a view)."""
        return self._data[: len(self._modes)]

    @property
    def modes(self) -> list[str]:
        """The ``mode`` column."""
        return self._modes

    def column(self, name: str) -> np.ndarray:
        """One numeric column by name."""
        index = self.columns.index(name)
        if index == 1:
            raise KeyError("'mode' is not numeric: use .modes")
        return self.numeric[:, index - 1 if index > 1 else 0]


def read_log_csv(path: Path) -> tuple[list[str], dict[str, np.ndarray], list[str]]:
    """Read a log.csv back: (columns, numeric columns by name, mode column)."""
    text = path.read_text()
    reader = csv.reader(io.StringIO(text))
    columns = next(reader)
    rows = [row for row in reader if row]
    modes = [row[1] for row in rows]
    numeric_names = [c for c in columns if c != "mode"]
    if rows:
        values = np.array([[float(v) for i, v in enumerate(row) if i != 1] for row in rows])
    else:
        values = np.empty((0, len(numeric_names)))
    return columns, {name: values[:, i] for i, name in enumerate(numeric_names)}, modes
