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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from predforce.errors import ConfigError


@dataclass(frozen=True)
class Decomposition:
    """D split along and across the tangent: ``d = d_tan + d_cross``, ``d_tan = (d.T) T``."""

    d: np.ndarray
    d_tan: np.ndarray
    d_cross: np.ndarray
    along_m: float
    """Signed length of ``d_tan`` along ``tangent`` [m]."""


def decompose(d: np.ndarray, tangent: np.ndarray) -> Decomposition:
    """Split ``d`` into its component along the unit ``tangent`` and the rest."""
    along_m = float(d @ tangent)
    d_tan = along_m * tangent
    return Decomposition(d=d, d_tan=d_tan, d_cross=d - d_tan, along_m=along_m)


def target_command(
    p_act: np.ndarray, tangent: np.ndarray, target_force_n: float, stiffness_n_per_m: float
) -> np.ndarray:
    """Pd = Pt + |Fd| T / fp: the command position whose force is |Fd| along T and zero across."""
    return p_act + (target_force_n / stiffness_n_per_m) * tangent


def step_toward(p_from: np.ndarray, p_to: np.ndarray, max_step_m: float) -> np.ndarray:
    """Move from ``p_from`` toward ``p_to`` by at most ``max_step_m`` (the command rate limit)."""
    delta = p_to - p_from
    dist = float(np.sqrt(delta @ delta))
    if dist <= max_step_m:
        return p_to.copy()
    return p_from + delta * (max_step_m / dist)


def turn_toward(
    rotation_from: np.ndarray, rotation_to: np.ndarray, max_turn_rad: float
) -> np.ndarray:
    """Rotate ``rotation_from`` toward ``rotation_to`` by at most ``max_turn_rad``."""
    # cos(angle) = (trace(to from^T) - 1) / 2, and trace(A B^T) = sum(A * B): the common
    # case (within the limit) costs one dot product.
    if (float(np.vdot(rotation_to, rotation_from)) - 1.0) * 0.5 >= math.cos(max_turn_rad):
        return rotation_to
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
