"""Model error: the true path as the designed path tilted, rescaled and offset.

The designed (nominal) path is what a model-based controller believes; the plant runs
on the true path. The error is applied to the path *specification* so it works for every
path type:

- tilt: every point and direction of the spec is rotated by ``axis_tilt_deg`` about the
  path's start point. The rotation axis is the radial direction (axis -> start) for a
  hinge or screw first stage, which tilts the hinge axis; otherwise the horizontal
  normal of the start tangent.
- radius: a hinge's or screw's axis moves away from (ratio > 0) or toward its start
  point, so its radius becomes ``(1 + ratio)`` times the design; other stages are scaled
  about their start (polyline/spline points, slide length).
- offset: every point of the spec is translated by ``offset_m``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from predforce.robots.paths import ConstraintPath, path_from_spec

_POINT_KEYS = ("axis_point", "start_point", "start")
_DIRECTION_KEYS = ("axis_direction", "direction")


def _start_and_tilt_axis(spec: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    kind = spec["type"]
    if kind == "compound":
        return _start_and_tilt_axis(spec["stages"][0])
    if kind in ("hinge", "screw"):
        start = np.asarray(spec["start_point"], float)
        axis = np.asarray(spec["axis_direction"], float)
        axis = axis / np.linalg.norm(axis)
        radial = start - np.asarray(spec["axis_point"], float)
        radial -= (radial @ axis) * axis
        return start, radial / np.linalg.norm(radial)
    if kind == "slide":
        start = np.asarray(spec["start"], float)
        tangent = np.asarray(spec["direction"], float)
    else:
        points = np.asarray(spec["points"], float)
        start = points[0]
        steps = np.diff(points, axis=0)
        moving = np.flatnonzero(np.linalg.norm(steps, axis=1) > 1e-12)
        tangent = steps[moving[0]] if moving.size else np.array([1.0, 0.0, 0.0])
    tangent = tangent / np.linalg.norm(tangent)
    normal = np.cross(tangent, [0.0, 0.0, 1.0])
    if np.linalg.norm(normal) < 1e-6:
        normal = np.cross(tangent, [0.0, 1.0, 0.0])
    return start, normal / np.linalg.norm(normal)


def _transform(
    spec: Mapping[str, Any],
    pivot: np.ndarray,
    rotation: np.ndarray,
    radius_ratio: float,
    offset: np.ndarray,
) -> dict[str, Any]:
    out = dict(spec)
    kind = spec["type"]
    if kind == "compound":
        out["stages"] = [
            _transform(stage, pivot, rotation, radius_ratio, offset) for stage in spec["stages"]
        ]
        return out
    if kind in ("hinge", "screw"):
        start = np.asarray(spec["start_point"], float)
        axis = np.asarray(spec["axis_direction"], float)
        axis = axis / np.linalg.norm(axis)
        axis_point = np.asarray(spec["axis_point"], float)
        radial = start - axis_point
        radial -= (radial @ axis) * axis
        out["axis_point"] = (axis_point - radius_ratio * radial).tolist()
    elif kind == "slide":
        out["length_m"] = float(spec["length_m"]) * (1.0 + radius_ratio)
    else:
        points = np.asarray(spec["points"], float)
        out["points"] = (points[0] + (1.0 + radius_ratio) * (points - points[0])).tolist()
    for key in _POINT_KEYS:
        if key in out:
            point = np.asarray(out[key], float)
            out[key] = (pivot + rotation @ (point - pivot) + offset).tolist()
    for key in _DIRECTION_KEYS:
        if key in out:
            out[key] = (rotation @ np.asarray(out[key], float)).tolist()
    if "points" in out:
        points = np.asarray(out["points"], float)
        out["points"] = (pivot + (points - pivot) @ rotation.T + offset).tolist()
    return out


def perturb_path_spec(
    spec: Mapping[str, Any],
    axis_tilt_deg: float = 0.0,
    radius_error_ratio: float = 0.0,
    offset_m: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
) -> dict[str, Any]:
    """The true path's spec: ``spec`` (already validated) tilted, rescaled and offset."""
    pivot, tilt_axis = _start_and_tilt_axis(spec)
    rotation = pin.exp3(np.deg2rad(axis_tilt_deg) * tilt_axis)
    return _transform(spec, pivot, rotation, radius_error_ratio, np.asarray(offset_m, float))


def designed_and_true_paths(
    path_spec: Mapping[str, Any],
    axis_tilt_deg: float = 0.0,
    radius_error_ratio: float = 0.0,
    offset_m: Sequence[float] = (0.0, 0.0, 0.0),
) -> tuple[ConstraintPath, ConstraintPath]:
    """(the path as designed, the path the structure really follows under the model error)."""
    nominal = path_from_spec(path_spec)
    if axis_tilt_deg == 0.0 and radius_error_ratio == 0.0 and not any(offset_m):
        return nominal, nominal
    true_spec = perturb_path_spec(
        path_spec, axis_tilt_deg, radius_error_ratio, tuple(offset_m)  # type: ignore[arg-type]
    )
    return nominal, path_from_spec(true_spec, field="path (with model_error)")
