"""Nothing lost: what an interrupted run leaves in its folder.

A run stopped by SIGKILL (no chance to write anything) keeps log.csv up to a recent flush,
ending in a whole row, and the last provisional metrics.json (``"checkpoint": true``); one
stopped by Ctrl-C, SIGTERM or an error of an input device writes the final record
(``"checkpoint": false``) that says why. ``test_cli.py`` checks the exit code and the
reason of a SIGTERM run, ``test_simulation.py`` a KeyboardInterrupt raised inside
``simulate``; this file adds the kill, the checkpoints and the RunLog stream itself.
"""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from predforce.build import build_paths
from predforce.control.devices.base import DeviceInput, zero_input
from predforce.invariants import check_run_dir
from predforce.metrics import METRIC_KEYS
from predforce.run_record import RunRecord
from predforce.runlog import RunLog, log_columns, read_log_csv
from predforce.scenario import load_scenario, scenario_from_dict, scenario_to_dict
from predforce.simulation import simulate

WAIT_S = 60.0
"""Bound of every wait on the subprocess [s]."""

# ``predforce run`` with the default Ctrl-C handler even where the test runner was started
# with SIGINT ignored (a background job), which a child would inherit.
LAUNCH = (
    "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
    "from predforce.cli import main; sys.exit(main())"
)


def _long_scenario(tmp_path: Path) -> Path:
    """The default scenario run for 60 s without stopping at completion (held at the stop)."""
    scenario = load_scenario("hinge-panel").with_overrides(
        duration_s=60.0, stop_on_completion=False
    )
    path = tmp_path / "long.json"
    path.write_text(json.dumps(scenario_to_dict(scenario)))
    return path


def _start_run(tmp_path: Path) -> tuple[subprocess.Popen[str], Path]:
    out = tmp_path / "run"
    out.mkdir()
    # a record of an earlier run in the same folder, which must not survive the start
    (out / "metrics.json").write_text(json.dumps({"stale": True, "interrupted": False}))
    scenario = _long_scenario(tmp_path)
    process = subprocess.Popen(
        [sys.executable, "-c", LAUNCH, "run", str(scenario), "--out", str(out), "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    return process, out


def _wait_for(condition: Any, process: subprocess.Popen[str], what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not condition():
        assert process.poll() is None, f"the run ended before {what}"
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def _reap(process: subprocess.Popen[str]) -> None:
    if process.poll() is None:
        process.kill()
        process.wait(timeout=WAIT_S)


def _log_rows(out: Path) -> int:
    try:
        return (out / "log.csv").read_bytes().count(b"\n") - 1
    except OSError:
        return 0


def _checkpoint_cycles(out: Path) -> int:
    try:
        record = json.loads((out / "metrics.json").read_text())
    except (OSError, ValueError):
        return -1
    return record.get("cycles", -1) if record.get("checkpoint") else -1


def _check_log(out: Path, dt_s: float = 0.001, killed: bool = False) -> list[list[str]]:
    """log.csv parses, every row is whole, and t steps by exactly dt: no gap, no repeat.

    ``killed``: a SIGKILL that lands inside a write (microseconds every 50 ms) may leave a
    last line without its newline, which readers leave out; the lines before are checked.
    """
    text = (out / "log.csv").read_text()
    if killed:
        text = text[: text.rfind("\n") + 1]
    assert text.endswith("\n")
    rows = list(csv.reader(text.splitlines()))
    header, body = rows[0], rows[1:]
    assert tuple(header) == log_columns(7)
    assert all(len(row) == len(header) and all(row) for row in body)
    t = np.array([float(row[0]) for row in body])
    np.testing.assert_allclose(t, np.arange(len(body)) * dt_s, rtol=0, atol=1e-9)
    return body


def test_sigkill_leaves_whole_rows_and_the_last_checkpoint(tmp_path: Path) -> None:
    process, out = _start_run(tmp_path)
    try:
        _wait_for(lambda: _log_rows(out) > 3000, process, "3000 rows in log.csv")
        # a checkpoint after the one at the start (they come about every second)
        _wait_for(lambda: _checkpoint_cycles(out) > 0, process, "a checkpoint with rows")
        process.send_signal(signal.SIGKILL)
        process.communicate(timeout=WAIT_S)
    finally:
        _reap(process)
    assert process.returncode == -signal.SIGKILL

    body = _check_log(out, killed=True)
    assert len(body) > 3000
    metrics = json.loads((out / "metrics.json").read_text())
    assert "stale" not in metrics
    assert metrics["checkpoint"] is True
    assert metrics["interrupted"] is True
    cycles = metrics["cycles"]
    assert 0 < cycles <= len(body)
    assert metrics["interrupt_reason"] == (
        "no final record: the process stopped before the run finished (killed?); "
        f"last checkpoint at cycle {cycles}"
    )
    assert set(METRIC_KEYS) <= set(metrics)
    # the provisional metrics are those of the rows logged by then
    scenario = scenario_from_dict(json.loads((out / "scenario.json").read_text()))
    _, true_path = build_paths(scenario)
    _, values, _ = read_log_csv(out / "log.csv")
    assert len(values["t"]) == len(body)
    assert metrics["progress"] == pytest.approx(values["s"][cycles - 1] / true_path.length_m)
    assert metrics["peak_force_n"] == pytest.approx(
        np.max(np.linalg.norm(np.column_stack([values[f"f{a}"] for a in "xyz"]), axis=1)[:cycles])
    )
    # and scenario.json, written at the start, says what ran
    assert scenario.duration_s == 60.0
    assert scenario.stop_on_completion is False
    # what is left keeps every invariant, up to the last whole row
    assert check_run_dir(out) == (len(body), [])


@pytest.mark.parametrize(
    ("signum", "reason"),
    [(signal.SIGINT, "KeyboardInterrupt"), (signal.SIGTERM, "KeyboardInterrupt: signal SIGTERM")],
    ids=["SIGINT", "SIGTERM"],
)
def test_ctrl_c_and_sigterm_write_the_final_record(
    tmp_path: Path, signum: signal.Signals, reason: str
) -> None:
    process, out = _start_run(tmp_path)
    try:
        _wait_for(lambda: _log_rows(out) > 2000, process, "2000 rows in log.csv")
        process.send_signal(signum)
        _, err = process.communicate(timeout=WAIT_S)
    finally:
        _reap(process)
    assert process.returncode == 130, err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["checkpoint"] is False
    assert metrics["interrupted"] is True
    assert metrics["interrupt_reason"] == reason
    body = _check_log(out)
    assert len(body) == metrics["cycles"] > 2000
    assert not list(out.glob("*.tmp"))


class DeviceFaultError(RuntimeError):
    """What a device driver might raise when its link goes away."""


class FailingSource:
    """A manual input source that reads zero input, then raises on read ``fail_at``."""

    name = "failing"
    live = False

    def __init__(self, fail_at: int) -> None:
        self.fail_at = fail_at
        self.reads = 0
        self.closed = False

    def read_input(self, t_s: float, view: object) -> DeviceInput:
        if self.reads == self.fail_at:
            raise DeviceFaultError("USB link lost")
        self.reads += 1
        return zero_input()

    def close(self) -> None:
        self.closed = True


def test_device_error_mid_run_is_raised_and_recorded(tmp_path: Path) -> None:
    scenario = load_scenario("hinge-panel").with_overrides(mode="manual", duration_s=5.0)
    source = FailingSource(fail_at=1234)
    out = tmp_path / "run"
    with pytest.raises(DeviceFaultError, match="USB link lost"):
        simulate(scenario, out_dir=out, source=source)
    assert source.closed
    body = _check_log(out)
    assert len(body) == 1234  # the cycles before the failing read, each whole
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["interrupted"] is True
    assert metrics["interrupt_reason"] == "DeviceFaultError: USB link lost"
    assert metrics["checkpoint"] is False
    assert metrics["cycles"] == 1234
    assert metrics["mode"] == "manual"


# ----------------------------------------------------------------------------- RunLog


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0
        self.reads = 0

    def __call__(self) -> float:
        self.reads += 1
        return self.now


def _rows(path: Path) -> list[str]:
    return path.read_text().splitlines()[1:]


def test_runlog_flushes_on_time_and_calls_on_flush(tmp_path: Path) -> None:
    clock = FakeClock()
    flushed: list[int] = []
    path = tmp_path / "log.csv"
    log = RunLog(
        7,
        path=path,
        flush_every=10**9,
        flush_interval_s=0.05,
        on_flush=lambda log: flushed.append(log.rows_written),
        clock=clock,
    )
    assert flushed == [0]  # the header is in: a record can say so at once
    assert path.read_text() == ",".join(log.columns) + "\n"
    values = np.zeros(len(log.columns) - 1)
    for k in range(40):
        values[0] = k
        log.append("auto", values)
    assert flushed == [0] and log.rows_written == 0  # not yet due
    clock.now += 0.06
    for k in range(40, 63):
        values[0] = k
        log.append("auto", values)
    assert log.rows_written == 0  # the clock is only read every 32 rows
    values[0] = 63
    log.append("auto", values)  # the 64th row: time to flush
    assert flushed == [0, 64]
    assert [line.split(",")[0] for line in _rows(path)] == [str(k) for k in range(64)]
    assert clock.reads <= 4  # construction, two looks at 32 and 64 rows, the flush
    log.close()
    assert flushed == [0, 64]  # close writes the rest without the hook


def test_runlog_writes_whole_lines_in_one_write_per_flush(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    log = RunLog(7, path=path, flush_every=100, flush_interval_s=1e9)
    writes: list[bytes] = []
    real = log._file
    assert real is not None

    class Spy:
        def write(self, data: memoryview) -> int:
            writes.append(bytes(data))
            return real.write(data)

        def tell(self) -> int:
            return real.tell()

        def close(self) -> None:
            real.close()

    log._file = Spy()  # type: ignore[assignment]
    values = np.full(len(log.columns) - 1, 1.0 / 3.0)
    for _ in range(250):
        log.append("auto", values)
    log.close()
    assert [data.count(b"\n") for data in writes] == [100, 100, 50]
    assert all(data.endswith(b"\n") for data in writes)
    lines = _rows(path)
    assert len(lines) == 250
    assert all(line.split(",")[2] == "0.3333333333" for line in lines)  # %.10g kept


def test_runlog_ctrl_c_inside_a_write_neither_loses_nor_repeats_rows(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    log = RunLog(7, path=path, flush_every=50, flush_interval_s=1e9)
    real = log._file
    assert real is not None
    interrupted: list[bool] = []

    class HalfThenCtrlC:
        def write(self, data: memoryview) -> int:
            if not interrupted:  # the first write goes half in, then Ctrl-C
                interrupted.append(True)
                real.write(data[: len(data) // 2])
                raise KeyboardInterrupt
            return real.write(data)

        def tell(self) -> int:
            return real.tell()

        def close(self) -> None:
            real.close()

    log._file = HalfThenCtrlC()  # type: ignore[assignment]
    values = np.zeros(len(log.columns) - 1)
    with pytest.raises(KeyboardInterrupt):
        for k in range(120):
            values[0] = k
            log.append("auto", values)
    assert len(log) == 50
    for k in range(50, 70):
        values[0] = k
        log.append("auto", values)
    log.close()
    assert [line.split(",")[0] for line in _rows(path)] == [str(k) for k in range(70)]


def test_checkpoints_are_spaced_by_time_and_by_their_cost(tmp_path: Path) -> None:
    clock = FakeClock()
    cost_s = 0.0
    calls: list[int] = []

    def metrics(log: RunLog) -> dict[str, Any]:
        clock.now += cost_s
        calls.append(len(log))
        return {}

    scenario = load_scenario("hinge-panel")
    record = RunRecord(tmp_path, scenario, "panda", metrics, every_s=1.0, clock=clock)
    assert json.loads((tmp_path / "scenario.json").read_text())["name"] == "hinge-panel"
    log = RunLog(
        7,
        path=record.log_path,
        flush_every=10,
        flush_interval_s=1e9,
        on_flush=record.checkpoint,
        clock=clock,
    )
    assert calls == [0]  # the record at the start
    values = np.ones(len(log.columns) - 1)
    for _ in range(30):
        log.append("auto", values)
    assert calls == [0]  # three flushes, none a second after the first record
    clock.now += 1.0
    for _ in range(10):
        log.append("auto", values)
    assert calls == [0, 40]
    first = json.loads(record.metrics_path.read_text())
    assert first["checkpoint"] is True and first["cycles"] == 40 and first["qp_failures"] == 0
    # a record that costs 0.1 s waits 0.1 / CHECKPOINT_MAX_SHARE = 5 s for the next
    cost_s = 0.1
    clock.now += 1.0
    log.append("auto", values)
    log.flush()
    assert calls == [0, 40, 41]
    for step_s in (2.0, 2.0, 1.1):
        clock.now += step_s
        log.append("auto", values)
        log.flush()
    assert calls == [0, 40, 41, 44]
    log.close()
    record.finish({"cycles": len(log), "interrupted": False})
    final = json.loads(record.metrics_path.read_text())
    assert final.pop("robot_urdf").endswith("panda.urdf")
    assert final == {"cycles": 44, "interrupted": False, "checkpoint": False}


def test_read_log_csv_leaves_out_an_unterminated_last_line(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    log = RunLog(7, path=path)
    values = np.arange(len(log.columns) - 1, dtype=float)
    for _ in range(3):
        log.append("auto", values)
    log.close()
    whole = path.read_text()
    path.write_text(whole + whole.splitlines()[1][:25])  # a row cut short by a kill
    _, read, modes = read_log_csv(path)
    assert modes == ["auto"] * 3
    np.testing.assert_array_equal(read["s"], [1.0, 1.0, 1.0])
