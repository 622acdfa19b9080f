"""Build a :class:`ConstraintPath` from a scenario mapping (YAML/JSON ``path:`` field).

Accepted specs (``sweep_deg`` or ``sweep_rad``, exactly one, for hinge and screw)::

    {type: hinge, axis_point: [x, y, z], axis_direction: [x, y, z], start_point: [x, y, z],
     sweep_deg: 90}
    {type: slide, start: [x, y, z], direction: [x, y, z], length_m: 0.3}
    {type: screw, axis_point, axis_direction, start_point, pitch_m_per_rev, sweep_deg}
    {type: polyline, points: [[x, y, z], ...]}
    {type: spline, points: [[x, y, z], ...]}
    {type: compound, stages: [spec, ...]}

Every error is a :class:`~predforce.errors.ConfigError` whose field is dotted from
``field``, e.g. ``path.points[2]``, ``path.stages[1].sweep_deg``, ``path.type``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from predforce.errors import ConfigError
from predforce.robots.paths.compound import CompoundPath
from predforce.robots.paths.hinge import HingePath
from predforce.robots.paths.path import ConstraintPath, as_finite_float
from predforce.robots.paths.polyline import PolylinePath
from predforce.robots.paths.screw import ScrewPath
from predforce.robots.paths.slide import SlidePath
from predforce.robots.paths.spline import SplinePath

#: Valid values of the ``type`` key.
PATH_TYPES: tuple[str, ...] = ("hinge", "slide", "screw", "polyline", "spline", "compound")

_REQUIRED: dict[str, tuple[str, ...]] = {
    "hinge": ("axis_point", "axis_direction", "start_point"),
    "slide": ("start", "direction", "length_m"),
    "screw": ("axis_point", "axis_direction", "start_point", "pitch_m_per_rev"),
    "polyline": ("points",),
    "spline": ("points",),
    "compound": ("stages",),
}
_SWEEP_TYPES = ("hinge", "screw")
_SWEEP_KEYS = ("sweep_deg", "sweep_rad")


def path_from_spec(spec: Mapping[str, Any], field: str = "path") -> ConstraintPath:
    """Build the path described by ``spec``.

    Args:
        spec: mapping with a ``type`` in :data:`PATH_TYPES` and that type's keys.
        field: dotted name of ``spec`` used in error messages.

    Returns:
        The constructed path.

    Raises:
        ConfigError: not a mapping, unknown/missing type, missing or unknown keys,
            bad values (non-finite, wrong length, degenerate geometry).
    """
    if not isinstance(spec, Mapping):
        raise ConfigError(field, spec, "expected a mapping with a 'type' key")
    if "type" not in spec:
        raise ConfigError(f"{field}.type", None, f"missing; valid: {', '.join(PATH_TYPES)}")
    kind = spec["type"]
    if not isinstance(kind, str) or kind not in PATH_TYPES:
        raise ConfigError(
            f"{field}.type", kind, f"unknown path type; valid: {', '.join(PATH_TYPES)}"
        )
    required = _REQUIRED[kind]
    allowed = {"type", *required, *(_SWEEP_KEYS if kind in _SWEEP_TYPES else ())}
    for key in spec:
        if key not in allowed:
            raise ConfigError(
                f"{field}.{key}", spec[key], f"unknown key for {kind}; valid: {sorted(allowed)}"
            )
    for key in required:
        if key not in spec:
            raise ConfigError(f"{field}.{key}", None, f"missing (required for {kind})")
    builder = _BUILDERS[kind]
    try:
        return builder(spec, field)
    except ConfigError as err:
        if err.field.startswith(f"{field}."):
            raise
        raise ConfigError(f"{field}.{err.field}", err.value, err.reason) from None


def _sweep_rad(spec: Mapping[str, Any], field: str) -> tuple[float, str]:
    present = [k for k in _SWEEP_KEYS if k in spec]
    if len(present) != 1:
        raise ConfigError(f"{field}.sweep_deg", None, "give exactly one of sweep_deg or sweep_rad")
    key = present[0]
    value = as_finite_float(spec[key], f"{field}.{key}")
    return (math.radians(value) if key == "sweep_deg" else value), key


def _rename_sweep(err: ConfigError, field: str, key: str, spec: Mapping[str, Any]) -> ConfigError:
    if err.field == "sweep_rad":
        return ConfigError(f"{field}.{key}", spec[key], err.reason)
    return err


def _hinge(spec: Mapping[str, Any], field: str) -> ConstraintPath:
    sweep, key = _sweep_rad(spec, field)
    try:
        return HingePath(spec["axis_point"], spec["axis_direction"], spec["start_point"], sweep)
    except ConfigError as err:
        raise _rename_sweep(err, field, key, spec) from None


def _screw(spec: Mapping[str, Any], field: str) -> ConstraintPath:
    sweep, key = _sweep_rad(spec, field)
    pitch = as_finite_float(spec["pitch_m_per_rev"], f"{field}.pitch_m_per_rev")
    try:
        return ScrewPath(
            spec["axis_point"], spec["axis_direction"], spec["start_point"], pitch, sweep
        )
    except ConfigError as err:
        raise _rename_sweep(err, field, key, spec) from None


def _slide(spec: Mapping[str, Any], field: str) -> ConstraintPath:
    return SlidePath(spec["start"], spec["direction"], spec["length_m"])


def _polyline(spec: Mapping[str, Any], field: str) -> ConstraintPath:
    return PolylinePath(spec["points"])


def _spline(spec: Mapping[str, Any], field: str) -> ConstraintPath:
    return SplinePath(spec["points"])


def _compound(spec: Mapping[str, Any], field: str) -> ConstraintPath:
    stages = spec["stages"]
    if isinstance(stages, (str, bytes, Mapping)) or not isinstance(stages, (list, tuple)):
        raise ConfigError(f"{field}.stages", stages, "expected a list of path specs")
    if len(stages) == 0:
        raise ConfigError(f"{field}.stages", stages, "need at least one stage")
    built = [path_from_spec(st, f"{field}.stages[{i}]") for i, st in enumerate(stages)]
    return CompoundPath(built)


_BUILDERS: dict[str, Callable[[Mapping[str, Any], str], ConstraintPath]] = {
    "hinge": _hinge,
    "slide": _slide,
    "screw": _screw,
    "polyline": _polyline,
    "spline": _spline,
    "compound": _compound,
}
