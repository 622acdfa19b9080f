"""Baseline: force accommodation with a force vector sent once (as flown on ETS-VII)."""

from __future__ import annotations

import numpy as np

from predforce.control.modes.base import (
    CommandGenerator,
    CommandTarget,
    Measurement,
    unpack_measurement,
)
from predforce.control.rule import check_rotation, target_command
from predforce.errors import check_number, check_vector


class ForceAccommodationGenerator(CommandGenerator):
    """Pd = Pt + F_sent / fp with a fixed ``F_sent`` (e.g. |Fd| times the initial tangent).

    The arm complies so that the measured force equals the vector sent from the ground;
    nothing updates its direction, so the force turns across the path as the path turns.
    The orientation is compliant: it follows the measured grasp orientation.

    Raises:
        ConfigError: ``force_in_world_n`` not a finite 3-vector, ``stiffness_n_per_m`` not
            finite and > 0; in :meth:`target`, a bad measured point or rotation.
    """

    name = "force-accommodation"

    def __init__(self, force_in_world_n: np.ndarray, stiffness_n_per_m: float) -> None:
        self.force_in_world_n = check_vector("force_in_world_n", force_in_world_n)
        self.stiffness_n_per_m = check_number("stiffness_n_per_m", stiffness_n_per_m, positive=True)
        norm = float(np.linalg.norm(self.force_in_world_n))
        self._direction = self.force_in_world_n / norm if norm > 0 else np.zeros(3)
        self._force_n = norm

    def target(self, measurement: Measurement) -> CommandTarget:
        """Offset Pt by the fixed force over the stiffness."""
        _, p_act, rotation_act = unpack_measurement(measurement)
        return CommandTarget(
            p_target=target_command(p_act, self._direction, self._force_n, self.stiffness_n_per_m),
            rotation_target=check_rotation("rotation_act", rotation_act),
            tangent=self._direction,
            tangent_valid=True,
        )
