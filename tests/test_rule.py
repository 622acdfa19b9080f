"""The predictive-force rule: decomposition identities, the target and the rate limit."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from predforce.control.rule import (
    RateLimit,
    decompose,
    step_toward,
    target_command,
    turn_toward,
)
from predforce.errors import ConfigError

finite = st.floats(-10.0, 10.0, allow_nan=False)
vectors = arrays(np.float64, 3, elements=finite)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@settings(max_examples=200, deadline=None)
@given(d=vectors, raw_tangent=vectors.filter(lambda v: np.linalg.norm(v) > 1e-3))
def test_decomposition_identities(d: np.ndarray, raw_tangent: np.ndarray) -> None:
    tangent = _unit(raw_tangent)
    split = decompose(d, tangent)
    np.testing.assert_allclose(split.d_tan + split.d_cross, d, atol=1e-12)
    assert abs(split.d_cross @ tangent) <= 1e-9 * (1 + np.linalg.norm(d))
    assert np.linalg.norm(np.cross(split.d_tan, tangent)) <= 1e-9 * (1 + np.linalg.norm(d))
    np.testing.assert_allclose(
        np.linalg.norm(split.d_tan) ** 2 + np.linalg.norm(split.d_cross) ** 2,
        np.linalg.norm(d) ** 2,
        rtol=1e-9,
        atol=1e-12,
    )


@settings(max_examples=100, deadline=None)
@given(
    p_act=vectors,
    raw_tangent=vectors.filter(lambda v: np.linalg.norm(v) > 1e-3),
    force=st.floats(0.1, 100.0),
    stiffness=st.floats(10.0, 1e5),
)
def test_target_gives_the_wanted_force_along_and_none_across(
    p_act: np.ndarray, raw_tangent: np.ndarray, force: float, stiffness: float
) -> None:
    tangent = _unit(raw_tangent)
    p_target = target_command(p_act, tangent, force, stiffness)
    split = decompose(p_target - p_act, tangent)
    # Pd - Pt cancels digits: the error is a few ulps of |Pt|, times the stiffness.
    rounding_n = stiffness * 1e-14 * (1.0 + np.linalg.norm(p_act))
    assert stiffness * split.along_m == pytest.approx(force, rel=1e-9, abs=rounding_n)
    assert stiffness * np.linalg.norm(split.d_cross) <= 1e-9 * force + rounding_n


@settings(max_examples=200, deadline=None)
@given(p_from=vectors, p_to=vectors, max_step=st.floats(1e-6, 1.0))
def test_step_toward_never_exceeds_the_step_and_goes_straight(
    p_from: np.ndarray, p_to: np.ndarray, max_step: float
) -> None:
    p_next = step_toward(p_from, p_to, max_step)
    assert np.linalg.norm(p_next - p_from) <= max_step + 1e-12
    remaining_before = np.linalg.norm(p_to - p_from)
    remaining_after = np.linalg.norm(p_to - p_next)
    assert remaining_after <= remaining_before + 1e-12
    if remaining_before <= max_step:
        np.testing.assert_array_equal(p_next, p_to)


def test_step_toward_returns_a_copy() -> None:
    target = np.array([1.0, 2.0, 3.0])
    result = step_toward(np.zeros(3), target, 10.0)
    result[0] = 99.0
    assert target[0] == 1.0


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_rate_limit_rejects_bad_speed(value: float) -> None:
    with pytest.raises(ConfigError, match="max_speed_m_per_s"):
        RateLimit(max_speed_m_per_s=value)


def test_rate_limit_steps() -> None:
    rate = RateLimit(max_speed_m_per_s=0.25, max_rate_rad_per_s=1.0)
    assert rate.max_step_m(0.001) == pytest.approx(2.5e-4)
    assert rate.max_turn_rad(0.002) == pytest.approx(2e-3)


@settings(max_examples=200, deadline=None)
@given(
    axis_from=vectors.filter(lambda v: np.linalg.norm(v) > 1e-3),
    axis_to=vectors.filter(lambda v: np.linalg.norm(v) > 1e-3),
    angle_from=st.floats(0.0, 3.0),
    angle_to=st.floats(0.0, 3.0),
    max_turn=st.floats(1e-5, 1.0),
)
def test_turn_toward_is_bounded_and_reaches_close_targets(
    axis_from: np.ndarray,
    axis_to: np.ndarray,
    angle_from: float,
    angle_to: float,
    max_turn: float,
) -> None:
    r_from = pin.exp3(_unit(axis_from) * angle_from)
    r_to = pin.exp3(_unit(axis_to) * angle_to)
    r_next = turn_toward(r_from, r_to, max_turn)
    np.testing.assert_allclose(r_next @ r_next.T, np.eye(3), atol=1e-9)
    turned = np.linalg.norm(pin.log3(r_next @ r_from.T))
    assert turned <= max_turn + 1e-7
    before = np.linalg.norm(pin.log3(r_to @ r_from.T))
    after = np.linalg.norm(pin.log3(r_to @ r_next.T))
    assert after <= before + 1e-7
    if before <= max_turn - 1e-6:
        np.testing.assert_allclose(r_next, r_to, atol=1e-12)


# ------------------------------------------------- edges and details (from mutation testing)


def test_decomposition_keeps_d() -> None:
    d = np.array([1.0, 2.0, 3.0])
    split = decompose(d, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_array_equal(split.d, d)
    assert split.along_m == 3.0


def test_zero_force_and_zero_step_are_valid_in_any_number_type() -> None:
    p, tangent = np.array([0.1, 0.2, 0.3]), np.array([1.0, 0.0, 0.0])
    for zero in (0, 0.0, np.float64(0.0)):
        np.testing.assert_array_equal(target_command(p, tangent, zero, 2000), p)
        np.testing.assert_array_equal(step_toward(np.zeros(3), p, zero), np.zeros(3))
        np.testing.assert_array_equal(turn_toward(np.eye(3), pin.exp3(p), zero), np.eye(3))
    # a small force as a numpy number (the checked path): fp * offset = force
    np.testing.assert_allclose(
        target_command(p, tangent, np.float64(0.5), 2000), p + np.array([2.5e-4, 0, 0])
    )


def test_no_limit_in_any_number_type() -> None:
    p, rotation = np.array([3.0, 4.0, 0.0]), pin.exp3(np.array([0.0, 0.0, 3.0]))
    for unlimited in (math.inf, np.float64(math.inf)):
        np.testing.assert_array_equal(step_toward(np.zeros(3), p, unlimited), p)
        np.testing.assert_allclose(turn_toward(np.eye(3), rotation, unlimited), rotation)
    np.testing.assert_allclose(step_toward(np.zeros(3), p, 1), [0.6, 0.8, 0.0])  # an int limit


@pytest.mark.parametrize(
    ("call", "field", "value"),
    [
        (lambda: decompose([1.0, math.nan, 0.0], [1.0, 0.0, 0.0]), "d", None),
        (lambda: decompose([1.0, 0.0, 0.0], [2.0, 0.0, 0.0]), "tangent", None),
        (lambda: target_command(np.zeros(3), [1.0, 0, 0], -1.0, 2000.0), "target_force_n", -1.0),
        (lambda: target_command(np.zeros(3), [1.0, 0, 0], True, 2000.0), "target_force_n", True),
        (
            lambda: target_command(np.zeros(3), [1.0, 0, 0], 1e300, 1e-300),
            "stiffness_n_per_m",
            1e-300,
        ),
        (lambda: target_command([math.inf, 0, 0], [1.0, 0, 0], 1.0, 2000.0), "p_act", None),
        (lambda: step_toward(np.zeros(3), [math.inf, 0, 0], 0.1), "p_to", None),
        (lambda: step_toward([math.nan, 0, 0], np.zeros(3), 0.1), "p_from", None),
        (lambda: step_toward(np.zeros(3), np.ones(3), -0.5), "max_step_m", -0.5),
        (lambda: step_toward(np.zeros(3), np.ones(3), "far"), "max_step_m", "far"),
        (lambda: turn_toward(np.eye(3), np.eye(3), -1.0), "max_turn_rad", -1.0),
        (lambda: turn_toward(np.eye(3), 2.0 * np.eye(3), 0.1), "rotation_to", None),
        (lambda: turn_toward("I", np.eye(3), 0.1), "rotation_from", "I"),
        (lambda: turn_toward(np.eye(3), np.eye(2), 0.1), "rotation_to", None),
    ],
)
def test_errors_name_the_argument_and_its_value(call, field: str, value: object) -> None:
    with pytest.raises(ConfigError) as error:
        call()
    assert error.value.field == field
    assert error.value.reason
    if value is not None:
        assert error.value.value == value
    else:
        assert error.value.value is not None
