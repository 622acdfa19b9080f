"""Baseline: conventional program control along the designed (nominal) path."""

from __future__ import annotations

import numpy as np

from predforce.control.modes.base import (
    CommandGenerator,
    CommandTarget,
    Measurement,
    unpack_measurement,
)
from predforce.control.rule import check_rotation, target_command
from predforce.control.tangent.base import MAX_POSITION_M
from predforce.errors import ConfigError, check_number, check_vector
from predforce.robots.paths import ConstraintPath

_F64 = np.dtype(np.float64)
_MAX_POSITION2 = MAX_POSITION_M**2


class NominalProjector:
    """Finds the arc length on a nominal path nearest a measured point, near the last one.

    The path is tabulated every ``spacing_m``; each query searches ``search_m`` either
    side of the previous answer, so the projection cannot jump to a far branch.
    """

    def __init__(
        self, path: ConstraintPath, spacing_m: float = 5e-4, search_m: float = 0.05
    ) -> None:
        if not isinstance(path, ConstraintPath):
            raise ConfigError("path", path, "must be a ConstraintPath")
        spacing_m = check_number("spacing_m", spacing_m, positive=True)
        search_m = check_number("search_m", search_m, positive=True)
        if path.length_m / spacing_m > 1e7:
            raise ConfigError("spacing_m", spacing_m, "too fine for the path (> 1e7 points)")
        count = max(2, int(np.ceil(path.length_m / spacing_m)) + 1)
        self._s = np.linspace(0.0, path.length_m, count)
        self._points = path.points(self._s)
        self._half_window = max(2, int(np.ceil(search_m / spacing_m)))
        self._index = 0

    def project(self, point: np.ndarray) -> float:
        """Arc length [m] of the tabulated nominal point nearest ``point``.

        Raises:
            ConfigError: ``point`` not a finite 3-vector within 1e6 m.
        """
        if not (type(point) is np.ndarray and point.dtype is _F64 and point.shape == (3,)):
            point = check_vector("p_act", point)
        x, y, z = point.tolist()
        if not x * x + y * y + z * z <= _MAX_POSITION2:
            check_vector("p_act", point)  # names NaN/inf
            raise ConfigError("p_act", point, f"must be within {MAX_POSITION_M:g} m of the origin")
        lo = max(0, self._index - self._half_window)
        hi = min(len(self._s), self._index + self._half_window + 1)
        diff = self._points[lo:hi] - point
        self._index = lo + int(np.argmin(np.einsum("ij,ij->i", diff, diff)))
        return float(self._s[self._index])


class ModelBasedGenerator(CommandGenerator):
    """Pd = P_nom(s_hat) + |Fd| T_nom(s_hat) / fp, with s_hat the projection of Pt.

    The command follows the designed path; any difference between design and the true
    path appears as force across the true path (the weakness the patent addresses).
    The measured rotation is not used (the target rotation follows the design).

    Raises:
        ConfigError: a bad constructor argument; in :meth:`target`, a bad measured point.
    """

    name = "model-based"

    def __init__(
        self,
        nominal_path: ConstraintPath,
        grasp_rotation0: np.ndarray,
        target_force_n: float,
        stiffness_n_per_m: float,
    ) -> None:
        self._projector = NominalProjector(nominal_path)
        self.nominal_path = nominal_path
        self.grasp_rotation0 = check_rotation("grasp_rotation0", grasp_rotation0).copy()
        self.target_force_n = check_number("target_force_n", target_force_n)
        self.stiffness_n_per_m = check_number("stiffness_n_per_m", stiffness_n_per_m, positive=True)

    def target(self, measurement: Measurement) -> CommandTarget:
        """Aim along the nominal tangent from the nominal point nearest Pt."""
        _, p_act, _ = unpack_measurement(measurement)
        s_hat = self._projector.project(p_act)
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
