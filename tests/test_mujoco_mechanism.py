"""The truss mechanism the MuJoCo world builds from a path (predforce.worlds.mujoco.mechanism):
its stages' rigid motions carry the handle along the path, for any hinge, slide, screw
and compound of them. Pure kinematics: no MuJoCo needed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from predforce.errors import ConfigError
from predforce.robots.paths import path_from_spec
from predforce.worlds.mujoco.mechanism import Mechanism, mechanism_of

unit = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: math.hypot(*v) > 0.2)
point = st.tuples(*[st.floats(-0.5, 0.5)] * 3)


def _rotary(kind: str) -> st.SearchStrategy[dict[str, object]]:
    spec = {
        "type": st.just(kind),
        "axis_point": point,
        "axis_direction": unit,
        "start_point": point,
        "sweep_deg": st.floats(10.0, 170.0) | st.floats(-170.0, -10.0),
    }
    if kind == "screw":
        spec["pitch_m_per_rev"] = st.floats(-0.4, 0.4)
    return st.fixed_dictionaries(spec)


slide = st.fixed_dictionaries(
    {"type": st.just("slide"), "start": point, "direction": unit, "length_m": st.floats(0.05, 0.5)}
)
single = _rotary("hinge") | _rotary("screw") | slide


def _leads(mechanism: Mechanism, s_m: float) -> list[float]:
    """The lead joints at arc length ``s_m``: earlier stages at their ends, later at 0."""
    leads, left = [], s_m
    for stage in mechanism.stages:
        part = min(max(left, 0.0), stage.length_m)
        leads.append(part / stage.m_per_unit)
        left -= part
    return leads


def _handle(mechanism: Mechanism, leads: list[float]) -> np.ndarray:
    """The handle carried by the stages' motions (each stage's in world, in turn)."""
    p = mechanism.handle
    for stage, lead in zip(mechanism.stages, leads, strict=True):
        p = stage.motion(lead).act(p)
    return p


@settings(max_examples=60, deadline=None)
@given(specs=st.lists(single, min_size=1, max_size=3), fraction=st.floats(0.0, 1.0))
def test_the_stages_carry_the_handle_along_the_path(
    specs: list[dict[str, object]], fraction: float
) -> None:
    spec = specs[0] if len(specs) == 1 else {"type": "compound", "stages": specs}
    try:
        path = path_from_spec(spec)
    except ConfigError:
        return  # a start point on the axis, a zero-length helix: no path to build
    mechanism = mechanism_of(path, spec["type"])
    s_m = fraction * path.length_m
    leads = _leads(mechanism, s_m)
    assert mechanism.s_of(np.array(leads)) == pytest.approx(s_m, abs=1e-9)
    np.testing.assert_allclose(_handle(mechanism, leads), path.point(s_m), atol=1e-9)


def test_polyline_and_spline_are_no_mechanism() -> None:
    for spec in (
        {"type": "polyline", "points": [[0, 0, 0], [0.1, 0, 0], [0.2, 0.01, 0]]},
        {"type": "spline", "points": [[0, 0, 0], [0.1, 0.02, 0], [0.2, 0, 0], [0.3, 0.02, 0]]},
    ):
        with pytest.raises(ConfigError) as info:
            mechanism_of(path_from_spec(spec), spec["type"])
        assert info.value.field == "path" and info.value.value == spec["type"]
