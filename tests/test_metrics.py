"""docs/method.md 5.3 metric definitions on hand-made logs with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from predforce.metrics import METRIC_KEYS, compute_metrics, working_window
from predforce.robots.paths import SlidePath

PATH = SlidePath(start=[0.0, 0.0, 0.0], direction=[1.0, 0.0, 0.0], length_m=1.0)
Q_MIN, Q_MAX = np.array([-1.0, -1.0]), np.array([1.0, 1.0])


def _metrics(s: np.ndarray, force: np.ndarray, q: np.ndarray | None = None) -> dict:
    t = np.arange(s.size) * 0.001
    q = np.zeros((s.size, 2)) if q is None else q
    return compute_metrics(PATH, t, s, force, q, Q_MIN, Q_MAX, target_force_n=10.0)


def test_window_runs_from_two_to_ninety_nine_percent() -> None:
    s = np.linspace(0.0, 1.0, 101)
    window = working_window(s, 1.0)
    assert (window.start, window.stop) == (2, 100)  # s=0.02 first, s=0.99 included


def test_window_of_a_stalled_run_ends_at_last_motion() -> None:
    s = np.concatenate([np.linspace(0.0, 0.5, 51), np.full(20, 0.5)])
    window = working_window(s, 1.0)
    assert (window.start, window.stop) == (2, 51)


def test_never_started_run_has_null_ratios_not_nan() -> None:
    s = np.zeros(10)
    metrics = _metrics(s, np.zeros((10, 3)))
    assert metrics["normal_force_ratio"] is None
    assert metrics["completed"] is False


def test_known_forces_give_known_metrics() -> None:
    s = np.linspace(0.0, 1.0, 1001)
    force = np.tile([10.0, 3.0, 4.0], (s.size, 1))  # 10 N along, 5 N across
    force[0] = [0.0, 0.0, 20.0]  # outside the window, but counts for the peak
    metrics = _metrics(s, force)
    assert set(METRIC_KEYS) <= set(metrics)
    assert metrics["normal_force_rms_n"] == pytest.approx(5.0)
    assert metrics["normal_force_ratio"] == pytest.approx(0.5)
    assert metrics["tangent_force_error_ratio"] == pytest.approx(0.0, abs=1e-12)
    assert metrics["peak_force_n"] == pytest.approx(20.0)
    assert metrics["completed"] is True
    assert metrics["progress"] == pytest.approx(1.0)
    assert metrics["duration_s"] == pytest.approx(0.99)


def test_joint_limit_violations_count_cycles() -> None:
    s = np.linspace(0.0, 1.0, 10)
    q = np.zeros((10, 2))
    q[3, 0] = 1.5
    q[4, 1] = -1.01
    q[4, 0] = 2.0
    assert _metrics(s, np.zeros((10, 3)), q)["joint_limit_violations"] == 2
