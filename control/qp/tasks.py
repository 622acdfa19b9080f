"""Cost terms of the velocity QP, each as an ``Objective(H, c)`` (1/2 v'Hv + c'v)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from predforce.errors import ConfigError


class Objective(NamedTuple):
    """Quadratic cost ``1/2 v'Hv + c'v`` (H (nv, nv), c (nv,))."""

    H: np.ndarray
    c: np.ndarray


def _non_negative(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(name, value, "must be a number")
    if not math.isfinite(value) or value < 0.0:
        raise ConfigError(name, value, "must be finite and >= 0")
    return float(value)


class FrameTask:
    """Track a desired tool twist in the least-squares sense.

    .. math::  \\min_v \\tfrac12 \\| J v - \\xi_d \\|_W^2
               \\;\\Rightarrow\\; H = J^\\top W J, \\; c = -J^\\top W \\xi_d

    with ``J`` the tool Jacobian (6, nv) in LOCAL_WORLD_ALIGNED (linear rows first),
    ``xi_d = [p_dot_d; omega_d]`` the desired twist and
    ``W = diag(w_p, w_p, w_p, w_o, w_o, w_o)``.

    Args:
        position_weight: ``w_p`` [1/(m/s)^2 cost scale], >= 0.
        orientation_weight: ``w_o``, >= 0 (0: orientation left free).
    """

    def __init__(self, position_weight: float = 1.0, orientation_weight: float = 0.1) -> None:
        self.position_weight = _non_negative("position_weight", position_weight)
        self.orientation_weight = _non_negative("orientation_weight", orientation_weight)
        self._sqrt_w = np.sqrt(np.array([self.position_weight] * 3 + [self.orientation_weight] * 3))
        self._sqrt_w_position_only = np.sqrt(np.array([self.position_weight] * 3 + [0.0] * 3))

    def objective(
        self, jacobian: np.ndarray, twist_desired: np.ndarray, with_orientation: bool = True
    ) -> Objective:
        """``Objective(J'WJ, -J'W xi_d)``; ``with_orientation=False`` uses ``w_o = 0``."""
        sqrt_w = self._sqrt_w if with_orientation else self._sqrt_w_position_only
        Jw = jacobian * sqrt_w[:, None]
        return Objective(Jw.T @ Jw, -(Jw.T @ (twist_desired * sqrt_w)))

    @staticmethod
    def desired_twist(
        position: np.ndarray,
        rotation: np.ndarray,
        position_target: np.ndarray,
        rotation_target: np.ndarray | None,
        dt_s: float,
        max_speed_m_per_s: float,
        max_rate_rad_per_s: float,
    ) -> np.ndarray:
        """Tool twist (6,) that reaches the target in one cycle, capped in norm.

        .. math::  \\dot p_d = \\frac{p^* - p}{dt}, \\quad
                   \\omega_d = \\frac{\\log_3(R^* R^\\top)}{dt}

        each scaled down to norm ``max_speed_m_per_s`` / ``max_rate_rad_per_s`` when larger;
        ``omega_d = 0`` when ``rotation_target`` is None.
        """
        twist = np.zeros(6)
        linear = (position_target - position) * (1.0 / dt_s)
        speed = math.sqrt(linear @ linear)
        if speed > max_speed_m_per_s:
            linear *= max_speed_m_per_s / speed
        twist[:3] = linear
        if rotation_target is not None:
            angular = pin.log3(rotation_target @ rotation.T) * (1.0 / dt_s)
            rate = math.sqrt(angular @ angular)
            if rate > max_rate_rad_per_s:
                angular *= max_rate_rad_per_s / rate
            twist[3:] = angular
        return twist


class PostureTask:
    """Pull the joints toward a reference posture (regularises redundancy).

    .. math::  \\min_v \\tfrac12 w \\| v - k (q_{ref} - q) \\|^2
               \\;\\Rightarrow\\; H = w I, \\; c = -w k (q_{ref} - q)

    (for models with nq == nv and vector-space joints, as all registry arms). The pull
    acts mainly in the null space of the frame task since ``w`` is small.

    Args:
        weight: ``w``, >= 0.
        gain: ``k`` [1/s], >= 0: the posture error decays at this rate when unopposed.
    """

    def __init__(self, weight: float = 1e-3, gain: float = 1.0) -> None:
        self.weight = _non_negative("posture_weight", weight)
        self.gain = _non_negative("posture_gain_per_s", gain)

    def objective(self, q: np.ndarray, q_ref: np.ndarray) -> Objective:
        """``Objective(w I, -w k (q_ref - q))``."""
        n = q.shape[0]
        return Objective(np.eye(n) * self.weight, (q - q_ref) * (self.weight * self.gain))


class DampingTask:
    """Damping of joint velocities (Levenberg-Marquardt term, helps near singularities).

    .. math::  \\min_v \\tfrac12 \\lambda \\| v \\|^2 \\;\\Rightarrow\\; H = \\lambda I, \\; c = 0

    Args:
        weight: ``lambda``, >= 0.
    """

    def __init__(self, weight: float = 1e-6) -> None:
        self.weight = _non_negative("damping", weight)

    def objective(self, n: int) -> Objective:
        """``Objective(lambda I, 0)``."""
        return Objective(np.eye(n) * self.weight, np.zeros(n))
