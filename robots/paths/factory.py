"""Build a :class:`ConstraintPath` from a scenario mapping (YAML/JSON ``path:`` field).

Accepted specs (``sweep_deg`` or ``sweep_rad``, exactly one, for hinge and screw)::

    {type: hinge, axis_point: [x, y, z], axis_direction: [x, y, z], start_point: [x, y, z],
     sweep_deg: 90}
    {type: slide, start: [x, y, z], direction: [x, y, z], length_m: 0.3}
    {type: screw, axis_point, axis_direction, start_point, pitch_m_per_rev, sweep_deg}
    {type: polyline, points: [[x, y, z], ...]}           # optional: max_kink_deg
    {type: spline, points: [[x, y, z], ...]}             # optional: max_kink_deg
    {type: compound, stages: [spec, ...]}

Every error is a :class:`~predforce.errors.ConfigError` whose field is dotted from
``field``, e.g. ``path.points[2]``, ``path.stages[1].sweep_deg``, ``path.type``.

Points and directions are 3 finite numbers within +-1e6; consecutive repeated points of
a polyline or spline are dropped (a path of only repeated points is rejected: zero length).

**Kinks.** The tangent estimator learns a new direction only from travel along it: at a
corner the force stays along the old tangent until the estimate turns, so the structure
carries ``|Fd| sin(turn)`` across the path for about a second, and from
``acos(friction / |Fd|)`` (84 deg with the defaults) the point stalls at the corner for
good. A polyline or spline whose direction turns by more than ``max_kink_deg``
(:data:`MAX_KINK_DEG`, 45 deg: the turn beyond which the force across the path exceeds
the force along it) within :data:`KINK_SPAN_M` (10 mm) of arc length is rejected, naming
the vertex (``path.points[i]``). Measured in auto mode (panda, circle estimator, defaults):
a single corner of 30 / 45 / 60 / 90 deg gives a peak force across the path of 5.0 / 7.1
/ 8.7 / 10 N and a normal_force_ratio of 0.11 / 0.18 / 0.25 / stall, and a 90 deg bend
rounded with radius 12.7 mm (45 deg per 10 mm) behaves like the 45 deg corner
(6.8 N peak), so dense points along a curve of radius >= 13 mm pass. Where the path
really has a corner, split it into ``compound`` stages there: a join is a latch, which
the hybrid mode hands to the operator; or raise ``max_kink_deg`` (0 < x <= 180) in the
path spec to accept it knowingly (e.g. in manual mode).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from predforce.errors import ConfigError, check_finite
from predforce.robots.paths.compound import CompoundPath
from predforce.robots.paths.hinge import HingePath
from predforce.robots.paths.path import ConstraintPath
from predforce.robots.paths.polyline import PolylinePath
from predforce.robots.paths.screw import ScrewPath
from predforce.robots.paths.slide import SlidePath
from predforce.robots.paths.spline import SplinePath

#: Valid values of the ``type`` key.
PATH_TYPES: tuple[str, ...] = ("hinge", "slide", "screw", "polyline", "spline", "compound")

#: Largest accepted turn of a polyline or spline within KINK_SPAN_M of arc length [deg]
#: (the default of the spec key ``max_kink_deg``; see the module docstring).
MAX_KINK_DEG = 45.0
#: Arc length within which turns add up to one kink [m]: a 90 deg bend of radius r
#: behaves like a single corner of about ``KINK_SPAN_M / r`` rad (measured).
KINK_SPAN_M = 0.01
#: Most segment pairs the kink check compares (up to about 1 s); more: too many points
#: (e.g. 100 000 points 0.1 mm apart are 1e7 pairs).
MAX_KINK_PAIRS = 12_000_000
#: Largest accepted |coordinate|-like scalar: lengths, pitches, sweeps.
MAX_SCALAR = 1e6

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
_OPTIONAL: dict[str, tuple[str, ...]] = {
    "hinge": _SWEEP_KEYS,
    "screw": _SWEEP_KEYS,
    "polyline": ("max_kink_deg",),
    "spline": ("max_kink_deg",),
}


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
    allowed = {"type", *required, *_OPTIONAL.get(kind, ())}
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
    value = check_finite(f"{field}.{key}", spec[key], limit=MAX_SCALAR)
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
    pitch = check_finite(f"{field}.pitch_m_per_rev", spec["pitch_m_per_rev"], limit=MAX_SCALAR)
    try:
        return ScrewPath(
            spec["axis_point"], spec["axis_direction"], spec["start_point"], pitch, sweep
        )
    except ConfigError as err:
        raise _rename_sweep(err, field, key, spec) from None


def _slide(spec: Mapping[str, Any], field: str) -> ConstraintPath:
    length = check_finite(f"{field}.length_m", spec["length_m"], limit=MAX_SCALAR)
    return SlidePath(spec["start"], spec["direction"], length)


def _max_kink_deg(spec: Mapping[str, Any], field: str) -> float:
    if "max_kink_deg" not in spec:
        return MAX_KINK_DEG
    value = check_finite(f"{field}.max_kink_deg", spec["max_kink_deg"])
    if not 0.0 < value <= 180.0:
        raise ConfigError(f"{field}.max_kink_deg", spec["max_kink_deg"], "must be > 0 and <= 180")
    return value


def _check_kinks(
    path: PolylinePath | SplinePath, spec: Mapping[str, Any], field: str
) -> ConstraintPath:
    """Reject a turn sharper than ``max_kink_deg`` within KINK_SPAN_M (module docstring)."""
    limit = _max_kink_deg(spec, field)
    if limit >= 180.0:
        return path
    points = spec["points"]
    if isinstance(path, PolylinePath):
        pairs = path.turn_pair_count(KINK_SPAN_M)
        if pairs > MAX_KINK_PAIRS:
            raise ConfigError(
                f"{field}.points",
                f"{len(points)} points",
                f"too dense: {pairs} segment pairs within {KINK_SPAN_M * 1e3:g} mm of arc "
                "to check for kinks; thin the points out (the estimator samples every 1 mm)",
            )
    a, b, angle = path.sharpest_turn(KINK_SPAN_M)
    turn_deg = math.degrees(angle)
    if turn_deg <= limit + 1e-6:  # (a corner of exactly the limit passes)
        return path
    where = "at this point" if a == b else f"between points[{a}] and points[{b}]"
    raise ConfigError(
        f"{field}.points[{a}]",
        list(points[a]) if isinstance(points[a], (list, tuple)) else points[a],
        f"the path turns {turn_deg:.1f} deg {where}, more than max_kink_deg={limit:g} within "
        f"{KINK_SPAN_M * 1e3:g} mm of arc: the tangent estimator cannot follow it (the force "
        "stays across the path, or the point stalls); round the corner (radius >= "
        f"{math.ceil(1.15e3 * KINK_SPAN_M / math.radians(limit)):.0f} mm), split the path "
        "into compound "
        "stages there (a join is a latch), or set max_kink_deg",
    )


def _polyline(spec: Mapping[str, Any], field: str) -> ConstraintPath:
    return _check_kinks(PolylinePath(spec["points"]), spec, field)


def _spline(spec: Mapping[str, Any], field: str) -> ConstraintPath:
    return _check_kinks(SplinePath(spec["points"]), spec, field)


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
