"""The assist marks: they point the right way in the device frame for any mapping.

Following a mark (moving the command by R_dc times the device motion it shows) must
reduce |Dv| (cancel) and bring D.T toward |Fd| / fp (drive), for rotated mappings too.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from predforce.control.assist import DeviceMapping, axis_angle_rotation, compute_cues
from predforce.control.rule import decompose
from predforce.errors import ConfigError

FP, FD, K_ROT = 2000.0, 10.0, 20.0
TOL_N = 1.0

vectors = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


NO_ROTATION_ERROR = np.zeros(3)


def _cues(d, tangent, mapping, rotation_error=NO_ROTATION_ERROR):
    return compute_cues(d, tangent, rotation_error, FD, FP, K_ROT, mapping, TOL_N, 0.1)


@settings(max_examples=200, deadline=None)
@given(
    d=vectors,
    tangent=vectors.filter(lambda v: np.linalg.norm(v) > 0.1),
    axis=vectors.filter(lambda v: np.linalg.norm(v) > 0.1),
    angle=st.floats(-math.pi, math.pi),
    fraction=st.floats(0.05, 1.0),
)
def test_following_the_marks_fixes_the_force(d, tangent, axis, angle, fraction) -> None:
    d = d * 0.01
    tangent = _unit(tangent)
    mapping = axis_angle_rotation(axis, angle)
    cues = _cues(d, tangent, mapping)
    before = decompose(d, tangent)
    # The operator moves the device a fraction of the way each mark shows; the command
    # moves by R_dc times that (rate control through the mapping).
    moved = d + fraction * (mapping @ cues.cancel.motion)
    after = decompose(moved, tangent)
    if np.linalg.norm(before.d_cross) > 1e-9:
        assert np.linalg.norm(after.d_cross) < np.linalg.norm(before.d_cross)
    assert after.along_m == pytest.approx(before.along_m, abs=1e-12)
    driven = decompose(d + fraction * (mapping @ cues.drive.motion), tangent)
    gap_before = abs(FD / FP - before.along_m)
    if gap_before > 1e-9:
        assert abs(FD / FP - driven.along_m) < gap_before
    assert np.linalg.norm(driven.d_cross - before.d_cross) < 1e-12


def test_marks_are_in_the_device_frame_for_a_quarter_turn() -> None:
    # Device turned +90 deg about z: device x is command y. A cross offset along command +y
    # (tangent along x) must be cancelled by pushing the device toward -x.
    mapping = DeviceMapping(angle_rad=math.pi / 2).rotation_at(0.0)
    cues = _cues(np.array([FD / FP, 0.002, 0.0]), np.array([1.0, 0.0, 0.0]), mapping)
    np.testing.assert_allclose(cues.cancel.direction, [-1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(cues.drive.direction, [0.0, -1.0, 0.0], atol=1e-12)
    assert cues.cancel.amount == pytest.approx(0.002)
    assert not cues.cancel.satisfied
    assert cues.drive.satisfied


def test_drive_points_back_when_pushing_too_hard() -> None:
    cues = _cues(np.array([3 * FD / FP, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.eye(3))
    assert cues.drive.amount == pytest.approx(-2 * FD / FP)
    assert cues.cancel.satisfied and not cues.drive.satisfied


def test_torque_cancel_rotates_back() -> None:
    error = np.array([0.0, 0.0, 0.05])
    cues = _cues(np.array([FD / FP, 0, 0]), np.array([1.0, 0, 0]), np.eye(3), error)
    np.testing.assert_allclose(cues.torque_cancel.motion, -error)
    assert not cues.torque_cancel.satisfied
    assert not cues.satisfied


def test_satisfied_within_tolerance() -> None:
    d = np.array([FD / FP + 0.4 / FP, 0.4 / FP, 0.0])
    cues = _cues(d, np.array([1.0, 0.0, 0.0]), np.eye(3))
    assert cues.satisfied


def test_mapping_turns_during_the_task() -> None:
    mapping = DeviceMapping(angle_rad=0.0, rate_rad_per_s=math.pi / 2)
    np.testing.assert_allclose(mapping.rotation_at(1.0) @ [1.0, 0, 0], [0, 1.0, 0], atol=1e-12)
    with pytest.raises(ConfigError, match="device_rotation_axis"):
        DeviceMapping(axis=np.zeros(3))
    with pytest.raises(ConfigError, match="device_rotation"):
        DeviceMapping(angle_rad=math.nan)
