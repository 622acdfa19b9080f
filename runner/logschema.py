"""The schema of a run's log: named column blocks, their units, and the labels of coded
state columns; and a table that reads a log by column name.

The writer (:class:`predforce.runlog.RunLog`), the reader (:func:`predforce.runlog.read_log_csv`),
``predforce check``, the replay and the experiments all go through these names, never
through positional offsets. The first blocks are the contract (docs/method.md 5.2): ``t, mode, s,
pt_*, pc_*, pd_*, f*`` then ``q0..q{n-1}``; predforce's extras follow, in a fixed order.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from predforce.control.measurement_guard import FAULT_REASONS
from predforce.control.supervisor import CAUSES, Action
from predforce.control.switch import SwitchState


@dataclass(frozen=True)
class ColumnBlock:
    """Columns that belong together.

    Attributes:
        name: the block's name.
        columns: its column names, in log order.
        unit: the unit of its values ("" for flags and codes).
        doc: what the values are.
        labels: for a coded column, the label of each code.
    """

    name: str
    columns: tuple[str, ...]
    unit: str
    doc: str
    labels: Mapping[int, str] = field(default_factory=dict)


def _xyz(prefix: str, sep: str = "_") -> tuple[str, str, str]:
    return (f"{prefix}{sep}x", f"{prefix}{sep}y", f"{prefix}{sep}z")


SWITCH_LABELS = {0: "none", **{int(s): s.name.lower() for s in SwitchState}}
ACTION_LABELS = {int(a): a.name.lower() for a in Action}
EVENT_LABELS = {0: "none", **{i + 1: cause for i, cause in enumerate(CAUSES)}}
REJECT_LABELS = {
    0: "accepted",
    **{i + 1: reason for i, reason in enumerate((*FAULT_REASONS, "duplicate"))},
}

HEAD_BLOCKS = (
    ColumnBlock("time", ("t",), "s", "simulated time of the cycle, k dt_s"),
    ColumnBlock("mode", ("mode",), "", "the command source in use (text)"),
    ColumnBlock("arc_length", ("s",), "m", "the mechanism's true arc length from the start"),
    ColumnBlock(
        "point_of_action", _xyz("pt"), "m", "Pt as the controller measured it (guarded, filtered)"
    ),
    ColumnBlock("command", _xyz("pc"), "m", "Pc, where the arm's tool is"),
    ColumnBlock("target", _xyz("pd"), "m", "Pd, the command source's target"),
    ColumnBlock("force", _xyz("f", ""), "N", "the applied force F = fp (Pc - Pt)"),
)
"""The contract's blocks before the joints."""


def tail_blocks() -> tuple[ColumnBlock, ...]:
    """predforce's blocks after the joints, in log order."""
    return (
        ColumnBlock("tangent", _xyz("tan"), "", "the unit tangent the source aimed along"),
        ColumnBlock("tangent_valid", ("tangent_valid",), "", "1: a valid estimate"),
        ColumnBlock("qp_ok", ("qp_ok",), "", "1: the joint-velocity QP succeeded"),
        ColumnBlock("latched", ("latched",), "", "1: a latch holds the structure (truth)"),
        ColumnBlock("torque", _xyz("torque"), "N m", "the applied torque k_rot log(R_c R_t^T)"),
        ColumnBlock("telemetry_time", ("t_meas",), "s", "when the ground's newest Pt was taken"),
        ColumnBlock("paired_d", _xyz("dm"), "m", "Pc in force then minus that Pt (F / fp)"),
        ColumnBlock(
            "cue_cancel",
            (*_xyz("cue_cancel"), "cue_cancel_ok"),
            "m",
            "the cancel mark's motion, device frame, and its satisfied flag",
        ),
        ColumnBlock(
            "cue_drive",
            (*_xyz("cue_drive"), "cue_drive_amount", "cue_drive_ok"),
            "m",
            "the drive mark's unit direction (device frame), signed amount, satisfied flag",
        ),
        ColumnBlock(
            "cue_torque",
            (*_xyz("cue_torque"), "cue_torque_ok"),
            "rad",
            "the torque-cancel mark's rotation, device frame, and its satisfied flag",
        ),
        ColumnBlock(
            "deflection",
            ("defl_x", "defl_y", "defl_z", "defl_rx", "defl_ry", "defl_rz"),
            "",
            "the input device's deflections, in [-1, 1]",
        ),
        ColumnBlock("device_ok", ("device_ok",), "", "0 on a cycle with a device event"),
        ColumnBlock(
            "switch_state", ("switch_state",), "", "the command switch's state", SWITCH_LABELS
        ),
        ColumnBlock("handover", ("handover",), "", "weight of the incoming source (1: none)"),
        ColumnBlock("sup_action", ("sup_action",), "", "the supervisor's action", ACTION_LABELS),
        ColumnBlock("sup_event", ("sup_event",), "", "the supervisor trigger begun", EVENT_LABELS),
        ColumnBlock("arm_command", _xyz("cmd"), "m", "the arm's command after the rate limit"),
        ColumnBlock(
            "meas_reject", ("meas_reject",), "", "why the guard rejected the sample", REJECT_LABELS
        ),
        ColumnBlock("stale_hold", ("stale_hold",), "", "1: command held, measurement stale"),
        ColumnBlock(
            "force_split",
            ("f_along", "f_across"),
            "N",
            "the applied force along the true tangent, and the size of the rest (truth)",
        ),
        ColumnBlock(
            "clearance",
            ("clearance_m",),
            "m",
            "the arm's smallest distance from the scene or itself, true q and s (< 0: penetration)",
        ),
        ColumnBlock(
            "collision_hold",
            ("collision_hold",),
            "",
            "1: the collision rows hold the arm back at the margin (the tool lags its command)",
        ),
    )


TAIL_BLOCKS = tail_blocks()


def log_schema(nq: int) -> tuple[ColumnBlock, ...]:
    """Every block of the log of an arm with ``nq`` configuration coordinates."""
    joints = ColumnBlock(
        "joints", tuple(f"q{i}" for i in range(nq)), "rad or m", "the arm's joint positions"
    )
    return (*HEAD_BLOCKS, joints, *TAIL_BLOCKS)


def log_columns(nq: int) -> tuple[str, ...]:
    """The column names, in log order."""
    return tuple(name for block in log_schema(nq) for name in block.columns)


def block_of(name: str) -> ColumnBlock:
    """The block named ``name`` (KeyError if none)."""
    for block in (*HEAD_BLOCKS, *TAIL_BLOCKS):
        if block.name == name:
            return block
    raise KeyError(name)


class RowSlots:
    """Where each numeric column sits in a log row (every column but ``mode``), by name, so
    that writers and readers never count offsets."""

    def __init__(self, columns: tuple[str, ...]) -> None:
        numeric = [name for name in columns if name != "mode"]
        self._index = {name: i for i, name in enumerate(numeric)}

    def __getitem__(self, name: str) -> int:
        """The row index of column ``name``."""
        return self._index[name]

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def span(self, first: str, last: str) -> slice:
        """The row slice from column ``first`` to column ``last``, both included."""
        return slice(self._index[first], self._index[last] + 1)

    def vector(self, prefix: str) -> slice:
        """The slice of the 3-vector ``prefix_x, prefix_y, prefix_z`` (``f``: fx, fy, fz)."""
        sep = "" if prefix == "f" else "_"
        return self.span(f"{prefix}{sep}x", f"{prefix}{sep}z")


class LogTable:
    """The numeric columns of a log (every column but ``mode``), read by name.

    Args:
        columns: every column name, ``mode`` included, in log order.
        numeric: rows x (columns - 1) values.
    """

    def __init__(self, columns: Sequence[str], numeric: np.ndarray) -> None:
        names = [name for name in columns if name != "mode"]
        if numeric.ndim != 2 or numeric.shape[1] != len(names):
            raise ValueError(f"{numeric.shape} values for {len(names)} numeric columns")
        self.columns = tuple(columns)
        self.numeric = numeric
        self.slots = RowSlots(self.columns)
        self.nq = sum(1 for name in names if name[0] == "q" and name[1:].isdigit())

    def __len__(self) -> int:
        return len(self.numeric)

    def __getitem__(self, name: str) -> np.ndarray:
        """One column."""
        return self.numeric[:, self.slots[name]]

    def __contains__(self, name: object) -> bool:
        return name in self.slots

    def block(self, name: str) -> np.ndarray:
        """The columns of block ``name`` (rows x columns); ``joints`` for q0..q{n-1}."""
        if name == "joints":
            return self.numeric[:, self.slots.span("q0", f"q{self.nq - 1}")]
        names = block_of(name).columns
        return self.numeric[:, self.slots.span(names[0], names[-1])]

    def vector(self, prefix: str) -> np.ndarray:
        """The 3-vector columns ``prefix_x..prefix_z`` (``f``: fx..fz) as rows x 3."""
        return self.numeric[:, self.slots.vector(prefix)]

    @property
    def joints(self) -> np.ndarray:
        """q0..q{n-1} as rows x nq."""
        return self.block("joints")
