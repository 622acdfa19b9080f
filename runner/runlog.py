"""The per-cycle run log (METHOD.md 5.2): kept in memory and streamed to log.csv in chunks."""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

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


COMMAND_COLUMNS = ("cmd_x", "cmd_y", "cmd_z", "meas_reject", "stale_hold")
"""After the hybrid columns: ``cmd_*`` the arm's command this cycle [m] (the command
received over the uplink after the on-board rate limit and, in auto and manual, the
on-board supervisor; ``pc_*`` is where the arm's tool is), ``meas_reject`` why the measurement guard
rejected this cycle's sample (0 accepted, else
``predforce.control.measurement_guard.FAULT_REASONS.index(reason) + 1``, or
``len(FAULT_REASONS) + 1`` for a duplicate) and ``stale_hold`` 1 when the command is held
because the measurement is stale."""


def log_columns(nq: int) -> tuple[str, ...]:
    """Column names: the contract's columns, then q0..q{nq-1}, then predforce's extras."""
    return (
        BASE_COLUMNS
        + tuple(f"q{i}" for i in range(nq))
        + EXTRA_COLUMNS
        + ASSIST_COLUMNS
        + HYBRID_COLUMNS
        + COMMAND_COLUMNS
    )


class RowSlots:
    """Where each numeric column sits in a log row (every column but ``mode``), by name, so
    that writers and readers never count offsets."""

    def __init__(self, columns: tuple[str, ...]) -> None:
        numeric = [name for name in columns if name != "mode"]
        self._index = {name: i for i, name in enumerate(numeric)}

    def __getitem__(self, name: str) -> int:
        """The row index of column ``name``."""
        return self._index[name]

    def span(self, first: str, last: str) -> slice:
        """The row slice from column ``first`` to column ``last``, both included."""
        return slice(self._index[first], self._index[last] + 1)

    def vector(self, prefix: str) -> slice:
        """The slice of the 3-vector ``prefix_x, prefix_y, prefix_z`` (``f``: fx, fy, fz)."""
        sep = "" if prefix == "f" else "_"
        return self.span(f"{prefix}{sep}x", f"{prefix}{sep}z")


TIME_CHECK_EVERY = 32
"""Rows between looks at the clock for the time-based flush (keeps the loop cheap)."""


class RunLog:
    """Rows of numbers (every column but ``mode``) plus the mode of each row.

    Rows are stored in a growing array and, when a file is attached, streamed to it: a
    flush writes the rows not yet written when ``flush_every`` rows are pending or
    ``flush_interval_s`` of wall time has passed since the last flush (the clock is read
    every ``TIME_CHECK_EVERY`` rows). A flush writes whole lines only, in one unbuffered
    write of the whole chunk, so a killed process (even SIGKILL) leaves a readable log that
    ends with a complete row and lacks at most the last ~``flush_interval_s`` of rows. (Only
    a SIGKILL that lands inside that write, a window of some microseconds per flush, can cut
    it short, as Linux stops a killed write between pages: :func:`read_log_csv` then leaves
    out the unterminated last line.)
    ``on_flush(log)`` is called after each write to the file (the header's included), e.g.
    to checkpoint a record of the rows written so far; :meth:`close` does not call it.
    Numbers are written with 10 significant digits.
    """

    def __init__(
        self,
        nq: int,
        path: Path | None = None,
        flush_every: int = 1000,
        capacity: int = 4096,
        flush_interval_s: float = 0.05,
        on_flush: Callable[[RunLog], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.columns = log_columns(nq)
        self.slots = RowSlots(self.columns)
        self._numeric_width = len(self.columns) - 1
        self._data = np.empty((capacity, self._numeric_width))
        self._modes: list[str] = []
        self._flush_every = flush_every
        self._flush_interval_s = flush_interval_s
        self._on_flush = on_flush
        self._clock = clock
        self._row_format = "%.10g," + "%s," + ",".join(["%.10g"] * (self._numeric_width - 1))
        # (rows in the file, bytes in the file, chunk being written: (end row, bytes) or
        # None), replaced in one assignment so that an exception (Ctrl-C) at any point of
        # a write leaves a state from which the next write neither loses nor repeats rows.
        self._state: tuple[int, int, tuple[int, bytes] | None] = (0, 0, None)
        self._file: BinaryIO | None = None
        if path is not None:
            self._file = path.open("wb", buffering=0)
            self._write_all((",".join(self.columns) + "\n").encode(), 0)
            self._state = (0, self._file.tell(), None)
        self._flushed_at = clock()
        if self._file is not None and on_flush is not None:
            on_flush(self)

    def __len__(self) -> int:
        return len(self._modes)

    def append(self, mode: str, values: np.ndarray) -> None:
        """Add one row: ``values`` holds every column but ``mode``, in column order."""
        row = len(self._modes)
        if row == self._data.shape[0]:
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        self._data[row] = values
        self._modes.append(mode)
        if self._file is not None:
            pending = row + 1 - self._state[0]
            if pending >= self._flush_every or (
                pending % TIME_CHECK_EVERY == 0
                and self._clock() - self._flushed_at >= self._flush_interval_s
            ):
                self.flush()

    @property
    def rows_written(self) -> int:
        """Rows written to the file so far (all of them once closed; 0 without a file)."""
        return self._state[0]

    def flush(self) -> None:
        """Write the rows not yet written, then call ``on_flush`` if rows were written."""
        if self._write_pending() and self._on_flush is not None:
            self._on_flush(self)

    def close(self) -> None:
        """Write what is left and close the file."""
        if self._file is not None:
            self._write_pending()
            self._file.close()
            self._file = None

    def _write_pending(self) -> bool:
        """Write the rows not yet written as one chunk of whole lines; True if any."""
        self._flushed_at = self._clock()
        if self._file is None:
            return False
        wrote = False
        while True:
            written, offset, chunk = self._state
            if chunk is None:
                end = len(self._modes)
                if end == written:
                    return wrote
                lines = []
                for row in range(written, end):
                    values = self._data[row]
                    lines.append(self._row_format % (values[0], self._modes[row], *values[1:]))
                chunk = (end, ("\n".join(lines) + "\n").encode())
                self._state = (written, offset, chunk)
            end, data = chunk
            # After an interrupted write the file offset says how much of the chunk is in.
            self._write_all(data, self._file.tell() - offset)
            self._state = (end, offset + len(data), None)
            wrote = True

    def _write_all(self, data: bytes, done: int) -> None:
        """Write ``data[done:]`` (one write call unless the system writes short)."""
        assert self._file is not None
        view = memoryview(data)
        while done < len(data):
            done += self._file.write(view[done:])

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
    """Read a log.csv back: (columns, numeric columns by name, mode column).

    Only whole lines count: a last line without its newline (a write cut short) is left out.
    """
    text = path.read_text()
    text = text[: text.rfind("\n") + 1]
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
