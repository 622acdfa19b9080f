"""The wrist force/torque sensor: MuJoCo's force and torque sensors at the flange site,
turned into the wrench the tool applies to the object.

MuJoCo reports, in the site frame, the wrench ``(F_s, tau_s)`` the last arm link exerts
on the flange subtree (flange, hand, tool; ``m`` its mass, ``c`` its centre of mass). At
rest that wrench, the subtree's weight ``m g`` and what the object exerts on the tool
balance, so what the tool applies to the object is (``R`` the site's orientation, ``p``
its position, Pt the tool point the torque is taken about):

    F   = R F_s + m g
    tau = R tau_s + (p - Pt) x (R F_s) + (c - Pt) x (m g)

The ``m g`` terms are the gravity compensation for the tool's own weight (a calibration,
as on a real sensor); the hand's inertia is not compensated. A test pushes the tool with
a known wrench to check the signs. Optional Gaussian noise (per axis, per cycle) and a
constant bias are added to the sensor's own readings.
"""

from __future__ import annotations

import mujoco
import numpy as np


class WristSensor:
    """Reads the flange's force/torque sensor, gravity-compensated, in the base frame.

    Args:
        model: the compiled scene.
        flange_body: the body the sensor measures (it and everything it carries).
        site: the sensor site.
        force_adr, torque_adr: the sensors' sensordata addresses.
        noise_n: standard deviation of the force noise per axis [N] (torque: 0.1 m times).
        bias_n: constant force bias in the sensor frame [N], (3,).
        rng: the noise generator.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        flange_body: int,
        site: int,
        force_adr: int,
        torque_adr: int,
        noise_n: float,
        bias_n: np.ndarray,
        rng: np.random.Generator,
    ) -> None:
        self._site = site
        self._force = slice(force_adr, force_adr + 3)
        self._torque = slice(torque_adr, torque_adr + 3)
        self._body = flange_body
        self._weight_n = model.body_subtreemass[flange_body] * model.opt.gravity.copy()
        self.noise_n = noise_n
        self.bias_n = np.asarray(bias_n, dtype=float)
        self._rng = rng

    def read(self, data: mujoco.MjData, p_tool: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(force [N], torque about ``p_tool`` [N m]) the tool applies to the object, in the
        base (world) frame, from the sensors' readings of the last physics step."""
        rotation = data.site_xmat[self._site].reshape(3, 3)
        f_sensor = data.sensordata[self._force] + self.bias_n
        t_sensor = data.sensordata[self._torque].copy()
        if self.noise_n > 0.0:
            f_sensor = f_sensor + self._rng.normal(0.0, self.noise_n, 3)
            t_sensor = t_sensor + self._rng.normal(0.0, 0.1 * self.noise_n, 3)
        f_parent = rotation @ f_sensor  # the parent link on the subtree, world frame
        t_parent = rotation @ t_sensor  # about the site
        site = data.site_xpos[self._site]
        com = data.subtree_com[self._body]
        force = f_parent + self._weight_n
        # Moment balance of the subtree about p_tool: parent wrench + weight + object's = 0.
        torque = t_parent + _cross(site - p_tool, f_parent) + _cross(com - p_tool, self._weight_n)
        return force, torque


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two 3-vectors (np.cross costs ~20 us a call; this is the hot path)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
