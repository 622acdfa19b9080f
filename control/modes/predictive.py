"""Automatic mode: the predictive-force rule driven by a model-free tangent estimate."""

from __future__ import annotations

from collections import deque

import numpy as np

from predforce.control.modes.base import (
    CommandGenerator,
    CommandTarget,
    Measurement,
    check_time,
    unpack_measurement,
)
from predforce.control.orientation import OrientationFollower
from predforce.control.rule import check_rotation, target_command
from predforce.control.tangent import TangentEstimator
from predforce.errors import ConfigError, check_number


class PredictiveForceGenerator(CommandGenerator):
    """Pd = Pt' + |Fd| T / fp, with T estimated from the history of Pt alone.

    ``Pt'`` is Pt advanced by its estimated velocity over ``lead_s`` (the time until the
    command takes effect), and T is the estimator's tangent predicted the same distance
    ahead, so the force stays on the tangent while the point moves and the path turns.
    The orientation target follows the measured grasp orientation (torque cancellation),
    predicted ``lead_s`` ahead. With no delay (``lead_s = 0``) this is exactly
    ``Pd = Pt + |Fd| T / fp`` and the measured orientation.

    Every argument is checked (ConfigError naming it): the constructor's numbers, and in
    :meth:`target` the measured point (a finite 3-vector within 1e6 m, see
    :meth:`TangentEstimator.update`), the rotation (a 3x3 rotation matrix, see
    :func:`~predforce.control.rule.check_rotation`) and, with ``lead_s > 0``, the time.
    Before the first estimate (no initial tangent) the tangent is zero and ``Pd = Pt``.
    """

    name = "auto"

    def __init__(
        self,
        estimator: TangentEstimator,
        target_force_n: float,
        stiffness_n_per_m: float,
        lead_s: float,
        velocity_window_s: float = 0.05,
        dt_s: float = 0.001,
    ) -> None:
        if not isinstance(estimator, TangentEstimator):
            raise ConfigError("estimator", estimator, "must be a TangentEstimator")
        self.estimator = estimator
        self.target_force_n = check_number("target_force_n", target_force_n)
        self.stiffness_n_per_m = check_number("stiffness_n_per_m", stiffness_n_per_m, positive=True)
        self.lead_s = check_number("lead_s", lead_s)
        velocity_window_s = check_number("velocity_window_s", velocity_window_s, positive=True)
        dt_s = check_number("dt_s", dt_s, positive=True)
        self.orientation = OrientationFollower(window_s=velocity_window_s, dt_s=dt_s)
        self._points: deque[tuple[float, np.ndarray]] = deque(
            maxlen=max(2, round(velocity_window_s / dt_s) + 1)
        )

    def _velocity(self) -> np.ndarray:
        (t0, p0), (t1, p1) = self._points[0], self._points[-1]
        return (p1 - p0) / (t1 - t0) if t1 > t0 else np.zeros(3)

    def target(self, measurement: Measurement) -> CommandTarget:
        """Run the estimator and the rule on one measurement.

        Raises:
            ConfigError: ``measurement`` not a 3-tuple, ``p_act`` or ``rotation_act`` bad
                (see the class), ``t_s`` not finite (only used with ``lead_s > 0``).
        """
        t_s, p_act, rotation_act = unpack_measurement(measurement)
        rotation_act = check_rotation("rotation_act", rotation_act)
        estimate = self.estimator.update(p_act)  # checks p_act
        # The tangent at Pt: the estimate carried on from where it was evaluated.
        travel_m = self.estimator.travel_since_estimate(p_act)
        if self.lead_s == 0.0:
            # No delay to bridge: aim from Pt itself.
            tangent = self.estimator.predict(travel_m) if travel_m > 0.0 else estimate.tangent
            return CommandTarget(
                target_command(p_act, tangent, self.target_force_n, self.stiffness_n_per_m),
                rotation_act,
                tangent,
                estimate.valid,
            )
        p_act = np.array(p_act, dtype=np.float64)  # (checked by the estimator)
        self.orientation.update(rotation_act)
        self._points.append((check_time("t_s", t_s), p_act))
        velocity = self._velocity()
        speed_m_per_s = max(0.0, float(velocity @ estimate.tangent))
        ahead_m = speed_m_per_s * self.lead_s + max(travel_m, 0.0)
        tangent = self.estimator.predict(ahead_m) if ahead_m > 0.0 else estimate.tangent
        p_ahead = p_act + ahead_m * tangent
        return CommandTarget(
            p_target=target_command(p_ahead, tangent, self.target_force_n, self.stiffness_n_per_m),
            rotation_target=self.orientation.predict(rotation_act, self.lead_s),
            tangent=tangent,
            tangent_valid=estimate.valid,
        )
