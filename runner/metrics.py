"""Run metrics exactly as docs/method.md 5.3 defines them, from logged arrays and the true path."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from predforce.robots.arm import UNLIMITED_POSITION
from predforce.robots.paths import ConstraintPath

METRIC_KEYS = (
    "normal_force_rms_n",
    "normal_force_ratio",
    "tangent_force_error_ratio",
    "peak_force_n",
    "progress",
    "completed",
    "duration_s",
    "joint_limit_violations",
)

WINDOW_START_FRACTION = 0.02
WINDOW_END_FRACTION = 0.99
STILL_TOLERANCE_M = 1e-9


@dataclass(frozen=True)
class ForceSplit:
    """Applied force split on the true tangent: ``Ft = F.T*``, ``Fn = |F - Ft T*|`` [N]."""

    tangential_n: np.ndarray
    normal_n: np.ndarray


def split_forces(path: ConstraintPath, s_m: np.ndarray, force_n: np.ndarray) -> ForceSplit:
    """Split each row of ``force_n`` (N, 3) on the true tangent at arc length ``s_m`` (N,)."""
    tangents = path.tangents(s_m)
    tangential = np.einsum("ij,ij->i", force_n, tangents)
    normal = np.linalg.norm(force_n - tangential[:, None] * tangents, axis=1)
    return ForceSplit(tangential_n=tangential, normal_n=normal)


def working_window(s_m: np.ndarray, length_m: float) -> slice:
    """Rows of the working window (docs/method.md 5.3), as a slice (possibly empty).

    From the first row with ``s >= 0.02 L`` to the first row with ``s >= 0.99 L``, both
    included; on a run that never gets that far, to the last row in which s changed by
    more than 1e-9 m.
    """
    started = np.flatnonzero(s_m >= WINDOW_START_FRACTION * length_m)
    if started.size == 0:
        return slice(0, 0)
    first = int(started[0])
    finished = np.flatnonzero(s_m >= WINDOW_END_FRACTION * length_m)
    if finished.size:
        return slice(first, int(finished[0]) + 1)
    moved = np.flatnonzero(np.abs(np.diff(s_m)) > STILL_TOLERANCE_M)
    last = int(moved[-1]) + 1 if moved.size else first
    return slice(first, max(first, last) + 1)


def outside_limits(q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray) -> np.ndarray:
    """Rows of ``q`` (N, nq) with a coordinate outside ``[q_min, q_max]`` (N,) bool.

    A limit that is not finite, or at least ``UNLIMITED_POSITION`` in magnitude, is no
    limit (continuous joints, URDFs without limits): it never counts as violated.
    """
    if not q.size:
        return np.zeros(len(q), dtype=bool)
    lower = np.asarray(q_min, dtype=np.float64)
    upper = np.asarray(q_max, dtype=np.float64)
    lower = np.where(np.isfinite(lower) & (np.abs(lower) < UNLIMITED_POSITION), lower, -np.inf)
    upper = np.where(np.isfinite(upper) & (np.abs(upper) < UNLIMITED_POSITION), upper, np.inf)
    return np.any((q < lower) | (q > upper), axis=1)


def compute_metrics(
    path: ConstraintPath,
    t_s: np.ndarray,
    s_m: np.ndarray,
    force_n: np.ndarray,
    q: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    target_force_n: float,
) -> dict[str, Any]:
    """The docs/method.md 5.3 metrics of one run.

    Metrics of an empty working window (the point never reached 2% of the path) are
    ``None`` (JSON null), never NaN. ``joint_limit_violations`` counts the rows with a
    joint outside its limits (:func:`outside_limits`: absent limits never violate).
    """
    length_m = path.length_m
    window = working_window(s_m, length_m)
    split = split_forces(path, s_m[window], force_n[window])
    if split.normal_n.size:
        normal_rms = float(np.sqrt(np.mean(split.normal_n**2)))
        tangent_error = float(np.sqrt(np.mean((split.tangential_n - target_force_n) ** 2)))
        normal_ratio: float | None = normal_rms / target_force_n
        tangent_ratio: float | None = tangent_error / target_force_n
        normal_rms_out: float | None = normal_rms
    else:
        normal_rms_out = normal_ratio = tangent_ratio = None
    progress = float(s_m[-1] / length_m) if s_m.size else 0.0
    finished = np.flatnonzero(s_m >= WINDOW_END_FRACTION * length_m)
    duration_s = float(t_s[finished[0]]) if finished.size else float(t_s[-1]) if t_s.size else 0.0
    outside = outside_limits(q, q_min, q_max)
    return {
        "normal_force_rms_n": normal_rms_out,
        "normal_force_ratio": normal_ratio,
        "tangent_force_error_ratio": tangent_ratio,
        "peak_force_n": float(np.max(np.linalg.norm(force_n, axis=1))) if force_n.size else 0.0,
        "progress": progress,
        "completed": bool(progress >= WINDOW_END_FRACTION),
        "duration_s": duration_s,
        "joint_limit_violations": int(np.count_nonzero(outside)),
    }
