"""Simulated operators: an *assisted* one who follows the marks, an *unassisted* one who
sees only the scene and a force readout. Both are :class:`InputSource` s of manual mode.

Both close the same loop law on what they perceive, ``theta`` seconds late:

    forward speed  a' = k_i e_t,   u_t = a + k_p e_t          (e_t: the drive amount [m])
    deflection     u  = sat([(u_t f + k_c c) / v_max ; k_r r / omega_max] + n)

Both lower their gains with the delay in their loop (crossover model: gain times loop
delay held constant): ``k = k_0 theta_0 / (theta + round trip)``. With ``f`` the unit
forward direction, ``c`` the cancel motion [m] and ``r`` the torque-cancel
rotation [rad], all in the device frame; ``sat`` clips each axis to [-1, 1]; ``n`` is
motor noise (an Ornstein-Uhlenbeck process, std ``motor_noise``, time constant 0.1 s).
The forward speed is the operator's "how hard am I pushing": they hold it and adjust it
to the drive mark (an integrating, crossover-model operator, McRuer & Jex 1967).

**Assisted** (docs/method.md section 3): ``f``, ``e_t``, ``c``, ``r`` are read off the marks,
which are already in the device frame; reaction time ``theta`` = 0.25 s.

**Unassisted**: from the scene they see the direction of travel ``T`` (perception noise
``perception_noise_deg``) and from the force readout ``F = fp D`` the same errors, but in
the *view* frame (here the command frame); they must rotate them into the device frame by
the view-device misalignment ``alpha`` in their head. Model (stated assumptions):

- mental rotation takes time linear in the angle (Shepard & Metzler 1971, "Mental rotation
  of three-dimensional objects", Science 171:701-703): each decision takes
  ``theta(alpha) = theta_0 + |alpha| / omega_mr``, ``omega_mr`` = 120 deg/s (a familiar 2-D
  stick mapping; Shepard & Metzler measured ~60 deg/s for 3-D shapes). The operator acts
  on percepts ``theta(alpha)`` old and lowers their gains by ``theta_0 / theta(alpha)`` to
  stay stable (the crossover model keeps gain times delay constant);
- the rotation they apply is ``alpha_hat = (1 - b) alpha + eps``, ``eps ~ N(0, s_0 + c
  |alpha|)`` redrawn at every decision: under-rotation ``b`` = 0.1 and scatter growing
  with the angle (aiming errors under rotated visuomotor mappings grow with the rotation,
  Cunningham 1989, J. Exp. Psychol. Hum. Percept. Perform. 15:493-506); s_0 = 3 deg,
  c = 0.15. At alpha = 0 the unassisted operator differs from the assisted one only by
  the perception noise and this scatter.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from predforce.control.assist import StationView, axis_angle_rotation
from predforce.control.devices.base import DeviceInput, sanitize
from predforce.control.rule import decompose
from predforce.errors import ConfigError, check_non_negative_fields

OPERATOR_MODELS = ("assisted", "unassisted")


@dataclass(frozen=True)
class OperatorParams:
    """Parameters of the simulated operators (defaults as in the module docstring).

    Attributes:
        reaction_time_s: perception-to-action delay theta_0 [s] (0.2-0.3 s for a human).
        speed_gain_per_s2: k_i, rate of change of forward speed per metre of drive error.
        drive_gain_per_s: k_p, forward speed per metre of drive error.
        cancel_gain_per_s: k_c, cross speed per metre of cancel error.
        torque_gain_per_s: k_r, angular rate per radian of torque-cancel error.
        motor_noise: std of the deflection noise (fraction of full deflection).
        motor_noise_time_s: correlation time of the motor noise [s].
        saturation: largest deflection the operator uses, <= 1.
        mental_rotation_deg_per_s: omega_mr (unassisted).
        rotation_bias: under-rotation fraction b (unassisted).
        rotation_scatter_deg: s_0 (unassisted).
        rotation_scatter_per_deg: c (unassisted).
        perception_noise_deg: error of the direction of travel seen in the scene (unassisted).
    """

    reaction_time_s: float = 0.25
    speed_gain_per_s2: float = 15.0
    drive_gain_per_s: float = 5.0
    cancel_gain_per_s: float = 3.0
    torque_gain_per_s: float = 3.0
    motor_noise: float = 0.01
    motor_noise_time_s: float = 0.1
    saturation: float = 1.0
    mental_rotation_deg_per_s: float = 120.0
    rotation_bias: float = 0.1
    rotation_scatter_deg: float = 3.0
    rotation_scatter_per_deg: float = 0.15
    perception_noise_deg: float = 3.0

    def __post_init__(self) -> None:
        check_non_negative_fields(self, "operator")
        if not 0.0 < self.saturation <= 1.0:
            raise ConfigError("operator.saturation", self.saturation, "must be in (0, 1]")
        if self.mental_rotation_deg_per_s <= 0.0 or self.motor_noise_time_s <= 0.0:
            raise ConfigError("operator", self, "rates and time constants must be > 0")


class _Percept:
    """What the control law needs, in the device frame."""

    __slots__ = ("cancel_m", "drive_m", "forward", "torque_rad")

    def __init__(
        self, forward: np.ndarray, drive_m: float, cancel_m: np.ndarray, torque_rad: np.ndarray
    ) -> None:
        self.forward = forward
        self.drive_m = drive_m
        self.cancel_m = cancel_m
        self.torque_rad = torque_rad


class _SimulatedOperator:
    """The shared loop law, reaction delay, noise and saturation."""

    live = False
    name = "operator"

    def __init__(
        self,
        params: OperatorParams,
        dt_s: float,
        max_speed_m_per_s: float,
        max_rate_rad_per_s: float,
        rng: np.random.Generator,
        round_trip_s: float = 0.0,
    ) -> None:
        self.params = params
        self.dt_s = dt_s
        self.max_speed_m_per_s = max_speed_m_per_s
        self.max_rate_rad_per_s = max_rate_rad_per_s
        self.rng = rng
        self._speed_m_per_s = 0.0
        self._noise = np.zeros(6)
        self._views: deque[tuple[float, StationView]] = deque()
        self.round_trip_s = round_trip_s
        self.gain_scale = params.reaction_time_s / (params.reaction_time_s + round_trip_s)

    def _delayed_view(self, t_s: float, view: StationView, delay_s: float) -> StationView | None:
        self._views.append((t_s, view))
        seen: StationView | None = None
        while self._views and self._views[0][0] <= t_s - delay_s + 1e-9:
            seen = self._views.popleft()[1]
        if seen is not None:
            self._views.appendleft((t_s - delay_s, seen))
        return seen

    def _deflection(self, percept: _Percept | None) -> np.ndarray:
        p = self.params
        command = np.zeros(6)
        if percept is not None:
            k = self.gain_scale
            self._speed_m_per_s += self.dt_s * k * p.speed_gain_per_s2 * percept.drive_m
            limit = p.saturation * self.max_speed_m_per_s
            self._speed_m_per_s = min(max(self._speed_m_per_s, -limit), limit)
            speed = self._speed_m_per_s + k * p.drive_gain_per_s * percept.drive_m
            velocity = speed * percept.forward + k * p.cancel_gain_per_s * percept.cancel_m
            command[:3] = velocity / self.max_speed_m_per_s
            command[3:] = k * p.torque_gain_per_s * percept.torque_rad / self.max_rate_rad_per_s
        if p.motor_noise > 0.0:
            decay = self.dt_s / p.motor_noise_time_s
            self._noise += -decay * self._noise + p.motor_noise * math.sqrt(
                2.0 * decay
            ) * self.rng.standard_normal(6)
        return np.clip(command + self._noise, -p.saturation, p.saturation)

    def close(self) -> None:
        """Nothing to release."""


class AssistedOperator(_SimulatedOperator):
    """Follows the marks ``reaction_time_s`` late (see the module docstring)."""

    name = "assisted"

    def read_input(self, t_s: float, view: StationView) -> DeviceInput:
        """The deflection for the marks seen ``reaction_time_s`` ago."""
        seen = self._delayed_view(t_s, view, self.params.reaction_time_s)
        percept = None
        if seen is not None:
            cues = seen.cues
            percept = _Percept(
                cues.drive.direction,
                cues.drive.amount,
                cues.cancel.motion,
                cues.torque_cancel.motion,
            )
        return sanitize(self._deflection(percept))


class UnassistedOperator(_SimulatedOperator):
    """Sees the scene and the force readout; rotates view -> device in the head.

    Args:
        misalignment_axis: axis of the view -> device rotation (the device frame's axis).
        misalignment_rad: the view-device angle alpha at the start [rad] (sets the
            decision time; the angle used for the rotation is read from the view).
        target_offset_m: the wanted D along the path, |Fd| / fp [m] (from the readout).
    """

    name = "unassisted"

    def __init__(
        self,
        params: OperatorParams,
        dt_s: float,
        max_speed_m_per_s: float,
        max_rate_rad_per_s: float,
        rng: np.random.Generator,
        misalignment_axis: np.ndarray,
        misalignment_rad: float,
        target_offset_m: float,
        round_trip_s: float = 0.0,
    ) -> None:
        super().__init__(params, dt_s, max_speed_m_per_s, max_rate_rad_per_s, rng, round_trip_s)
        self.target_offset_m = target_offset_m
        self.axis = np.asarray(misalignment_axis, dtype=float)
        alpha_deg = abs(math.degrees(misalignment_rad))
        self.decision_time_s = params.reaction_time_s + alpha_deg / params.mental_rotation_deg_per_s
        self.gain_scale = params.reaction_time_s / (self.decision_time_s + round_trip_s)
        self._next_decision_s = 0.0
        self._view_to_device = np.eye(3)

    def _rotation_estimate(self, seen: StationView) -> np.ndarray:
        """The view -> device rotation the operator works out: by ``alpha_hat``."""
        p = self.params
        alpha = self._true_angle(seen)
        scatter = math.radians(p.rotation_scatter_deg) + p.rotation_scatter_per_deg * abs(alpha)
        alpha_hat = (1.0 - p.rotation_bias) * alpha + scatter * self.rng.standard_normal()
        return axis_angle_rotation(self.axis, alpha_hat).T

    def _percept(self, seen: StationView) -> _Percept:
        view_to_device = self._view_to_device
        tangent = self._perceived_tangent(seen.tangent)
        split = decompose(seen.d_paired, tangent)
        drive_m = self.target_offset_m - split.along_m
        torque_in_view = seen.device_to_command @ seen.cues.torque_cancel.motion
        return _Percept(
            view_to_device @ tangent,
            drive_m,
            view_to_device @ -split.d_cross,
            view_to_device @ torque_in_view,
        )

    def _true_angle(self, seen: StationView) -> float:
        return float(pin.log3(seen.device_to_command) @ self.axis)

    def _perceived_tangent(self, tangent: np.ndarray) -> np.ndarray:
        sigma = math.radians(self.params.perception_noise_deg)
        if sigma == 0.0:
            return tangent
        tilted = tangent + sigma * self.rng.standard_normal(3)
        tilted -= (tilted @ tangent - 1.0) * tangent
        return tilted / np.linalg.norm(tilted)

    def read_input(self, t_s: float, view: StationView) -> DeviceInput:
        """Act on percepts ``decision_time_s`` old; a new mental rotation every decision."""
        seen = self._delayed_view(t_s, view, self.decision_time_s)
        percept = None
        if seen is not None:
            if t_s >= self._next_decision_s:
                self._view_to_device = self._rotation_estimate(seen)
                self._next_decision_s = t_s + self.decision_time_s
            percept = self._percept(seen)
        return sanitize(self._deflection(percept))
