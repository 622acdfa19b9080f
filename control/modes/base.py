"""What every command source shares: a measurement in, a target command out."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np


class Measurement(NamedTuple):
    """What the command generator receives from the robot side.

    Attributes:
        t_s: time the measurement was taken [s].
        p_act: measured position of the point of action Pt, world [m].
        rotation_act: measured grasp orientation, world (3x3).
    """

    t_s: float
    p_act: np.ndarray
    rotation_act: np.ndarray


class CommandTarget(NamedTuple):
    """A command source's output for one cycle.

    Attributes:
        p_target: target command position Pd, world [m].
        rotation_target: target tool orientation, world (3x3).
        tangent: the unit tangent the source aimed along (its estimate or its model).
        tangent_valid: whether that tangent comes from a valid estimate this cycle.
    """

    p_target: np.ndarray
    rotation_target: np.ndarray
    tangent: np.ndarray
    tangent_valid: bool


class CommandGenerator(ABC):
    """A source of target commands (Pd and orientation), one per mode."""

    name: str = "base"

    @abstractmethod
    def target(self, measurement: Measurement) -> CommandTarget:
        """Compute this cycle's target from the latest measurement."""
