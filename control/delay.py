"""What crosses the link between the ground (operator, assist, generator) and the robot,
and what the ground needs to work under its delay.

Delay compensation (docs/method.md section 3) needs three things from the ground side:

- a :class:`CommandHistory` of the commands sent, keyed by their send time (the *stamp*).
  The robot echoes in its telemetry the stamp of the command that was in force when Pt was
  measured, so the ground pairs Pt with the right Pc:
  ``D_m = Pc(stamp) - Pt(t_m)`` is the force ``F / fp`` that was really applied at ``t_m``;
- an estimate of the plant's admittance along the path, fitted online from the paired
  telemetry (:class:`AdmittanceFit`): ``v = g (F_t - f)`` for ``F_t > f``;
- a model of the advance of the point driven by the commands already sent
  (:class:`AdvanceModel`, a Smith predictor): the point will have moved
  ``ahead = s(latest) - s(stamp)`` along the path by the time a command sent now arrives,
  where ``s`` is the model's path coordinate after each sent command. It uses the
  commands in flight, not the measured speed: predicting from the measured speed closes a
  positive-feedback loop through the round trip and diverges from 0.5 s on;
- the grasp orientation on arrival, ``exp(w ahead) R_m`` with ``w`` the rotation per metre
  of travel seen in the telemetry (:class:`RotationRate`): left at the measured ``R_m``,
  the commanded orientation lags the structure's rotation (hinge swing, mast twist) by the
  round trip and its torque resists the motion.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections import deque
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from predforce.errors import RuntimeFaultError, check_in_range


class SentCommand(NamedTuple):
    """A command as sent up: its stamp (send time [s]), position [m] and orientation.

    ``along_m`` is the shared-control channel (docs/method.md, "Shared control"): the
    wanted ``D . T = F_t / fp`` along the path [m], which the on-board local loop applies
    along its own tangent from its own measurements (``p_cmd`` and ``rotation_cmd`` are
    then the ground's bookkeeping, not used by the arm). None: a plain pose command.
    ``orientation_release`` is the ground supervisor's
    :class:`~predforce.control.supervisor.OrientationRelease` (0: none): the arm's QP aims at
    the position alone (a relax with a joint at its limit). Echoed in telemetry,
    ``p_cmd``/``rotation_cmd`` are the arm's command in force.
    """

    stamp_s: float
    p_cmd: np.ndarray
    rotation_cmd: np.ndarray
    along_m: float | None = None
    orientation_release: int = 0


class Telemetry(NamedTuple):
    """What the robot sends down every cycle.

    Attributes:
        t_s: time Pt was measured [s].
        p_act: measured point of action Pt, world [m].
        rotation_act: measured grasp orientation, world (3x3).
        command_stamp_s: send time of the command in force when Pt was measured [s].
        latched: the latch sensor saw a latch holding the structure.
        at_end: the end-stop sensor saw the end of travel.
        command: the arm's command in force then (echoed, so a ground station that did not
            send it, with the generator on board, can pair Pt with it), or None.
        force_n: the measured force the tool applied [N], or None.
        torque_n_m: the measured torque the tool applied [N m], or None.
        q: the joint positions then, or None.
        qp_ok: the arm's last QP succeeded.
        supervisor_action: the on-board supervisor's last action (``Action`` value, 0: none).
        supervisor_reason: the trigger of that action ("" when none), for the display.
    """

    t_s: float
    p_act: np.ndarray
    rotation_act: np.ndarray
    command_stamp_s: float
    latched: bool = False
    at_end: bool = False
    command: SentCommand | None = None
    force_n: np.ndarray | None = None
    torque_n_m: np.ndarray | None = None
    q: np.ndarray | None = None
    qp_ok: bool = True
    supervisor_action: int = 0
    supervisor_reason: str = ""


class CommandHistory:
    """The commands sent, looked up by stamp; keeps the last ``horizon_s`` of them.

    Args:
        horizon_s: how long commands are kept [s]: at least the round trip plus jitter.
    """

    def __init__(self, horizon_s: float) -> None:
        self.horizon_s = check_in_range("horizon_s", horizon_s, 0.0, 1e4)
        self._stamps: deque[float] = deque()
        self._commands: deque[SentCommand] = deque()

    def __len__(self) -> int:
        return len(self._commands)

    def append(self, command: SentCommand) -> None:
        """Record a sent command (stamps strictly increasing) and forget the too old."""
        if self._stamps and command.stamp_s <= self._stamps[-1]:
            raise RuntimeFaultError(
                f"stamp_s={command.stamp_s!r}: stamps must increase (last {self._stamps[-1]!r})"
            )
        self._stamps.append(command.stamp_s)
        self._commands.append(command)
        while len(self._stamps) > 2 and self._stamps[1] < command.stamp_s - self.horizon_s:
            self._stamps.popleft()
            self._commands.popleft()

    def at(self, stamp_s: float) -> SentCommand:
        """The command sent at ``stamp_s`` (or the last one sent before it, or the oldest)."""
        if not self._commands:
            raise LookupError("no command has been sent")
        index = bisect_right(self._stamps, stamp_s + 1e-12) - 1
        return self._commands[max(index, 0)]

    def since(self, stamp_s: float) -> list[SentCommand]:
        """The commands sent after ``stamp_s``, oldest first."""
        index = bisect_right(self._stamps, stamp_s + 1e-12)
        return [self._commands[i] for i in range(index, len(self._commands))]

    @property
    def latest(self) -> SentCommand:
        """The command sent last."""
        return self._commands[-1]


class AdmittanceFit:
    """Online fit of the plant's admittance along the path: ``v = g (F_t - f)``.

    From each distinct telemetry sample: ``v`` the speed along the tangent over the newest
    ``window_s`` of measurements and ``F_t`` the paired force along the tangent averaged
    over the same window. Samples with ``|v| >= min_speed`` and ``F_t > 0`` (the point
    moving under a forward force; stops at latches and end stops are skipped) enter an
    exponentially weighted least-squares fit of ``v = a F_t + c`` (forgetting time
    ``memory_s``, plus a weak prior ``a = c = 0`` of weight ``prior_weight`` samples), so
    ``g = a`` and ``f = -c / a``.

    Gain limits keep the prediction on the safe side: ``0 <= g <= max_admittance`` and
    ``0 <= f``; until ``min_samples`` (weighted) samples are in, ``g = 0`` (no predicted
    advance: the uncompensated loop).

    Args:
        window_s: window of the speed and mean force [s].
        memory_s: forgetting time of the fit [s].
        min_speed_m_per_s: slowest speed that counts as moving [m/s].
        max_admittance: the largest ``g`` used [m / (N s)].
        prior_weight: weight of the prior ``a = c = 0`` [samples].
        min_samples: weighted samples needed before the fit is used.
    """

    def __init__(
        self,
        window_s: float = 0.05,
        memory_s: float = 5.0,
        min_speed_m_per_s: float = 1e-3,
        max_admittance: float = 0.05,
        prior_weight: float = 1.0,
        min_samples: float = 500.0,
    ) -> None:
        self.window_s = check_in_range("window_s", window_s, 1e-6, 1e3)
        self.min_samples = check_in_range("min_samples", min_samples, 0.0, 1e9)
        self.memory_s = check_in_range("memory_s", memory_s, 1e-3, 1e6)
        self.min_speed_m_per_s = check_in_range("min_speed_m_per_s", min_speed_m_per_s, 0.0, 1e3)
        self.max_admittance = check_in_range("max_admittance", max_admittance, 0.0, 1e6)
        self.prior_weight = check_in_range("prior_weight", prior_weight, 1e-9, 1e9)
        self._samples: deque[tuple[float, np.ndarray, float]] = deque()
        self._force_sum = 0.0
        # weighted sums of 1, F, F^2, v, F v
        self._sums = np.zeros(5)
        self._last_t = -math.inf
        self.admittance = 0.0
        self.friction_n = 0.0

    def update(self, t_s: float, p_act: np.ndarray, tangent: np.ndarray, force_n: float) -> None:
        """Add a paired sample (repeats of the same time are ignored) and refit."""
        if t_s <= self._last_t:
            return
        dt = t_s - self._last_t
        self._last_t = t_s
        self._samples.append((t_s, p_act, force_n))
        self._force_sum += force_n
        while len(self._samples) > 2 and self._samples[1][0] <= t_s - self.window_s:
            self._force_sum -= self._samples.popleft()[2]
        (t0, p0, _), (t1, p1, _) = self._samples[0], self._samples[-1]
        if t1 <= t0:
            return
        speed = float((p1 - p0) @ tangent) / (t1 - t0)
        force = self._force_sum / len(self._samples)
        if abs(speed) < self.min_speed_m_per_s or force <= 0.0:
            return
        self._sums *= math.exp(-min(dt, self.memory_s) / self.memory_s)
        self._sums += (1.0, force, force * force, speed, force * speed)
        n, sf, sff, sv, sfv = self._sums
        if n < self.min_samples:
            return
        w = self.prior_weight
        det = (sff + w) * (n + w) - sf * sf
        slope = (sfv * (n + w) - sf * sv) / det
        offset = ((sff + w) * sv - sf * sfv) / det
        self.admittance = min(max(slope, 0.0), self.max_admittance)
        self.friction_n = max(-offset / slope, 0.0) if slope > 0.0 else 0.0

    def speed(self, force_n: float) -> float:
        """Predicted speed along the path under the force ``force_n`` along it [m/s]."""
        excess = abs(force_n) - self.friction_n
        return math.copysign(self.admittance * excess, force_n) if excess > 0.0 else 0.0


class AdvanceModel:
    """Smith predictor of the point's advance along the path, driven by the sent commands.

    Model state after each sent command ``k`` (one cycle ``dt`` apart, applied in order at
    the robot): ``a_k`` the modelled force offset ``D . T`` [m] and ``s_k`` the modelled
    path coordinate [m]:

        a_k = a_{k-1} + (Pc_k - Pc_{k-1}) . T,     v_k = g(fp a_k),
        s_k = s_{k-1} + v_k dt,                      a_k <- a_k - v_k dt

    with ``g(F)`` the fitted admittance (:class:`AdmittanceFit`) and ``T`` the current tangent.
    The advance between the command in force when Pt was measured (stamp ``c``) and the
    last one sent is ``ahead = s(latest) - s(c)``: how far the point will have moved when a
    command sent now arrives. The model runs free; the measurement enters through the
    caller's ``D = D_m + (Pc_now - Pc(c)) - ahead T`` (classical Smith predictor: a model
    error biases the prediction and is corrected one round trip later). ``a`` is clamped to
    ``+-max_offset_m``.

    Args:
        stiffness_n_per_m: fp [N/m].
        horizon_s: how long the model states are kept [s] (>= round trip plus jitter).
    """

    def __init__(
        self, stiffness_n_per_m: float, horizon_s: float, max_offset_m: float = math.inf
    ) -> None:
        self.stiffness_n_per_m = check_in_range("stiffness_n_per_m", stiffness_n_per_m, 1e-9, 1e12)
        self.max_offset_m = float(max_offset_m)
        self.horizon_s = check_in_range("horizon_s", horizon_s, 0.0, 1e4)
        self._stamps: deque[float] = deque()
        self._s: deque[float] = deque()
        self._offset_m = 0.0
        self._last: SentCommand | None = None

    def advance(self, command: SentCommand, tangent: np.ndarray, fit: AdmittanceFit) -> None:
        """Apply the next sent command (in send order) to the model."""
        if self._last is None:
            self._last = command
            self._stamps.append(command.stamp_s)
            self._s.append(0.0)
            return
        if command.stamp_s <= self._last.stamp_s:
            return
        dt = command.stamp_s - self._last.stamp_s
        self._offset_m += float((command.p_cmd - self._last.p_cmd) @ tangent)
        self._offset_m = min(max(self._offset_m, -self.max_offset_m), self.max_offset_m)
        speed = fit.speed(self.stiffness_n_per_m * self._offset_m)
        # The step cannot overshoot the force to zero (Euler on the 1st-order relaxation).
        step_m = speed * dt
        if abs(step_m) > abs(self._offset_m):
            step_m = self._offset_m
        self._offset_m -= step_m
        self._last = command
        self._stamps.append(command.stamp_s)
        self._s.append(self._s[-1] + step_m)
        while len(self._stamps) > 2 and self._stamps[1] < command.stamp_s - self.horizon_s:
            self._stamps.popleft()
            self._s.popleft()

    def reset_offset(self, offset_m: float) -> None:
        """Set the modelled force offset ``a`` of the last command [m] (at switch-on)."""
        self._offset_m = min(max(offset_m, -self.max_offset_m), self.max_offset_m)

    def ahead_m(self, stamp_s: float) -> float:
        """Modelled advance from the command of ``stamp_s`` to the last one sent [m]."""
        if not self._stamps:
            return 0.0
        index = max(bisect_right(self._stamps, stamp_s + 1e-12) - 1, 0)
        return self._s[-1] - self._s[index]


class RotationRate:
    """The grasp's rotation per metre of travel: ``w = log(R R_0^T) / |P - P_0|``.

    ``(P_0, R_0)`` is the sample at which the last estimate was made; a new estimate is made
    once the point has moved ``min_distance_m`` from it (below that, noise and the
    arc's chord dominate). Before the first estimate ``w = 0``.

    Args:
        min_distance_m: travel between estimates [m].
    """

    def __init__(self, min_distance_m: float = 0.005) -> None:
        self.min_distance_m = check_in_range("min_distance_m", min_distance_m, 1e-9, 1e3)
        self._p0: np.ndarray | None = None
        self._r0 = np.eye(3)
        self.rate_per_m = np.zeros(3)

    def update(self, p_act: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """Add a measured pose; return ``w`` [rad/m] (3,), in the world frame."""
        if self._p0 is None:
            self._p0, self._r0 = p_act, rotation
            return self.rate_per_m
        distance = float(np.linalg.norm(p_act - self._p0))
        if distance >= self.min_distance_m:
            self.rate_per_m = pin.log3(rotation @ self._r0.T) / distance
            self._p0, self._r0 = p_act, rotation
        return self.rate_per_m

    def ahead(self, rotation: np.ndarray, ahead_m: float) -> np.ndarray:
        """``exp(w ahead) R``: the orientation after ``ahead_m`` more travel (3x3)."""
        return pin.exp3(self.rate_per_m * ahead_m) @ rotation if ahead_m else rotation
