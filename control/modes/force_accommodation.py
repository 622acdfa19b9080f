"""Baseline: force accommodation with a force vector sent once (as flown on ETS-VII)."""

from __future__ import annotations

import numpy as np

from predforce.control.modes.base import CommandGenerator, CommandTarget, Measurement


class ForceAccommodationGenerator(CommandGenerator):
    """Pd = Pt + F_sent / fp with a fixed ``F_sent`` (e.g. |Fd| times the initial tangent).

    The arm complies so that the measured force equals the vector sent from the ground;
    nothing updates its direction, so the force turns across the path as the path turns.
    The orientation is compliant: it follows the measured grasp orientation.
    """

    name = "force-accommodation"

    def __init__(self, force_in_world_n: np.ndarray, stiffness_n_per_m: float) -> None:
        self.force_in_world_n = np.asarray(force_in_world_n, dtype=float).copy()
        self.stiffness_n_per_m = stiffness_n_per_m
        norm = float(np.linalg.norm(self.force_in_world_n))
        self._direction = self.force_in_world_n / norm if norm > 0 else np.zeros(3)

    def target(self, measurement: Measurement) -> CommandTarget:
        """Offset Pt by the fixed force over the stiffness."""
        return CommandTarget(
            p_target=measurement.p_act + self.force_in_world_n / self.stiffness_n_per_m,
            rotation_target=measurement.rotation_act,
            tangent=self._direction,
            tangent_valid=True,
        )
