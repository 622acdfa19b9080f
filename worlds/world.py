"""What the closed loop needs of a world (docs/method.md 5.5): kinematic or MuJoCo."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from predforce.control.onboard import SensorSample
from predforce.worlds.truss import PlantState


class World(Protocol):
    """A simulated world, one control cycle at a time.

    ``q`` is the arm's joints the controller's QP works on and ``p_tool``,
    ``rotation_tool`` their tool pose (the command in force, Pc); ``force_n`` and
    ``torque_n_m`` the wrench the tool applies to the object as the world reports it;
    ``state`` the mechanism's truth and ``clearance_m`` the arm's true clearance from the
    scene (docs/method.md 5.6), for metrics and checks only.
    """

    name: str
    q: np.ndarray
    p_tool: np.ndarray
    rotation_tool: np.ndarray
    force_n: np.ndarray
    torque_n_m: np.ndarray
    state: PlantState
    clearance_m: float

    @property
    def q_drawn(self) -> np.ndarray:
        """The joints a viewer draws: where the arm is (the encoders in MuJoCo)."""
        ...

    def grasp_rotation_now(self) -> np.ndarray:
        """The grasp orientation the structure imposes now (truth)."""
        ...

    def measure(self, t_s: float) -> SensorSample:
        """The sensors' sample at ``t_s``."""
        ...

    def step(self, v: np.ndarray, dt_s: float) -> None:
        """The arm moves by the QP's joint velocities ``v`` over the cycle."""
        ...

    def advance(self, dt_s: float) -> None:
        """The rest of the world (the plant, the physics) moves over the cycle."""
        ...
