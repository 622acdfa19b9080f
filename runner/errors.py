"""Typed errors of predforce: every bad input names the field and the value."""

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


def _short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)`` on one line (numpy prints matrices on several), cut to ``limit``."""
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_number(name: str, value: Any, *, positive: bool = False) -> float:
    """``value`` as a float: a real number (not a bool or a string), finite, and >= 0
    (> 0 with ``positive``); else ConfigError naming ``name`` and the value."""
    if not isinstance(value, numbers.Real) or isinstance(value, (bool, np.bool_)):
        raise ConfigError(name, value, "must be a number")
    number = float(value)
    if not (math.isfinite(number) and (number > 0.0 if positive else number >= 0.0)):
        raise ConfigError(name, value, "must be finite and " + ("> 0" if positive else ">= 0"))
    return number


def check_non_negative_fields(obj: Any, prefix: str, *, strictly_positive: bool = False) -> None:
    """Raise ConfigError for the first field of a dataclass ``obj`` that is not finite and
    ``>= 0`` (``> 0`` with ``strictly_positive``), naming it ``prefix.field``."""
    for name, value in vars(obj).items():
        ok = math.isfinite(value) and (value > 0.0 if strictly_positive else value >= 0.0)
        if not ok:
            bound = "> 0" if strictly_positive else ">= 0"
            raise ConfigError(f"{prefix}.{name}", value, f"must be finite and {bound}")


def check_in_range(name: str, value: Any, lo: float, hi: float) -> float:
    """``value`` as a float, finite and in ``[lo, hi]``; else ConfigError naming ``name``."""
    number = check_finite(name, value)
    if not lo <= number <= hi:
        raise ConfigError(name, value, f"must be finite, in [{lo:g}, {hi:g}]")
    return number


def check_finite(name: str, value: Any) -> float:
    """``value`` as a finite float (not a bool or a string); else ConfigError naming ``name``."""
    if not isinstance(value, numbers.Real) or isinstance(value, (bool, np.bool_)):
        raise ConfigError(name, value, "must be a number")
    number = float(value)
    if not math.isfinite(number):
        raise ConfigError(name, value, "must be finite")
    return number
