"""The whole-arm controller's per-cycle arithmetic, compiled with numba.

The cycle's QP build is a few hundred floating-point operations on 6 x 7 matrices; written
with numpy it is about a hundred calls of 0.5-2 us each, most of the cycle. Here each
kernel is one call (about 1 us of dispatch) that does the same arithmetic in loops. The
formulas are those of :mod:`predforce.control.qp.controller`'s docstring; numpy's rules
for ``inf`` and ``NaN`` hold (``error_model="numpy"``: ``x / 0`` is ``inf``, not an
exception), and minima and maxima propagate ``NaN`` as ``np.minimum`` and ``np.maximum``
do, so that a non-finite input reaches the problem's finiteness checks instead of being
hidden.

Compiled on first use and cached beside this file (or in numba's user-wide cache where
that is not writable): a fresh install pays a few seconds once.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)

CAPABILITY_MARGIN = 0.5
"""Share of the tool acceleration the joint limits allow that closing a lag may use; the
rest is left to the target's own motion and the posture."""
SPEED_UP_MARGIN = 0.9
"""Share of the joint acceleration limits that a change of the tool's twist may use."""
SINGULAR_SIGMA = 0.05
"""A task Jacobian whose pseudo-inverse has an entry above ``1 / SINGULAR_SIGMA`` (20 rad
per m or per rad) counts as near a singularity."""
SINGULAR_POSTURE_SHARE = 1e-2
"""``w_s / w_q`` away from singularities: the posture's share on every joint (its weight
``w_q`` acts in the null space)."""
PSEUDO_INVERSE_DAMPING = 1e-6
"""``mu`` of the damped pseudo-inverse that defines the posture's null space [m^2]."""
CAPABILITY_DAMPING = 2.5e-3
"""``mu`` of the pseudo-inverse that says what the joints' limits allow the tool [m^2]:
the square of the singular value (0.05 m) below which a direction of tool motion is left
to the QP rather than asked of the joints at any cost."""
ROUND_AN_OBSTACLE_LAG_M = 1e-3
"""A tool lag below this, while a collision row held the arm, is left to the redundancy
(the twist is not scaled); above it the target is past the obstacle [m]."""
SMALL_LAG = 1e-9
"""A lag below this [m or rad] is closed in one cycle without asking what braking allows."""

# Indices of ArmController's constant parameter vector (``params``).
DT, DAMPING, POSTURE_WEIGHT, POSTURE_GAIN, MAX_SPEED, MAX_RATE = 0, 1, 2, 3, 4, 5
LIMIT_GAIN, RECOVERY_WEIGHT, SECURITY, PARAM_COUNT = 6, 7, 8, 9
# Rows of the per-joint limit table (``limits``, (LIMIT_ROWS, nv)).
Q_MIN, Q_MAX, A_MAX, J_MAX, V_MAX, RECOVERY_SPEED, LIMIT_ROWS = 0, 1, 2, 3, 4, 5, 6
# Flags (``flags``): which parts of the cycle apply.
ACCELERATION_LIMITED, JERK_LIMITED, ROWS_HELD, WITH_ROTATION, FLAG_COUNT = 0, 1, 2, 3, 4


@_jit
def np_min(a: float, b: float) -> float:
    """``np.minimum(a, b)`` of two floats: NaN if either is, the first on a tie."""
    return a if (a <= b or a != a) else b


@_jit
def np_max(a: float, b: float) -> float:
    """``np.maximum(a, b)`` of two floats: NaN if either is, the first on a tie."""
    return a if (a >= b or a != a) else b


@_jit
def braking_speed(distance_m: float, a_max: float, dt_s: float) -> float:
    """:func:`~predforce.control.qp.limits.braking_speed` of one distance >= 0, the same
    operations (``inf`` for an infinite distance)."""
    if distance_m == math.inf:
        return math.inf
    step = a_max * dt_s
    # np.floor, not math.floor: numba's math.floor is an integer, undefined for NaN and inf
    steps_before_stop = np.floor(0.5 * (math.sqrt(1.0 + 8.0 * distance_m / (step * dt_s)) - 1.0))
    return distance_m / (dt_s * (steps_before_stop + 1.0)) + 0.5 * step * steps_before_stop


@_jit
def smallest_ratio(limits: np.ndarray, rates: np.ndarray) -> float:
    """``min(limits / |rates|)`` (``x / 0 = inf`` for ``x > 0``; +inf for no joint)."""
    smallest = math.inf
    for i in range(limits.shape[0]):
        smallest = np_min(smallest, limits[i] / abs(rates[i]))
    return smallest


@_jit
def damped_pseudo_inverse(task: np.ndarray, rows: int, damping: float, out: np.ndarray) -> None:
    """``out[:, :rows] = T^T (T T^T + mu I)^-1`` for the first ``rows`` rows ``T`` of
    ``task`` (6, nv): the joint motion that makes a tool motion at least joint speed."""
    _solve_damped(task, _gram(task, rows), damping, out)


@_jit
def _gram(task: np.ndarray, rows: int) -> np.ndarray:
    """The lower triangle of ``T T^T`` (rows, rows) of the first ``rows`` rows of ``task``."""
    n = task.shape[1]
    gram = np.zeros((rows, rows))
    for i in range(rows):
        for j in range(i + 1):
            total = 0.0
            for k in range(n):
                total += task[i, k] * task[j, k]
            gram[i, j] = total
    return gram


@_jit
def _solve_damped(task: np.ndarray, gram: np.ndarray, damping: float, out: np.ndarray) -> None:
    """:func:`damped_pseudo_inverse` from the Gram matrix (left as it is): Cholesky of
    ``gram + mu I`` (symmetric positive definite for ``mu > 0``), then one solve per joint."""
    rows = gram.shape[0]
    n = task.shape[1]
    factor = gram.copy()
    for i in range(rows):
        factor[i, i] += damping
    # in place: the lower triangle becomes L, L L^T = gram + mu I
    for j in range(rows):
        pivot = factor[j, j]
        for k in range(j):
            pivot -= factor[j, k] * factor[j, k]
        pivot = math.sqrt(pivot)
        factor[j, j] = pivot
        for i in range(j + 1, rows):
            total = factor[i, j]
            for k in range(j):
                total -= factor[i, k] * factor[j, k]
            factor[i, j] = total / pivot
    # each column k of T: solve L L^T x = T[:, k]; out[k, :] = x
    x = np.empty(rows)
    for k in range(n):
        for i in range(rows):
            total = task[i, k]
            for m in range(i):
                total -= factor[i, m] * x[m]
            x[i] = total / factor[i, i]
        for i in range(rows - 1, -1, -1):
            total = x[i]
            for m in range(i + 1, rows):
                total -= factor[m, i] * x[m]
            x[i] = total / factor[i, i]
        for i in range(rows):
            out[k, i] = x[i]


@_jit
def log3_of_product(A: np.ndarray, B: np.ndarray, scale: float, out: np.ndarray, at: int) -> None:
    """``out[at:at + 3] = scale * log3(A B^T)``: the rotation vector [rad] that turns
    ``B`` into ``A`` (world axes), as ``pin.log3``: the antisymmetric part's axis with the
    angle from ``atan2`` (accurate near zero), the symmetric part near pi."""
    m = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            m[i, j] = A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2]
    x = m[2, 1] - m[1, 2]
    y = m[0, 2] - m[2, 0]
    z = m[1, 0] - m[0, 1]
    cosine = 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0)
    sine = 0.5 * math.sqrt(x * x + y * y + z * z)
    theta = math.atan2(sine, cosine)
    if theta > math.pi - 1e-2:  # the antisymmetric part vanishes: the axis from the
        # symmetric one, (M + M^T) / 2 = cos I + (1 - cos) a a^T, through its largest column
        spread = 1.0 - cosine
        k = 0
        for i in range(1, 3):
            if m[i, i] > m[k, k]:
                k = i
        axis = np.empty(3)
        for i in range(3):
            axis[i] = (0.5 * (m[i, k] + m[k, i]) - (cosine if i == k else 0.0)) / spread
        norm = math.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
        if x * axis[0] + y * axis[1] + z * axis[2] < 0.0:  # sin theta >= 0 along the axis
            norm = -norm
        for i in range(3):
            out[at + i] = scale * theta * axis[i] / norm
        return
    # theta / (2 sin theta), its series below 1e-4 rad (where sin loses nothing but 0/0)
    half = 0.5 * (1.0 + theta * theta / 6.0) if theta < 1e-4 else 0.5 * theta / math.sin(theta)
    out[at] = scale * half * x
    out[at + 1] = scale * half * y
    out[at + 2] = scale * half * z


@_jit
def _joint_rates(pseudo_inverse: np.ndarray, column: int, direction: np.ndarray) -> np.ndarray:
    """``J^+[:, column:column + 3] . direction`` (nv,)."""
    n = pseudo_inverse.shape[0]
    rates = np.empty(n)
    for i in range(n):
        rates[i] = (
            pseudo_inverse[i, column] * direction[0]
            + pseudo_inverse[i, column + 1] * direction[1]
            + pseudo_inverse[i, column + 2] * direction[2]
        )
    return rates


@_jit
def _closing_speed(
    lag: np.ndarray,
    capability: np.ndarray,
    column: int,
    a_max: np.ndarray,
    j_max: np.ndarray,
    jerk_limited: bool,
    dt_s: float,
    out: np.ndarray,
    at: int,
) -> None:
    """``out[at:at + 3]`` += the velocity that closes ``lag`` (linear or angular): ``lag /
    dt`` or, if lower, the speed from which the tool still brakes on it, ``sqrt(2 a |lag|)``
    and ``(|lag| sqrt(j))^(2/3)``, ``a`` and ``j`` the tool acceleration and jerk the joint
    limits allow along the lag (their share ``CAPABILITY_MARGIN``)."""
    size = math.sqrt(lag[0] * lag[0] + lag[1] * lag[1] + lag[2] * lag[2])
    if size < SMALL_LAG:
        for i in range(3):
            out[at + i] += lag[i] / dt_s
        return
    rates = _joint_rates(capability, column, lag / size)
    acceleration = CAPABILITY_MARGIN * smallest_ratio(a_max, rates)
    speed = min(size / dt_s, math.sqrt(2.0 * acceleration * size))
    if jerk_limited:  # braking from v at jerk j covers v^1.5 / sqrt(j)
        jerk = CAPABILITY_MARGIN * smallest_ratio(j_max, rates)
        speed = min(speed, (size * math.sqrt(jerk)) ** (2.0 / 3.0))
    for i in range(3):
        out[at + i] += lag[i] * (speed / size)


@_jit
def build_cycle(
    jacobian: np.ndarray,
    tool_position: np.ndarray,
    p_target: np.ndarray,
    p_target_last: np.ndarray,
    tool_rotation: np.ndarray,
    rotation_target: np.ndarray,
    rotation_target_last: np.ndarray,
    posture_error: np.ndarray,
    q_dof: np.ndarray,
    v_last: np.ndarray,
    v_before_last: np.ndarray,
    limits: np.ndarray,
    task_weights: np.ndarray,
    params: np.ndarray,
    flags: np.ndarray,
    H: np.ndarray,
    c: np.ndarray,
    bounds: np.ndarray,
    twist: np.ndarray,
    null_space_inverse: np.ndarray,
    capability: np.ndarray,
) -> tuple[float, float, bool]:
    """One cycle's QP (``H``, ``c``, ``bounds`` (2, nv) and the desired ``twist`` (6,),
    all written in place) from the tool Jacobian (6, nv) and the targets.

    The targets of last cycle (``p_target_last``, ``rotation_target_last``) are this
    cycle's for an arm without acceleration limits, which closes the whole lag at once;
    the rotations are read only with ``flags[WITH_ROTATION]``. ``null_space_inverse`` and
    ``capability`` (nv, 6) receive the two damped pseudo-inverses of the task's rows.

    Returns:
        (nearness to a singularity in [0, 1], the collision rows' braking reach [m] (0 for
        a tool at rest or an arm without acceleration limits), whether ``c`` is finite).
    """
    n = jacobian.shape[1]
    rows = 6 if flags[WITH_ROTATION] else 3
    dt = params[DT]
    limited = flags[ACCELERATION_LIMITED]
    jerk_limited = flags[JERK_LIMITED]
    a_max, j_max = limits[A_MAX], limits[J_MAX]
    gram = _gram(jacobian, rows)  # one Gram matrix, two dampings
    _solve_damped(jacobian, gram, PSEUDO_INVERSE_DAMPING, null_space_inverse)
    if limited:
        _solve_damped(jacobian, gram, CAPABILITY_DAMPING, capability)
    largest = 0.0
    for i in range(n):
        for j in range(rows):
            largest = np_max(largest, abs(null_space_inverse[i, j]))
    singularity = min(max(largest * SINGULAR_SIGMA - 1.0, 0.0), 1.0)
    shaped = limited and singularity == 0.0

    # the desired twist: feed-forward of the target's motion + closing of the lag
    linear_lag = np.empty(3)
    for i in range(3):
        linear_lag[i] = p_target_last[i] - tool_position[i]
        twist[i] = (p_target[i] - p_target_last[i]) / dt
    if shaped:
        _closing_speed(linear_lag, capability, 0, a_max, j_max, jerk_limited, dt, twist, 0)
    else:
        for i in range(3):
            twist[i] += linear_lag[i] / dt
    for i in range(3, 6):
        twist[i] = 0.0
    if rows == 6:
        log3_of_product(rotation_target, rotation_target_last, 1.0 / dt, twist, 3)
        angular_lag = np.empty(3)
        log3_of_product(rotation_target_last, tool_rotation, 1.0, angular_lag, 0)
        if shaped:
            _closing_speed(angular_lag, capability, 3, a_max, j_max, jerk_limited, dt, twist, 3)
        else:
            for i in range(3):
                twist[3 + i] += angular_lag[i] / dt
    lag_squared = linear_lag[0] ** 2 + linear_lag[1] ** 2 + linear_lag[2] ** 2
    if shaped and not (flags[ROWS_HELD] and lag_squared < ROUND_AN_OBSTACLE_LAG_M**2):
        # scale the change from the present twist, as a whole, to what the joints'
        # acceleration limits allow in one cycle: the tool keeps its direction when it lags
        present = np.empty(rows)
        change = np.empty(rows)
        for r in range(rows):
            total = 0.0
            for k in range(n):
                total += jacobian[r, k] * v_last[k]
            present[r] = total
            change[r] = twist[r] - total
        scale = math.inf
        for k in range(n):
            joint_change = 0.0
            for r in range(rows):
                joint_change += capability[k, r] * change[r]
            scale = np_min(scale, a_max[k] * (dt * SPEED_UP_MARGIN) / abs(joint_change))
        if scale < 1.0:
            for r in range(rows):
                twist[r] = present[r] + change[r] * scale
    speed = math.sqrt(twist[0] ** 2 + twist[1] ** 2 + twist[2] ** 2)
    if speed > params[MAX_SPEED]:
        for i in range(3):
            twist[i] *= params[MAX_SPEED] / speed
    if rows == 6:
        rate = math.sqrt(twist[3] ** 2 + twist[4] ** 2 + twist[5] ** 2)
        if rate > params[MAX_RATE]:
            for i in range(3, 6):
                twist[i] *= params[MAX_RATE] / rate

    # H = J^T W J + P + lambda I, c = P k_q e - J^T W xi_d, P = w_q (I - J^+ J) + w_s I
    w_q = params[POSTURE_WEIGHT]
    if singularity == 0.0:
        residue = w_q * SINGULAR_POSTURE_SHARE
    else:
        residue = w_q * (SINGULAR_POSTURE_SHARE + singularity * (1.0 - SINGULAR_POSTURE_SHARE))
    projector = np.empty((n, n))  # J^+ J of the task's rows (symmetric)
    for i in range(n):
        for j in range(i + 1):
            total = 0.0
            for r in range(rows):
                total += null_space_inverse[i, r] * jacobian[r, j]
            projector[i, j] = total
            projector[j, i] = total
    for i in range(n):
        for j in range(i + 1):
            task_part = 0.0
            for r in range(6):
                task_part += jacobian[r, i] * task_weights[r] * jacobian[r, j]
            value = task_part - w_q * projector[i, j]
            if i == j:
                value += params[DAMPING] + w_q + residue
            H[i, j] = value
            H[j, i] = value
    gain = params[POSTURE_GAIN]
    finite = True
    for i in range(n):
        posture_pull = 0.0
        for j in range(n):
            identity = 1.0 if i == j else 0.0
            posture_pull += (w_q * (identity - projector[i, j]) + residue * identity) * (
                posture_error[j]
            )
        task_pull = 0.0
        for r in range(6):
            task_pull += twist[r] * task_weights[r] * jacobian[r, i]
        c[i] = posture_pull * gain - task_pull
        finite = finite and math.isfinite(c[i])

    joint_bounds(q_dof, v_last, v_before_last, limits, params, limited, jerk_limited, H, c, bounds)

    reach = 0.0
    if limited:  # how far ahead the collision rows are needed: braking at the tool's speed
        velocity = np.empty(3)
        for r in range(3):
            total = 0.0
            for k in range(n):
                total += jacobian[r, k] * v_last[k]
            velocity[r] = total
        tool_speed = math.sqrt(velocity[0] ** 2 + velocity[1] ** 2 + velocity[2] ** 2)
        if tool_speed > 0.0:
            rates = _joint_rates(capability, 0, velocity / tool_speed)
            deceleration = CAPABILITY_MARGIN * smallest_ratio(a_max, rates)
            reach = params[SECURITY] + 2.0 * tool_speed * tool_speed / deceleration
    return singularity, reach, finite


@_jit
def joint_bounds(
    q_dof: np.ndarray,
    v_last: np.ndarray,
    v_before_last: np.ndarray,
    limits: np.ndarray,
    params: np.ndarray,
    limited: bool,
    jerk_limited: bool,
    H: np.ndarray,
    c: np.ndarray,
    bounds: np.ndarray,
) -> None:
    """The box (2, nv) on ``v``: per joint, the speed from which braking at ``a_max`` still
    stops before a position limit (the fraction ``g`` of the distance per cycle for a joint
    without an acceleration limit), within ``+-v_max``; a joint outside its limits may not
    move farther out and gets the recovery term in ``H`` and ``c``; then narrowed to
    ``v_last +- a_max dt`` and ``2 v_last - v_prev +- j_max dt^2`` (where a narrowing
    does not meet the box, the box's nearest edge wins)."""
    dt = params[DT]
    gain = params[LIMIT_GAIN]
    for i in range(q_dof.shape[0]):
        to_lower = limits[Q_MIN, i] - q_dof[i]
        to_upper = limits[Q_MAX, i] - q_dof[i]
        a_max = limits[A_MAX, i]
        v_max = limits[V_MAX, i]
        if math.isfinite(a_max):
            low = to_lower if to_lower > 0.0 else -braking_speed(-to_lower, a_max, dt)
            high = to_upper if to_upper < 0.0 else braking_speed(to_upper, a_max, dt)
        else:
            low = to_lower * (gain / dt)
            high = to_upper * (gain / dt)
        below, above = low > 0.0, high < 0.0
        if below or above:  # outside its limits: pulled back at the recovery speed
            H[i, i] += params[RECOVERY_WEIGHT]
            pull = params[RECOVERY_WEIGHT] * limits[RECOVERY_SPEED, i]
            c[i] -= pull if below else -pull
        low = np_min(np_max(low, -v_max), 0.0)
        high = np_min(np_max(high, 0.0), v_max)
        if limited:
            reach = a_max * dt
            low = np_min(np_max(low, v_last[i] - reach), high)
            high = np_max(np_min(high, v_last[i] + reach), low)
            if jerk_limited:
                centre = 2.0 * v_last[i] - v_before_last[i]
                jerk_reach = limits[J_MAX, i] * dt * dt
                low = np_min(np_max(low, centre - jerk_reach), high)
                high = np_max(np_min(high, centre + jerk_reach), low)
        bounds[0, i] = low
        bounds[1, i] = high


@_jit
def brake_before_contact(
    G: np.ndarray,
    h: np.ndarray,
    row_count: int,
    row_distances_m: np.ndarray,
    security_m: float,
    a_max: np.ndarray,
    bounds: np.ndarray,
    dt_s: float,
) -> None:
    """The damper rows of an arm with acceleration limits (``h`` in place, its first
    ``row_count`` rows): a pair may close no faster than it can still brake before the
    security margin, its closing speed falling at most ``CAPABILITY_MARGIN`` of what the
    joints' limits allow; a row the box cannot meet asks no more than the box's best."""
    n = G.shape[1]
    for r in range(row_count):
        gap = np_max(row_distances_m[r] - security_m, 0.0)
        deceleration = 0.0
        reachable = 0.0
        for k in range(n):
            if G[r, k] != 0.0:  # (a joint that does not move the pair limits nothing)
                deceleration += abs(G[r, k]) * a_max[k]
            reachable += np_min(G[r, k] * bounds[0, k], G[r, k] * bounds[1, k])
        deceleration *= CAPABILITY_MARGIN
        # no braking bound where no joint moves the pair (0) or one without an acceleration
        # limit does (inf: it may stop at once); NaN in G reaches h through ``reachable``
        limited = 0.0 < deceleration < math.inf
        brake = braking_speed(gap, deceleration, dt_s) if limited else math.inf
        h[r] = np_max(np_min(h[r], brake), reachable)


@_jit
def any_row_binding(G: np.ndarray, h: np.ndarray, v: np.ndarray, tolerance: float) -> bool:
    """Whether some row of ``G v <= h`` is met within ``tolerance`` of equality."""
    for r in range(G.shape[0]):
        total = 0.0
        for k in range(G.shape[1]):
            total += G[r, k] * v[k]
        if total >= h[r] - tolerance:
            return True
    return False


@_jit
def box_is_ordered(lower: np.ndarray, upper: np.ndarray) -> bool:
    """Whether ``lower <= upper`` everywhere (NaN fails)."""
    ordered = True
    for i in range(lower.shape[0]):
        ordered = ordered and lower[i] <= upper[i]
    return ordered


@_jit
def clip_into_box(v: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Clip ``v`` into ``[lower, upper]`` in place if it is finite; whether it is."""
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    for i in range(v.shape[0]):
        v[i] = np_min(np_max(v[i], lower[i]), upper[i])
    return True


@_jit
def daqp_bounds(
    lower: np.ndarray,
    upper: np.ndarray,
    h: np.ndarray,
    lower_out: np.ndarray,
    upper_out: np.ndarray,
    sense: np.ndarray,
) -> None:
    """DAQP's bound vectors: the box within +-1e30 (DAQP's infinity), then the rows'
    right-hand sides ``h`` above (their lower side stays at -1e30); every constraint's
    ``sense`` reset (DAQP writes its active set there)."""
    n = lower.shape[0]
    for i in range(n):
        lower_out[i] = np_max(lower[i], -1e30)
        upper_out[i] = np_min(upper[i], 1e30)
    for r in range(h.shape[0]):
        upper_out[n + r] = h[r]
    for i in range(sense.shape[0]):
        sense[i] = 0


@_jit
def damper_rows(
    points: np.ndarray,
    normals: np.ndarray,
    jacobians: np.ndarray,
    support_first: np.ndarray,
    support_second: np.ndarray,
    pairs: np.ndarray,
    distances_m: np.ndarray,
    slope_per_s: float,
    security_m: float,
    G: np.ndarray,
    h: np.ndarray,
) -> None:
    """The velocity-damper rows of ``k = len(pairs)`` pairs into ``G[:k]`` and ``h[:k]``:
    ``G`` the rate at which the joints close each pair, ``n^T (J_a(p_a) - J_b(p_b))``, and
    ``h = max(slope (d - d_s), 0)``.

    ``points`` (2k, >=3) holds the nearest points on the first bodies then on the second,
    ``normals`` (>=k, >=3) the unit normals from the first body to the second, in the world;
    ``jacobians`` (6, nv) the joints' WORLD-frame Jacobians (twists at the world origin:
    a point ``p`` moves at ``J_lin + J_ang x p``); ``support_first/second`` (P, nv) the dofs
    that move each pair's first and second body; ``distances_m`` the pairs' distances."""
    k = pairs.shape[0]
    n = G.shape[1]
    for r in range(k):
        pair = pairs[r]
        nx, ny, nz = normals[r, 0], normals[r, 1], normals[r, 2]
        for side in range(2):
            px, py, pz = points[side * k + r, 0], points[side * k + r, 1], points[side * k + r, 2]
            # n^T (J_lin + J_ang x p) = n^T J_lin + (p x n)^T J_ang
            mx, my, mz = py * nz - pz * ny, pz * nx - px * nz, px * ny - py * nx
            support = support_first if side == 0 else support_second
            for j in range(n):
                rate = (
                    nx * jacobians[0, j]
                    + ny * jacobians[1, j]
                    + nz * jacobians[2, j]
                    + mx * jacobians[3, j]
                    + my * jacobians[4, j]
                    + mz * jacobians[5, j]
                ) * support[pair, j]
                if side == 0:
                    G[r, j] = rate
                else:
                    G[r, j] -= rate
        h[r] = np_max(slope_per_s * (distances_m[r] - security_m), 0.0)
