"""Typed errors of predforce, and the validators that raise them.

Every error raised on purpose is a :class:`PredforceError`:

- :class:`ConfigError` (also a ``ValueError``): bad input, i.e. a scenario field, a CLI
  option or a function argument that is invalid. It names the field and the value, and is
  raised before anything runs (or, for per-cycle arguments, by the call that got them).
- :class:`UnreachableError`: the robot cannot place its tool at a requested pose (inverse
  kinematics failed): the input is well formed but the task is out of the arm's reach.
- :class:`RuntimeFaultError`: something failed while running, not a bad input: a stream of
  commands out of order, a loop stepped before it was reset, a cycle with no command.
  :class:`~predforce.control.devices.base.DeviceUnavailableError` (an input device, or the
  library it needs, missing or lost) is one.

The validators (``check_*``) take the field's name and the value and return the value
converted (a float, a float64 array), or raise :class:`ConfigError` naming both. Numbers are
real numbers (ints, floats, numpy integers and floats; not bools, strings or complex), and
a string that reads as a number (YAML 1.1 reads ``1e-3`` as text) gets a hint:

=============================================  ==========================================
:func:`check_finite`                           any finite number (``|x| <= limit``)
:func:`check_number`                           a number >= 0 (> 0 with ``positive``),
                                               finite unless ``allow_inf``
:func:`check_in_range`                         a finite number in ``[lo, hi]`` (``(lo, hi]``)
:func:`check_non_negative_fields`              every field of a dataclass >= 0 (> 0)
:func:`check_vector`                           a finite float64 array of a given shape
:func:`check_unit_vector`                      a finite non-zero 3-vector, normalised
=============================================  ==========================================
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np


class PredforceError(Exception):
    """Base class of every error raised on purpose by predforce."""


class ConfigError(PredforceError, ValueError):
    """A user-supplied value (scenario field, CLI option, argument) is invalid.

    Attributes:
        field: dotted name of the offending field, e.g. ``path.points[3]``.
        value: the value that was rejected.
    """

    def __init__(self, field: str, value: Any, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field}={_short_repr(value)}: {reason}")


class UnreachableError(PredforceError):
    """The robot cannot place its tool at a requested pose (inverse kinematics failed)."""


class RuntimeFaultError(PredforceError):
    """Something failed while running that is not a bad input (see the module docstring)."""


def _short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)`` on one line (numpy prints matrices on several), cut to ``limit``."""
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _yaml_hint(value: Any) -> str:
    """For text that reads as a number: how to write it so that YAML reads a number."""
    if not isinstance(value, str):
        return ""
    try:
        if not math.isfinite(float(value)):
            return ""
    except ValueError:
        return ""
    mantissa, e, exponent = value.strip().lower().partition("e")
    if not e:
        return ", not text (remove the quotes)"
    mantissa += "" if "." in mantissa else ".0"
    exponent = exponent if exponent[:1] in "+-" else "+" + exponent
    return f", not text (YAML reads {value} as text: write {mantissa}e{exponent})"


def _is_real(value: Any) -> bool:
    """A real number: not a bool (nor numpy's), a string or a complex number."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _real(name: str, value: Any) -> float:
    """``value`` as a float (maybe inf or NaN), or ConfigError "must be a number"."""
    if _is_real(value):
        return float(value)
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "fiu":
        return float(value)
    raise ConfigError(name, value, "must be a number" + _yaml_hint(value))


def check_finite(name: str, value: Any, *, limit: float | None = None) -> float:
    """``value`` as a finite float (``|x| <= limit`` with a limit); else ConfigError naming
    ``name`` and the value."""
    number = _real(name, value)
    if not math.isfinite(number):
        raise ConfigError(name, value, "must be finite")
    if limit is not None and abs(number) > limit:
        raise ConfigError(name, value, f"must be within +-{limit:g}")
    return number


def check_number(
    name: str, value: Any, *, positive: bool = False, allow_inf: bool = False
) -> float:
    """``value`` as a float: a real number >= 0 (> 0 with ``positive``), finite unless
    ``allow_inf`` (``inf``: no limit); else ConfigError naming ``name`` and the value."""
    number = _real(name, value)
    in_range = number > 0.0 if positive else number >= 0.0
    if not (in_range and (number < math.inf or allow_inf)):
        bound = "> 0" if positive else ">= 0"
        raise ConfigError(
            name,
            value,
            f"must be {bound} (inf: no limit)" if allow_inf else f"must be finite and {bound}",
        )
    return number


def check_in_range(
    name: str, value: Any, lo: float, hi: float, *, lo_exclusive: bool = False
) -> float:
    """``value`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_exclusive``);
    else ConfigError naming ``name`` and the value."""
    number = check_finite(name, value)
    if number < lo or (lo_exclusive and number == lo) or number > hi:
        bound = f"> {lo:g}" if lo_exclusive else f">= {lo:g}"
        raise ConfigError(name, value, f"must be {bound} and <= {hi:g}")
    return number


def check_non_negative_fields(obj: Any, prefix: str, *, strictly_positive: bool = False) -> None:
    """Raise ConfigError for the first field of a dataclass ``obj`` that is not finite and
    ``>= 0`` (``> 0`` with ``strictly_positive``), naming it ``prefix.field``."""
    for name, value in vars(obj).items():
        check_number(f"{prefix}.{name}", value, positive=strictly_positive)


def _all_real(value: Any) -> bool:
    """Whether every leaf of nested lists and tuples is a real number."""
    if isinstance(value, (list, tuple)):
        return all(_all_real(x) for x in value)
    return _is_real(value)


def _leaves(value: Any) -> list[Any]:
    if isinstance(value, (list, tuple)):
        return [leaf for x in value for leaf in _leaves(x)]
    return [value]


def _shape_words(shape: tuple[int, ...]) -> str:
    if shape == (3,):
        return "3 numbers [x, y, z]"
    if len(shape) == 1:
        return f"{shape[0]} numbers"
    return f"an array of shape {shape}"


def check_vector(
    name: str, value: Any, shape: tuple[int, ...] = (3,), *, limit: float | None = None
) -> np.ndarray:
    """``value`` as a finite float64 array of ``shape`` (a copy), with ``|x| <= limit``
    everywhere when a limit is given; else ConfigError naming ``name`` and the value.

    Accepted: nested lists or tuples of real numbers (ints are fine; bools, strings, None
    and complex numbers are not), or an array (or array-like) with an integer or floating
    dtype. The shape must match as it is: a column (3, 1) or row (1, 3) is not a (3,).
    """
    words = _shape_words(shape)
    if isinstance(value, (list, tuple)):
        if not _all_real(value):
            hint = next((h for h in map(_yaml_hint, _leaves(value)) if h), "")
            raise ConfigError(
                name,
                value,
                f"must be {words}: real numbers (no strings, bools, null, complex)" + hint,
            )
        try:
            array = np.array(value, dtype=np.float64)
        except (TypeError, ValueError):  # ragged
            raise ConfigError(name, value, f"must be {words}") from None
    else:
        try:
            raw = np.asarray(value)
        except (TypeError, ValueError):
            raise ConfigError(name, value, f"must be {words}") from None
        if raw.dtype.kind not in "fiu":
            raise ConfigError(name, value, f"must be {words}: real numbers, got dtype {raw.dtype}")
        array = raw.astype(np.float64)
    if array.shape != shape:
        raise ConfigError(name, value, f"must be {words}, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ConfigError(name, value, "must be finite (no NaN/inf)")
    if limit is not None and array.size and float(np.abs(array).max()) > limit:
        raise ConfigError(name, value, f"must be within +-{limit:g}")
    return array


def check_unit_vector(
    name: str, value: Any, *, min_norm: float = 1e-12, limit: float | None = None
) -> np.ndarray:
    """``value`` (a finite 3-vector, see :func:`check_vector`) divided by its norm; a norm
    below ``min_norm`` is ConfigError "must be a non-zero direction"."""
    vector = check_vector(name, value, limit=limit)
    norm = float(np.linalg.norm(vector))
    if norm < min_norm:
        raise ConfigError(name, value, "must be a non-zero direction")
    return vector / norm
