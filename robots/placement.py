"""Where an arm's base stands in the world."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin


def base_pose(position_m: Sequence[float], rpy_deg: Sequence[float]) -> pin.SE3:
    """The base placement from a position [m] and roll, pitch, yaw angles [deg]."""
    rpy = np.deg2rad(np.asarray(rpy_deg, float))
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.asarray(position_m, float))
