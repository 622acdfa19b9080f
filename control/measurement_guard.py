"""The gate between a measurement stream of Pt and whatever uses it (estimator, generator).

A measurement fed from outside (a sensor driver, a telemetry link) can be garbage. The
guard decides, per sample, to accept it or to reject it with a reason; a rejected sample
is never passed on, so the command source keeps working from the last accepted one (its
target does not move). When nothing has been accepted for ``stale_timeout_s`` the stream
is *stale* and the user of the guard holds its command (see :meth:`MeasurementGuard.stale`).

=============== ============================================================ ===========
reason          condition                                                    counted as
=============== ============================================================ ===========
shape           the point is not 3 numbers (or the time not a number)        fault
non_finite      NaN or inf in the point or the time                          fault
out_of_range    a point farther than ``MAX_RANGE_M`` from the origin         fault
time_backwards  the time is earlier than the last accepted sample's          fault
duplicate       the same time as the last accepted sample (a resent packet)  not new
jump            farther from the last accepted point than ``gate_m`` plus    fault
                ``max_point_speed_m_per_s`` times the time since then
frozen          the bit-identical point ``frozen_after`` times in a row while fault
                noise is expected (a stuck driver repeating its last value)
=============== ============================================================ ===========

The jump gate widens with the time since the last accepted sample, so a point that really
moved (after a gap in the stream) is accepted again once it is physically plausible; a
spike of centimetres between two cycles is not.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from predforce.errors import ConfigError, check_number

FAULT_REASONS = ("shape", "non_finite", "time_backwards", "jump", "frozen", "out_of_range")
"""Rejections that are faults of the stream (``duplicate`` is only a sample not new)."""
MAX_RANGE_M = 1e6
"""Farthest plausible point from the world origin [m] (the path coordinates' bound)."""
_F64 = np.dtype(np.float64)
GATE_NOISE_SIGMAS = 8.5
"""Jump gate allowance per noise sigma: the difference of two noisy samples has sigma
sqrt(2) per axis, so 8.5 sigmas are 6 of its sigmas (chi with 3 degrees of freedom)."""
FROZEN_AFTER_SAMPLES = 10
"""A noisy sensor repeating a bit-identical point this many times is taken as frozen."""


class MeasurementGuard:
    """Accepts or rejects each sample of a Pt stream (see the module doc).

    Args:
        max_point_speed_m_per_s: fastest plausible speed of the point of action [m/s].
        gate_m: jump tolerance at zero elapsed time [m] (a few noise sigmas at least).
        stale_timeout_s: longest time without an accepted sample before :meth:`stale` [s].
        frozen_after: identical consecutive points rejected as frozen from this count on
            (0: off; use it only when the sensor is known to be noisy).

    Raises:
        ConfigError: a parameter out of range.
    """

    def __init__(
        self,
        max_point_speed_m_per_s: float = 0.5,
        gate_m: float = 0.005,
        stale_timeout_s: float = 0.05,
        frozen_after: int = 0,
    ) -> None:
        self.max_point_speed_m_per_s = check_number(
            "max_point_speed_m_per_s", max_point_speed_m_per_s, positive=True
        )
        self.gate_m = check_number("gate_m", gate_m, positive=True)
        self.stale_timeout_s = check_number("stale_timeout_s", stale_timeout_s, positive=True)
        if isinstance(frozen_after, bool) or not isinstance(frozen_after, int) or frozen_after < 0:
            raise ConfigError("frozen_after", frozen_after, "must be an integer >= 0")
        self.frozen_after = frozen_after
        self.rejected: Counter[str] = Counter()
        """Rejections by reason."""
        self.accepted = 0
        self._last_t_s = -math.inf
        self._last_xyz: tuple[float, float, float] | None = None
        """The last accepted point (plain floats: the jump gate costs no numpy call)."""
        self._candidate_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._raw_previous: np.ndarray | None = None
        self._identical = 0

    @classmethod
    def for_sensor(
        cls,
        noise_m: float,
        gate_m: float = 0.005,
        max_point_speed_m_per_s: float = 0.5,
        stale_timeout_s: float = 0.05,
    ) -> MeasurementGuard:
        """The guard of a sensor whose noise (sigma per axis) is ``noise_m``: the jump gate
        widens by ``GATE_NOISE_SIGMAS`` sigmas, and a noisy stream that repeats a point
        bit for bit ``FROZEN_AFTER_SAMPLES`` times is frozen (a noise-free one may repeat)."""
        noise = check_number("noise_m", noise_m)
        return cls(
            max_point_speed_m_per_s=max_point_speed_m_per_s,
            gate_m=check_number("gate_m", gate_m, positive=True) + GATE_NOISE_SIGMAS * noise,
            stale_timeout_s=stale_timeout_s,
            frozen_after=FROZEN_AFTER_SAMPLES if noise > 0 else 0,
        )

    def anchor(self, t_s: float, point: np.ndarray) -> None:
        """Start from a known sample (e.g. the grasp point), so a first outlier is caught."""
        self._last_t_s = float(t_s)
        x, y, z = np.asarray(point, dtype=np.float64).tolist()
        self._last_xyz = (x, y, z)

    @property
    def faults(self) -> int:
        """Number of samples rejected as faults (every reason but ``duplicate``)."""
        return sum(self.rejected[r] for r in FAULT_REASONS)

    def check(self, t_s: float, point: object) -> str | None:
        """Accept the sample (returns None) or reject it (returns the reason).

        Args:
            t_s: the sample's measurement time [s].
            point: the measured Pt (3,) [m].
        """
        reason = self._reason(t_s, point)
        if reason is None:
            self.accepted += 1
            self._last_t_s = float(t_s)
            self._last_xyz = self._candidate_xyz
        else:
            self.rejected[reason] += 1
        return reason

    def stale(self, t_s: float) -> bool:
        """True when no sample (nor the :meth:`anchor`) is newer than ``t_s`` minus
        ``stale_timeout_s``: nothing fresh has been accepted."""
        return t_s - self._last_t_s > self.stale_timeout_s

    def _reason(self, t_s: float, point: object) -> str | None:
        if type(t_s) is not float and (
            isinstance(t_s, bool) or not isinstance(t_s, (int, float, np.floating))
        ):
            return "shape"
        if not math.isfinite(t_s):
            return "non_finite"
        if type(point) is np.ndarray and point.dtype is _F64 and point.shape == (3,):
            p = point
        else:
            try:
                p = np.asarray(point, dtype=np.float64)
            except (TypeError, ValueError):
                return "shape"
            if p.shape != (3,):
                return "shape"
        x, y, z = p.tolist()
        r2 = x * x + y * y + z * z  # plain floats: an overflow is inf, not a warning
        if not math.isfinite(r2):
            finite = math.isfinite(x) and math.isfinite(y) and math.isfinite(z)
            return "out_of_range" if finite else "non_finite"
        if r2 > MAX_RANGE_M * MAX_RANGE_M:
            return "out_of_range"
        if t_s < self._last_t_s:
            return "time_backwards"
        if t_s == self._last_t_s:
            return "duplicate"
        if self.frozen_after:
            if self._raw_previous is not None and np.array_equal(p, self._raw_previous):
                self._identical += 1
            else:
                self._identical = 0
                self._raw_previous = p.copy()
            if self._identical >= self.frozen_after:
                return "frozen"
        last = self._last_xyz
        if last is not None:
            gate = self.gate_m + self.max_point_speed_m_per_s * (t_s - self._last_t_s)
            dx, dy, dz = x - last[0], y - last[1], z - last[2]
            if dx * dx + dy * dy + dz * dz > gate * gate:
                return "jump"
        self._candidate_xyz = (x, y, z)
        return None
