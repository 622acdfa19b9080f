"""Cost terms of the velocity QP: validated weights that the controller assembles.

The controller builds ``H`` and ``c`` of all terms in one place, each cycle, without
intermediate per-task matrices (that is most of its speed); the terms are::

    frame task:    1/2 |J v - xi_d|_W^2      ->  H += J^T W J,   c -= J^T W xi_d
    posture task:  1/2 w |v - k (q_ref - q)|^2  ->  H += w I,     c += w k (q - q_ref)
    damping:       1/2 lambda |v|^2          ->  H += lambda I

with ``J`` the tool Jacobian (6, nv) in LOCAL_WORLD_ALIGNED (linear rows first),
``xi_d = [p_dot_d; omega_d]`` the desired twist and ``W = diag(w_p I3, w_o I3)``.
"""

from __future__ import annotations

import numpy as np

from predforce.errors import check_number


class FrameTask:
    """Track a desired tool twist in the least-squares sense (weights ``W``).

    Args:
        position_weight: ``w_p`` [1/(m/s)^2 cost scale], >= 0.
        orientation_weight: ``w_o``, >= 0 (0: orientation left free).
    """

    def __init__(self, position_weight: float = 1.0, orientation_weight: float = 0.1) -> None:
        self.position_weight = check_number("position_weight", position_weight)
        self.orientation_weight = check_number("orientation_weight", orientation_weight)

    def weights(self, with_orientation: bool = True) -> np.ndarray:
        """The diagonal of ``W`` (6,); ``w_o = 0`` when ``with_orientation`` is False."""
        w_o = self.orientation_weight if with_orientation else 0.0
        return np.array([self.position_weight] * 3 + [w_o] * 3)


class PostureTask:
    """Pull the joints toward a reference posture (regularises redundancy).

    The posture error is ``q - q_ref`` for vector-space joints and
    ``pin.difference(q_ref, q)`` (nv,) when the arm has continuous joints. The pull acts
    mainly in the null space of the frame task since ``w`` is small.

    Args:
        weight: ``w``, >= 0.
        gain: ``k`` [1/s], >= 0: the posture error decays at this rate when unopposed.
    """

    def __init__(self, weight: float = 1e-3, gain: float = 1.0) -> None:
        self.weight = check_number("posture_weight", weight)
        self.gain = check_number("posture_gain_per_s", gain)


class DampingTask:
    """Damping of joint velocities (Levenberg-Marquardt term, helps near singularities).

    Args:
        weight: ``lambda``, >= 0.
    """

    def __init__(self, weight: float = 1e-6) -> None:
        self.weight = check_number("damping", weight)
