"""Quasi-static plant of the constrained work object (truss panel, mast) (docs/method.md 5.1).

The point of action ``Pt = P(s)`` can only move along the path. With ``F`` the force
and ``tau`` the torque the arm applies in world, ``T*(s)`` the true unit tangent and
``w_s(s)`` the grasp's angular rate per metre [rad/m]:

    Q    = F . T*(s) + tau . w_s(s)               generalized force [N]
    v    = sign(Q) max(|Q| - f_c, 0) / b          speed along the path [m/s]
    s   <- clamp(s + v dt, 0, L)                  end stops at 0 and L
    F_n  = |F - (F . T*) T*|                      force the truss carries [N]

with friction ``f_c`` [N] and damping ``b`` [N s/m]. Latches (``path.latches_s``):
when a step would carry ``s`` forward across a latch, ``s`` stops at the latch and
the latch engages; while engaged the point holds as long as ``Q <= latch_release_force_n``;
once ``Q`` exceeds it the latch releases and the same step moves normally.
A jam (``jam_at_s_m``, fault injection) stops forward motion at that ``s`` for good.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from predforce.errors import ConfigError, check_finite, check_number, check_vector
from predforce.robots.paths.path import ConstraintPath, FloatArray


class PlantState(NamedTuple):
    """State of the plant after a step (immutable; a named tuple, cheap to make per cycle).

    Attributes:
        s_m: arc length of the point of action [m].
        point: ``Pt = path.point(s)`` [m], (3,).
        tangent: ``T*(s)``, (3,).
        rotation: ``path.rotation(s)``, (3, 3).
        speed_m_per_s: realised speed of the last step ``(s_new - s_old) / dt`` [m/s]
            (0 when held by a latch or an end stop).
        generalized_force_n: ``Q`` of the last step [N].
        normal_force_n: ``|F - (F.T*)T*|`` of the last step [N].
        latched: True while a latch holds the point.
        at_end: True when ``s`` is at the end stop ``L``.
    """

    s_m: float
    point: FloatArray
    tangent: FloatArray
    rotation: FloatArray
    speed_m_per_s: float
    generalized_force_n: float
    normal_force_n: float
    latched: bool
    at_end: bool


def _as_wrench_part(value: Any, field: str) -> FloatArray:
    """``value`` itself if it is a finite float64 3-vector (the per-cycle case), else a
    checked copy (:func:`~predforce.errors.check_vector`)."""
    fast = type(value) is np.ndarray and value.shape == (3,) and value.dtype == np.float64
    if fast and math.isfinite(value[0] + value[1] + value[2]):
        return value
    return check_vector(field, value)


class TrussPlant:
    """Point of action constrained to a path, driven by the arm's force and torque.

    Args:
        path: the constraint path.
        damping_n_s_per_m: viscous damping ``b`` along the path [N s/m], > 0.
        friction_n: Coulomb friction ``f_c`` [N], >= 0.
        latch_release_force_n: generalized force above which an engaged latch
            releases [N], >= 0.
        jam_at_s_m: arc length where the truss jams: no forward motion past it, ever
            (None: no jam).

    Raises:
        ConfigError: a non-path ``path`` or an invalid parameter.
    """

    def __init__(
        self,
        path: ConstraintPath,
        damping_n_s_per_m: float,
        friction_n: float,
        latch_release_force_n: float = 20.0,
        jam_at_s_m: float | None = None,
    ) -> None:
        if not isinstance(path, ConstraintPath):
            raise ConfigError("path", path, "expected a ConstraintPath")
        b = check_number("damping_n_s_per_m", damping_n_s_per_m, positive=True)
        fc = check_number("friction_n", friction_n)
        release = check_number("latch_release_force_n", latch_release_force_n)
        self._path = path
        self._damping = b
        self._friction = fc
        self._release = release
        self._length = path.length_m
        self._latches = tuple(sorted(path.latches_s))
        self._jam = None if jam_at_s_m is None else check_finite("jam_at_s_m", jam_at_s_m)
        self.reset(0.0)

    @property
    def path(self) -> ConstraintPath:
        """The constraint path."""
        return self._path

    @property
    def damping_n_s_per_m(self) -> float:
        """Damping ``b`` [N s/m]."""
        return self._damping

    @property
    def friction_n(self) -> float:
        """Coulomb friction ``f_c`` [N]."""
        return self._friction

    @property
    def latch_release_force_n(self) -> float:
        """Release threshold of the latches [N]."""
        return self._release

    @property
    def state(self) -> PlantState:
        """The current :class:`PlantState`."""
        return self._state

    def reset(self, s_m: float = 0.0) -> PlantState:
        """Place the point at ``s`` (clamped to [0, L]), at rest, no latch engaged."""
        s = check_finite("s_m", s_m)
        s = min(max(s, 0.0), self._length)
        self._s = s
        self._latched = False
        self._state = self._make_state(0.0, 0.0, 0.0)
        return self._state

    def generalized_force_n(self, force_in_world: ArrayLike, torque_in_world: ArrayLike) -> float:
        """``Q = F . T*(s) + tau . w_s(s)`` at the current ``s`` [N] (no state change)."""
        F = _as_wrench_part(force_in_world, "force_in_world")
        tau = _as_wrench_part(torque_in_world, "torque_in_world")
        return float(F @ self._path.tangent(self._s) + tau @ self._path.angular_rate_per_m(self._s))

    def step(
        self, force_in_world: ArrayLike, torque_in_world: ArrayLike, dt_s: float
    ) -> PlantState:
        """Advance by ``dt`` under the applied force and torque (law in the module doc).

        Args:
            force_in_world: applied force ``F`` [N], (3,).
            torque_in_world: applied torque ``tau`` [N m], (3,).
            dt_s: time step [s], > 0.

        Returns:
            The new state (also available as :attr:`state`).

        Raises:
            ConfigError: non-finite or wrongly shaped inputs, ``dt <= 0``.
        """
        F = _as_wrench_part(force_in_world, "force_in_world")
        tau = _as_wrench_part(torque_in_world, "torque_in_world")
        if type(dt_s) is float and 0.0 < dt_s < math.inf:
            dt = dt_s
        else:
            dt = check_number("dt_s", dt_s, positive=True)
        s_old = self._s
        T = self._state.tangent  # the tangent at s_old, computed when the state was made
        w = self._path.angular_rate_per_m(s_old)
        Ft = float(F @ T)
        q_gen = Ft + float(tau @ w)
        normal = F - Ft * T
        Fn = math.sqrt(float(normal @ normal))
        if self._latched and q_gen <= self._release:
            speed = 0.0
        else:
            self._latched = False
            excess = abs(q_gen) - self._friction
            speed = math.copysign(excess, q_gen) / self._damping if excess > 0.0 else 0.0
        s_new = min(max(s_old + speed * dt, 0.0), self._length)
        if s_new > s_old:
            for latch in self._latches:
                if s_old < latch <= s_new:
                    s_new = latch
                    self._latched = True
                    break
            if self._jam is not None and s_new > self._jam >= s_old:
                s_new = self._jam
        self._s = s_new
        self._state = self._make_state((s_new - s_old) / dt, q_gen, Fn)
        return self._state

    def _make_state(self, speed: float, q_gen: float, Fn: float) -> PlantState:
        s = self._s
        point, tangent, rotation = self._path.point_tangent_rotation(s)
        # Positional (the fields' order): keywords cost 0.5 us more, every cycle.
        return PlantState(
            s, point, tangent, rotation, speed, q_gen, Fn, self._latched, s >= self._length
        )

    def __repr__(self) -> str:
        return (
            f"TrussPlant(path={self._path!r}, damping_n_s_per_m={self._damping:.6g}, "
            f"friction_n={self._friction:.6g}, s_m={self._s:.6g})"
        )
