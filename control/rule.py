"""The predictive-force rule: split D = Pc - Pt along/across the tangent and aim Pd.

Symbols (patent -> code):

=====  ===================  =========================================
Pt     ``p_act``            measured position of the point of action
Pc     ``p_cmd``            current command position
Pd     ``p_target``         target command position
D      ``d``                ``p_cmd - p_act``
Dt/Dv  ``d_tan/d_cross``    components of D along / across ``tangent``
fp     ``stiffness_n_per_m`` force-control stiffness [N/m]
Fd     ``target_force_n``   wanted force along the path [N]
=====  ===================  =========================================

Every function checks its arguments and raises :class:`~predforce.errors.ConfigError`
naming the argument and the value: points and tangents are float arrays of shape (3,)
(lists and int arrays are converted; strings, bools, complex and object arrays, other
shapes, NaN and inf are rejected), tangents are unit vectors or zero (no estimate yet:
no push), rotations are 3x3 rotation matrices, stiffnesses > 0, forces and step limits
finite and >= 0. The checks are cheap (a few hundred ns: type, shape and one sum of
squares on plain floats), since these functions run every control cycle; the result is
never NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from predforce.errors import ConfigError, check_number, check_vector

_F64 = np.dtype(np.float64)
_SHAPE3 = (3,)
_SHAPE33 = (3, 3)
UNIT_TOLERANCE = 1e-6
"""Largest accepted ``| |T|^2 - 1 |`` of a tangent, and ``|tr(R^T R) - 3|``, ``|det R - 1|``
of a rotation."""
_MAX_TRACE = 3.0 + UNIT_TOLERANCE


def _vector(name: str, value: object) -> np.ndarray:
    """``value`` itself if it is a float64 array of shape (3,), else a checked float64 copy.

    Finiteness of the fast-path array is left to the caller (one check on plain floats).
    """
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == _SHAPE3:
        return value
    return check_vector(name, value)


def _tangent(name: str, value: object) -> tuple[np.ndarray, tuple[float, float, float]]:
    """A unit (or zero) tangent as an array and as plain floats."""
    array = _vector(name, value)
    tx, ty, tz = values = array.tolist()
    norm2 = tx * tx + ty * ty + tz * tz
    if not (abs(norm2 - 1.0) <= UNIT_TOLERANCE or norm2 == 0.0):
        check_vector(name, value)  # names NaN and inf
        raise ConfigError(name, value, "must be a unit vector (or zero: no estimate yet)")
    return array, values


def check_rotation(name: str, value: object) -> np.ndarray:
    """``value`` as a 3x3 float64 rotation matrix (the array itself if it already is one).

    A 3x3 real matrix is a rotation if and only if ``tr(R^T R) = 3`` and ``det R = 1``
    (its singular values have a sum of squares of 3 and a product of 1, so all are 1);
    both are checked to :data:`UNIT_TOLERANCE` on plain floats (about 0.5 us).

    Raises:
        ConfigError: ``name`` for a value that is not a 3x3 real matrix, not finite, or not
            a rotation.
    """
    return _rotation(value, name)[0]


def _rotation(value: object, name: str = "rotation_to") -> tuple[np.ndarray, list]:
    """:func:`check_rotation`, also returning the matrix as nested lists of floats."""
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == _SHAPE33:
        matrix = value
    else:
        matrix = check_vector(name, value, _SHAPE33)
    rows = matrix.tolist()
    (a, b, c), (d, e, f), (g, h, i) = rows
    frobenius = a * a + b * b + c * c + d * d + e * e + f * f + g * g + h * h + i * i
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if not (abs(frobenius - 3.0) <= UNIT_TOLERANCE and abs(det - 1.0) <= UNIT_TOLERANCE):
        check_vector(name, value, _SHAPE33)  # names NaN and inf
        raise ConfigError(
            name, value, f"must be a rotation matrix (|R|^2 = {frobenius:.6g}, det = {det:.6g})"
        )
    return matrix, rows


@dataclass(frozen=True)
class Decomposition:
    """D split along and across the tangent: ``d = d_tan + d_cross``, ``d_tan = (d.T) T``."""

    d: np.ndarray
    d_tan: np.ndarray
    d_cross: np.ndarray
    along_m: float
    """Signed length of ``d_tan`` along ``tangent`` [m]."""


def decompose(d: np.ndarray, tangent: np.ndarray) -> Decomposition:
    """Split ``d`` into its component along the unit ``tangent`` and the rest.

    A zero ``tangent`` (no estimate yet) puts all of ``d`` across.

    Raises:
        ConfigError: ``d`` or ``tangent`` not a finite 3-vector, ``tangent`` not unit or zero.
    """
    d = _vector("d", d)
    tangent, (tx, ty, tz) = _tangent("tangent", tangent)
    dx, dy, dz = d.tolist()
    along_m = dx * tx + dy * ty + dz * tz
    if not math.isfinite(along_m):
        check_vector("d", d)
    d_tan = along_m * tangent
    return Decomposition(d=d, d_tan=d_tan, d_cross=d - d_tan, along_m=along_m)


def target_command(
    p_act: np.ndarray, tangent: np.ndarray, target_force_n: float, stiffness_n_per_m: float
) -> np.ndarray:
    """Pd = Pt + |Fd| T / fp: the command position whose force is |Fd| along T and zero across.

    A zero ``tangent`` (no estimate yet) gives ``Pd = Pt``: no force.

    Raises:
        ConfigError: ``p_act`` or ``tangent`` not a finite 3-vector, ``tangent`` not unit
            or zero, ``target_force_n`` not finite and >= 0, ``stiffness_n_per_m`` not
            finite and > 0.
    """
    if type(target_force_n) is float and type(stiffness_n_per_m) is float:
        offset = target_force_n / stiffness_n_per_m if 0.0 < stiffness_n_per_m < math.inf else -1.0
    else:
        offset = -1.0
    if not 0.0 <= offset < math.inf:  # (rare) check which, and why
        force = check_number("target_force_n", target_force_n)
        offset = force / check_number("stiffness_n_per_m", stiffness_n_per_m, positive=True)
        if not math.isfinite(offset):
            raise ConfigError("stiffness_n_per_m", stiffness_n_per_m, "too small for the force")
    _, (tx, ty, tz) = _tangent("tangent", tangent)
    px, py, pz = _vector("p_act", p_act).tolist()
    if not math.isfinite(px + py + pz):
        check_vector("p_act", p_act)
    return np.array([px + offset * tx, py + offset * ty, pz + offset * tz])


def step_toward(p_from: np.ndarray, p_to: np.ndarray, max_step_m: float) -> np.ndarray:
    """Move from ``p_from`` toward ``p_to`` by at most ``max_step_m`` (the command rate limit).

    ``max_step_m = inf`` is no limit.

    Raises:
        ConfigError: a point not a finite 3-vector, ``max_step_m`` not a number >= 0.
    """
    if not (type(p_from) is np.ndarray and p_from.dtype is _F64 and p_from.shape == _SHAPE3):
        p_from = check_vector("p_from", p_from)
    if not (type(p_to) is np.ndarray and p_to.dtype is _F64 and p_to.shape == _SHAPE3):
        p_to = check_vector("p_to", p_to)
    if type(max_step_m) is not float:
        max_step_m = check_number("max_step_m", max_step_m, allow_inf=True)
    delta = p_to - p_from
    dist = float(np.sqrt(delta @ delta))
    if dist <= max_step_m:
        return p_to.copy()
    # Also reached with NaN or inf in the points or the limit. A finite distance means
    # finite points (inf - x is inf or NaN).
    if not math.isfinite(dist):
        check_vector("p_from", p_from)
        check_vector("p_to", p_to)
    if not max_step_m >= 0.0:
        check_number("max_step_m", max_step_m, allow_inf=True)
    return p_from + delta * (max_step_m / dist)


def turn_toward(
    rotation_from: np.ndarray, rotation_to: np.ndarray, max_turn_rad: float
) -> np.ndarray:
    """Rotate ``rotation_from`` toward ``rotation_to`` by at most ``max_turn_rad``.

    Both matrices are checked for shape, dtype and finiteness every call. That they are
    rotations (:func:`check_rotation`, about 0.8 us each) is checked when the turn is
    limited, i.e. when they are composed; within the limit ``rotation_to`` is returned as
    given (the generators check the rotations they take in). The within-limit test
    ``(tr(R_to R_from^T) - 1) / 2 >= cos(max_turn_rad)``, with ``tr <= 3``, passes a
    scaled, zero or mirrored matrix only if its trace product with ``rotation_from`` is
    that of a rotation within the limit.

    Raises:
        ConfigError: a matrix that is not 3x3, real and finite, or (when composed) not a
            rotation; ``max_turn_rad`` not a number >= 0.
    """
    if not (
        type(rotation_to) is np.ndarray
        and rotation_to.dtype is _F64
        and rotation_to.shape == _SHAPE33
    ):
        rotation_to = check_rotation("rotation_to", rotation_to)
    if not (
        type(rotation_from) is np.ndarray
        and rotation_from.dtype is _F64
        and rotation_from.shape == _SHAPE33
    ):
        rotation_from = check_rotation("rotation_from", rotation_from)
    if type(max_turn_rad) is not float or not max_turn_rad >= 0.0:
        max_turn_rad = check_number("max_turn_rad", max_turn_rad, allow_inf=True)
    # cos(angle) = (trace(to from^T) - 1) / 2, and trace(A B^T) = sum(A * B): the common
    # case (within the limit) costs one dot product. NaN or inf fail both tests.
    trace = float(np.vdot(rotation_to, rotation_from))
    if trace <= _MAX_TRACE and (trace - 1.0) * 0.5 >= math.cos(min(max_turn_rad, math.pi)):
        return rotation_to
    rotation_to = check_rotation("rotation_to", rotation_to)
    rotation_from = check_rotation("rotation_from", rotation_from)
    error = pin.log3(rotation_to @ rotation_from.T)
    angle = float(np.linalg.norm(error))
    if angle <= max_turn_rad:
        return rotation_to
    return pin.exp3(error * (max_turn_rad / angle)) @ rotation_from


@dataclass(frozen=True)
class RateLimit:
    """Maximum command speed: Pc moves at most ``max_speed_m_per_s * dt_s`` per cycle."""

    max_speed_m_per_s: float = 0.25
    max_rate_rad_per_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("max_speed_m_per_s", "max_rate_rad_per_s"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ConfigError(name, value, "must be a finite number > 0")

    def max_step_m(self, dt_s: float) -> float:
        """Largest translation of the command in one cycle [m]."""
        return self.max_speed_m_per_s * dt_s

    def max_turn_rad(self, dt_s: float) -> float:
        """Largest rotation of the command in one cycle [rad]."""
        return self.max_rate_rad_per_s * dt_s
