"""Baseline: conventional program control along the designed (nominal) path."""

from __future__ import annotations

import numpy as np

from predforce.control.modes.base import CommandGenerator, CommandTarget, Measurement
from predforce.control.rule import target_command
from predforce.robots.paths import ConstraintPath


class NominalProjector:
    """Finds the arc length on a nominal path nearest a measured point, near the last one.

    The path is tabulated every ``spacing_m``; each query searches ``search_m`` either
    side of the previous answer, so the projection cannot jump to a far branch.
    """

    def __init__(
        self, path: ConstraintPath, spacing_m: float = 5e-4, search_m: float = 0.05
    ) -> None:
        count = max(2, int(np.ceil(path.length_m / spacing_m)) + 1)
        self._s = np.linspace(0.0, path.length_m, count)
        self._points = path.points(self._s)
        self._half_window = max(2, int(np.ceil(search_m / spacing_m)))
        self._index = 0

    def project(self, point: np.ndarray) -> float:
        """Arc length [m] of the tabulated nominal point nearest ``point``."""
        lo = max(0, self._index - self._half_window)
        hi = min(len(self._s), self._index + self._half_window + 1)
        diff = self._points[lo:hi] - point
        self._index = lo + int(np.argmin(np.einsum("ij,ij->i", diff, diff)))
        return float(self._s[self._index])


class ModelBasedGenerator(CommandGenerator):
    """Pd = P_nom(s_hat) + |Fd| T_nom(s_hat) / fp, with s_hat the projection of Pt.

    The command follows the designed path; any difference between design and the true
    path appears as force across the true path (the weakness the patent addresses).
    """

    name = "model-based"

    def __init__(
        self,
        nominal_path: ConstraintPath,
        grasp_rotation0: np.ndarray,
        target_force_n: float,
        stiffness_n_per_m: float,
    ) -> None:
        self.nominal_path = nominal_path
        self.grasp_rotation0 = np.asarray(grasp_rotation0, dtype=float).copy()
        self.target_force_n = target_force_n
        self.stiffness_n_per_m = stiffness_n_per_m
        self._projector = NominalProjector(nominal_path)

    def target(self, measurement: Measurement) -> CommandTarget:
        """Aim along the nominal tangent from the nominal point nearest Pt."""
        s_hat = self._projector.project(measurement.p_act)
        tangent = self.nominal_path.tangent(s_hat)
        return CommandTarget(
            p_target=target_command(
                self.nominal_path.point(s_hat),
                tangent,
                self.target_force_n,
                self.stiffness_n_per_m,
            ),
            rotation_target=self.nominal_path.rotation(s_hat) @ self.grasp_rotation0,
            tangent=tangent,
            tangent_valid=True,
        )
