"""The safety supervisor of hybrid operation: checks every cycle, whatever the source.

Triggers, their cause names and the safe reaction (``Action``):

=================== ====================================================== ==========
cause               condition                                              reaction
=================== ====================================================== ==========
force_limit         ``|F| > force_limit_n``                                RELAX
torque_limit        ``|tau| > torque_limit_n_m``                           RELAX
joint_margin        a joint within ``joint_margin_rad`` of its limit (one  STOP
                    at or past its limits at the start is exempt until it
                    is clear of the margin: the QP brings it back)
qp_failure          the joint-velocity QP failed this cycle                HOLD
estimate_invalid    automation in use and the tangent invalid for longer   HOLD
                    than ``estimate_timeout_s``
stale_measurement   no new Pt received for longer than ``stale_timeout_s`` HOLD
emergency_stop      the stop button                                        STOP
relax_blocked       a relax that had to release the grasp orientation      STOP
                    (below) is over: taking the orientation back would
                    load the object again
=================== ====================================================== ==========

- **RELAX**: the target becomes the measured Pt (zero force) and the measured grasp
  orientation (zero torque), reached under the command rate limit; the switch is handed
  to MANUAL. It ends when ``|F|`` and ``|tau|`` are below ``release_ratio`` times their
  limits.
  Where a joint is at or past its limit (one recovering from a start outside, the only
  way a joint is inside its margin without a joint_margin STOP), the pose at Pt with the
  grasp orientation may need that joint farther out: the other joints alone then cannot
  reach it (measured on a Panda started with joint 4 past its lower limit: their Jacobian's
  smallest singular value 0.0105 against 0.10 for all seven; the QP's recovery of the joint
  had dragged the tool 10 mm off, 20 N) and the QP's compromise keeps the force up (22-25
  N, 9 mm from Pt, for 0.02 rad of orientation), while Pt alone is reachable with the
  orientation 0.07 rad off. A supervisor built with ``releases_orientation`` (next to the
  arm, or on the ground sending it up with the command) then *releases the grasp
  orientation* for the rest of the run (:attr:`SafetySupervisor.orientation_release`):
  the QP aims at the position alone while the torque is below its limit, and the relax,
  once over, ends in a STOP (``relax_blocked``) that holds the joints where it began
  (the on-board loop applies both).
- **HOLD**: the command stays where it is (no new motion) while the condition lasts.
- **STOP**: a held command that stays held until the end of the run (a protective or
  emergency stop; a real system is reset by a person).

Each trigger (its first cycle, not every cycle it lasts) is an :class:`Event` with its
cause and a detail text. The force, torque, joints and QP checks belong next to the arm
(on board); the staleness check uses the arrival of new telemetry at the station.

Default limits (``PROFILES``):

- **lab-arm** (a Franka Panda-class arm on a bench): force 20 N, torque 25 N m. These are
  libfranka's example ``setDefaultBehavior`` Cartesian collision thresholds
  (``{20, 20, 20, 25, 25, 25}`` N / N m for x, y, z, rx, ry, rz; joint torque thresholds
  ``{20, 20, 18, 18, 16, 14, 12}`` N m), and well below ISO/TS 15066 Annex A's
  quasi-static contact limits for a person (lowest: face 65 N; hand/fingers 140 N; chest
  140 N; transient contact may be twice these). Stale telemetry after 0.05 s (50 cycles
  at 1 kHz on a local bus), an invalid estimate tolerated 0.5 s, joint margin 0.02 rad.
- **space-truss** (a deployable truss moved over a link of seconds): our choice, not a
  standard: force 25 N and torque 5 N m (2.5 times the 10 N working force, so a jam is
  caught before a strut or hinge of a light deployable truss is loaded far beyond its
  working force); stale telemetry after 2 s (a ground link with seconds of delay and
  jitter drops packets routinely); an invalid estimate tolerated 2 s; joint margin
  0.05 rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from predforce.errors import ConfigError, check_non_negative_fields


class Action(IntEnum):
    """The supervisor's reaction (its value is the ``sup_action`` log column)."""

    NONE = 0
    RELAX = 1
    HOLD = 2
    STOP = 3


class OrientationRelease(IntEnum):
    """What a supervisor that released the grasp orientation asks of the arm's QP (a relax
    with a joint at its limit, see the module doc): nothing (NONE), the position alone with
    the posture pulling home as usual (RELAX), or the position alone with the joints held
    where the stop began (STOP). Sent up with a ground command (``SentCommand``)."""

    NONE = 0
    RELAX = 1
    STOP = 2


CAUSES = (
    "force_limit",
    "torque_limit",
    "joint_margin",
    "qp_failure",
    "estimate_invalid",
    "stale_measurement",
    "emergency_stop",
    "relax_blocked",
)
"""Trigger names; ``CAUSES.index(cause) + 1`` is the ``sup_event`` log column (0: none)."""

_REACTION = {
    "force_limit": Action.RELAX,
    "torque_limit": Action.RELAX,
    "joint_margin": Action.STOP,
    "qp_failure": Action.HOLD,
    "estimate_invalid": Action.HOLD,
    "stale_measurement": Action.HOLD,
    "emergency_stop": Action.STOP,
    "relax_blocked": Action.STOP,
}


@dataclass(frozen=True)
class SupervisorLimits:
    """Limits of the supervisor (see the module doc for the profiles' sources).

    Attributes:
        force_limit_n: largest force magnitude [N].
        torque_limit_n_m: largest torque magnitude [N m].
        release_ratio: RELAX ends below this fraction of the limits.
        joint_margin_rad: smallest distance of a joint from its limit [rad].
        stale_timeout_s: longest time without a new Pt [s].
        estimate_timeout_s: longest time with an invalid tangent while automated [s].
    """

    force_limit_n: float
    torque_limit_n_m: float
    release_ratio: float = 0.5
    joint_margin_rad: float = 0.02
    stale_timeout_s: float = 0.05
    estimate_timeout_s: float = 0.5

    def __post_init__(self) -> None:
        check_non_negative_fields(self, "supervisor", strictly_positive=True)
        if self.release_ratio >= 1.0:
            raise ConfigError("supervisor.release_ratio", self.release_ratio, "must be < 1")


PROFILES: dict[str, SupervisorLimits] = {
    "lab-arm": SupervisorLimits(20.0, 25.0),
    "space-truss": SupervisorLimits(
        25.0, 5.0, joint_margin_rad=0.05, stale_timeout_s=2.0, estimate_timeout_s=2.0
    ),
}


def supervisor_limits(profile: str, **overrides: float | None) -> SupervisorLimits:
    """The limits of a profile, with the given (not None) fields replaced.

    Raises:
        ConfigError: an unknown profile or an invalid value.
    """
    if profile not in PROFILES:
        raise ConfigError("supervisor_profile", profile, f"valid: {', '.join(PROFILES)}")
    return replace(PROFILES[profile], **{k: v for k, v in overrides.items() if v is not None})


class Event(NamedTuple):
    """One trigger of the supervisor."""

    t_s: float
    cause: str
    action: Action
    detail: str

    def __str__(self) -> str:
        return f"t={self.t_s:.3f} s: supervisor {self.cause} ({self.detail}) -> {self.action.name}"


def event_records(events: list[Event]) -> list[dict[str, object]]:
    """Events as plain records for metrics.json."""
    return [
        {"t_s": ev.t_s, "cause": ev.cause, "action": ev.action.name.lower(), "detail": ev.detail}
        for ev in events
    ]


class SupervisorInput(NamedTuple):
    """What the supervisor checks in one cycle.

    Attributes:
        t_s: time [s].
        force_n: the applied force (3,) [N].
        torque_n_m: the applied torque (3,) [N m].
        q: joint positions.
        qp_ok: the last QP succeeded.
        t_meas_s: measurement time of the newest telemetry Pt [s].
        automated: an automatic source (AUTO, SHARED) is in use.
        tangent_valid: the estimator's tangent is valid.
        emergency_stop: the stop button is pressed.
    """

    t_s: float
    force_n: np.ndarray
    torque_n_m: np.ndarray
    q: np.ndarray
    qp_ok: bool
    t_meas_s: float
    automated: bool
    tangent_valid: bool
    emergency_stop: bool


class SafetySupervisor:
    """Runs the checks of the module doc; reports the action to take this cycle.

    Args:
        limits: the limits.
        q_min, q_max: joint limits of the arm.
        releases_orientation: the caller can free the orientation of the arm's QP (next
            to the arm, or through the command it sends up): a relax with a joint at its
            limit then releases the grasp orientation and ends in a STOP (module doc).
    """

    def __init__(
        self,
        limits: SupervisorLimits,
        q_min: np.ndarray,
        q_max: np.ndarray,
        releases_orientation: bool = False,
    ) -> None:
        self.limits = limits
        self.releases_orientation = releases_orientation
        self.orientation_released = False
        """The grasp orientation is released for the rest of the run: the QP aims at the
        position alone while the torque is below its limit (a relax with a joint at its
        limit; ``releases_orientation`` only)."""
        self._torque_n_m = 0.0  # |tau| at the last check
        self.q_min = np.asarray(q_min, dtype=float)
        self.q_max = np.asarray(q_max, dtype=float)
        self.events: list[Event] = []
        self.action = Action.NONE
        self._active: set[str] = set()
        self._relaxing = False
        self._stopped: str | None = None
        self._last_t_meas = -math.inf
        self._last_new_s = 0.0
        self._invalid_since_s: float | None = None
        self._recovering: np.ndarray | None = None
        self._any_recovering = False  # self._recovering.any(), kept so the cycle skips it
        margin_rad = limits.joint_margin_rad
        self._inner_min = (self.q_min + margin_rad).tolist()
        self._inner_max = (self.q_max - margin_rad).tolist()

    @property
    def orientation_release(self) -> OrientationRelease:
        """The release the arm's QP should apply this cycle (after :meth:`check`): none
        while the torque is at or above its limit, or not finite (the relax then aims at
        the orientation again)."""
        if not (self.orientation_released and self._torque_n_m < self.limits.torque_limit_n_m):
            return OrientationRelease.NONE
        if self.action == Action.STOP:
            return OrientationRelease.STOP
        return OrientationRelease.RELAX

    def measurement_fresh(self, t_s: float, t_meas_s: float) -> bool:
        """Whether a Pt stamped ``t_meas_s`` seen at ``t_s`` keeps the stream fresh: it is
        new, or the last new one is no older than ``stale_timeout_s`` (no state change)."""
        return t_meas_s > self._last_t_meas or t_s - self._last_new_s <= self.limits.stale_timeout_s

    def _clear(self, q: np.ndarray) -> bool:
        """Every joint at least the margin inside its limits (plain floats: no numpy call)."""
        for lo, v, hi in zip(self._inner_min, q.tolist(), self._inner_max, strict=True):
            if not lo <= v <= hi:  # (a loop: ~2 us less than all() over a generator)
                return False
        return True

    def _check_margin(self, q: np.ndarray, found: dict[str, str]) -> None:
        """The joint-margin condition, with the exemption of joints that started outside."""
        margin = np.minimum(q - self.q_min, self.q_max - q)
        # A joint outside its limits at the start is being brought back by the QP: it is
        # exempt until it is clear of the margin.
        if self._recovering is None:
            self._recovering = margin <= 0.0
            self._any_recovering = bool(self._recovering.any())
        if margin.min() < self.limits.joint_margin_rad:  # the rare case: find the joint
            self._recovering &= margin < self.limits.joint_margin_rad
            self._any_recovering = bool(self._recovering.any())
            close = np.flatnonzero((margin < self.limits.joint_margin_rad) & ~self._recovering)
            if close.size:
                joint = int(close[np.argmin(margin[close])])
                found["joint_margin"] = f"joint {joint} {margin[joint]:.3f} rad from its limit"
        elif self._any_recovering:
            self._recovering[:] = False
            self._any_recovering = False

    def _conditions(self, inp: SupervisorInput) -> dict[str, str]:
        lim = self.limits
        found: dict[str, str] = {}
        fx, fy, fz = inp.force_n.tolist()  # plain floats: cheaper than numpy on 3 numbers
        tx, ty, tz = inp.torque_n_m.tolist()
        force = math.sqrt(fx * fx + fy * fy + fz * fz)
        torque = self._torque_n_m = math.sqrt(tx * tx + ty * ty + tz * tz)
        if force > lim.force_limit_n:
            found["force_limit"] = f"|F| = {force:.1f} N > {lim.force_limit_n:g} N"
        elif not force <= lim.force_limit_n:  # NaN: a sensor that cannot be trusted
            found["force_limit"] = "the force reading is not finite"
        if torque > lim.torque_limit_n_m:
            found["torque_limit"] = f"|tau| = {torque:.2f} N m > {lim.torque_limit_n_m:g} N m"
        elif not torque <= lim.torque_limit_n_m:
            found["torque_limit"] = "the torque reading is not finite"
        if self._recovering is not None and not self._any_recovering and self._clear(inp.q):
            pass  # the common case: every joint clear of its margin, nobody recovering
        else:
            self._check_margin(inp.q, found)
        if not inp.qp_ok:
            found["qp_failure"] = "joint-velocity QP failed"
        if inp.automated and not inp.tangent_valid:
            if self._invalid_since_s is None:
                self._invalid_since_s = inp.t_s
            if inp.t_s - self._invalid_since_s > lim.estimate_timeout_s:
                found["estimate_invalid"] = (
                    f"tangent invalid for {inp.t_s - self._invalid_since_s:.2f} s"
                )
        else:
            self._invalid_since_s = None
        if inp.t_meas_s > self._last_t_meas:
            self._last_t_meas, self._last_new_s = inp.t_meas_s, inp.t_s
        elif inp.t_s - self._last_new_s > lim.stale_timeout_s:
            found["stale_measurement"] = f"no new Pt for {inp.t_s - self._last_new_s:.3f} s"
        if inp.emergency_stop:
            found["emergency_stop"] = "stop button"
        return found

    def check(self, inp: SupervisorInput) -> tuple[Action, list[Event]]:
        """The action for this cycle and the events that began this cycle."""
        found = self._conditions(inp)
        if not found and not self._active and not self._relaxing and self._stopped is None:
            self.action = Action.NONE  # the common case: nothing found, nothing going on
            return self.action, []
        new = [
            Event(inp.t_s, cause, _REACTION[cause], detail)
            for cause, detail in found.items()
            if cause not in self._active
        ]
        self._active = set(found)
        self.events.extend(new)
        for event in new:
            if event.action == Action.STOP and self._stopped is None:
                self._stopped = event.cause
            if event.action == Action.RELAX:
                self._relaxing = True
        if self._relaxing:
            lim = self.limits
            if self.releases_orientation and self._any_recovering:
                self.orientation_released = True  # a joint at its limit: see the module doc
            force = float(np.linalg.norm(inp.force_n))
            torque = float(np.linalg.norm(inp.torque_n_m))
            self._relaxing = not (  # a NaN reading keeps it relaxing
                force <= lim.release_ratio * lim.force_limit_n
                and torque <= lim.release_ratio * lim.torque_limit_n_m
            )
            if not self._relaxing and self.orientation_released and self._stopped is None:
                blocked = Event(
                    inp.t_s,
                    "relax_blocked",
                    _REACTION["relax_blocked"],  # the reaction table, as for every cause
                    "relaxed with a joint at its limit, the grasp orientation released",
                )
                new.append(blocked)
                self.events.append(blocked)
                if blocked.action == Action.STOP:
                    self._stopped = blocked.cause
        if self._stopped is not None:
            self.action = Action.STOP
        elif self._relaxing:
            self.action = Action.RELAX
        elif any(_REACTION[c] == Action.HOLD for c in found):
            self.action = Action.HOLD
        else:
            self.action = Action.NONE
        return self.action, new


def reaction_target(
    action: Action,
    held: tuple[np.ndarray, np.ndarray],
    measured: tuple[np.ndarray, np.ndarray],
    wanted: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Where the command goes under ``action``, as a (position, orientation) target.

    RELAX aims at the measured Pt and grasp orientation (zero force and torque); HOLD and
    STOP keep the command where it is; NONE lets the command source's target through. The
    caller rate-limits the way there, so a reaction never jumps the command. This is the
    one place the reaction is written: the on-board loop and the hybrid switch both use it.
    """
    if action == Action.NONE:
        return wanted
    if action == Action.RELAX:
        return measured
    return held
