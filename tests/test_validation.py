"""Validation at every boundary: scenario paths, CLI arguments and library calls.

Every bad input gets a :class:`~predforce.errors.ConfigError` (or a one-line CLI error)
that names the field and the value, or a documented safe reaction; never a traceback from
inside numpy or Pinocchio, and never a NaN passed on.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from predforce.errors import ConfigError
from predforce.robots.paths import PolylinePath, SplinePath, path_from_spec
from predforce.robots.paths.factory import KINK_SPAN_M, MAX_KINK_DEG

START = [0.45, -0.1, 0.3]


def _corner(turn_deg: float, seg_m: float = 0.1) -> list[list[float]]:
    """Three points: along +x, then a turn of ``turn_deg`` in the horizontal plane."""
    a = np.array(START)
    b = a + np.array([seg_m, 0.0, 0.0])
    t = math.radians(turn_deg)
    c = b + seg_m * np.array([math.cos(t), math.sin(t), 0.0])
    return [a.tolist(), b.tolist(), c.tolist()]


def _bend(total_deg: float, radius_m: float, per_vertex_deg: float = 10.0) -> list[list[float]]:
    """A straight, a bend of ``total_deg`` drawn with vertices every ``per_vertex_deg``
    on a circle of ``radius_m``, and another straight."""
    a = np.array(START)
    b = a + np.array([0.1, 0.0, 0.0])
    points = [a, b]
    n = max(1, round(total_deg / per_vertex_deg))
    centre = b + np.array([0.0, radius_m, 0.0])
    for k in range(1, n + 1):
        phi = math.radians(total_deg) * k / n
        points.append(centre + radius_m * np.array([math.sin(phi), -math.cos(phi), 0.0]))
    t = math.radians(total_deg)
    points.append(points[-1] + 0.1 * np.array([math.cos(t), math.sin(t), 0.0]))
    return [p.tolist() for p in points]


def _field(spec: Any, **kwargs: Any) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        path_from_spec(spec, **kwargs)
    return info.value


# ============================================================================ paths


def test_repeated_points_are_dropped_and_documented() -> None:
    points = [[0, 0, 0], [0, 0, 0], [0.1, 0, 0], [0.1, 0, 0], [0.1, 0, 0], [0.2, 0, 0]]
    for cls in (PolylinePath, SplinePath):
        path = cls(points)
        assert path.vertex_indices.tolist() == [0, 2, 5]
        assert path.length_m == pytest.approx(0.2)
        assert np.isfinite(path.tangents(np.linspace(0, 0.2, 50))).all()


@pytest.mark.parametrize("kind", ["polyline", "spline"])
def test_only_repeated_points_is_zero_length(kind: str) -> None:
    err = _field({"type": kind, "points": [START, START, START]})
    assert err.field == "path.points"
    assert "zero length" in err.reason


@pytest.mark.parametrize(
    ("points", "field", "words"),
    [
        ([1, 2, 3], "path.points", "flat list"),
        ([0.4, 0.0, 0.3, 0.5], "path.points", "flat list"),
        ({"a": [0, 0, 0], "b": [1, 0, 0]}, "path.points", "list of [x, y, z]"),
        ("0 0 0; 1 0 0", "path.points", "list of [x, y, z]"),
        ([[0, 0, 0], [0.1, 0]], "path.points[1]", "3 numbers"),
        ([[0, 0, 0], [0.1, 0, 0, 0]], "path.points[1]", "3 numbers"),
        ([[0, 0, 0], [[0.1, 0, 0]]], "path.points[1]", "3 numbers"),
        ([[0, 0, 0], ["0.1", 0, 0]], "path.points[1]", "real numbers"),
        ([[0, 0, 0], [0.1, 0, 1j]], "path.points[1]", "real numbers"),
        ([[0, 0, 0], [0.1, False, 0]], "path.points[1]", "real numbers"),
        ([[0, 0, 0], [0.1, None, 0]], "path.points[1]", "real numbers"),
        ([[0, 0, 0], [0.1, 0, 0], [math.nan, 0, 0]], "path.points[2]", "finite"),
        ([[0, 0, 0], [0.1, 0, 0], [0.2, -math.inf, 0]], "path.points[2]", "finite"),
        ([[0, 0, 0], [1e7, 0, 0]], "path.points[1]", "within"),
        ([[0, 0, 0], [1e300, 0, 0]], "path.points[1]", "within"),
        ([[0, 0, 0]], "path.points", "at least 2"),
        ([], "path.points", "at least 2"),
        (5, "path.points", "list of [x, y, z]"),
        (None, "path.points", "list of [x, y, z]"),
    ],
)
@pytest.mark.parametrize("kind", ["polyline", "spline"])
def test_bad_points_name_the_point(kind: str, points: Any, field: str, words: str) -> None:
    err = _field({"type": kind, "points": points})
    assert err.field == field
    assert words in err.reason
    assert field.removeprefix("path.") in str(err) or field in str(err)


def test_numpy_points_of_other_dtypes() -> None:
    ints = np.array([[0, 0, 0], [1, 0, 0]])
    assert path_from_spec({"type": "polyline", "points": ints}).length_m == 1.0
    assert path_from_spec({"type": "polyline", "points": ints.astype(np.float32)}).length_m == 1.0
    err = _field({"type": "polyline", "points": ints.astype(complex)})
    assert err.field == "path.points[0]"
    err = _field({"type": "polyline", "points": ints.astype(object).astype(str)})
    assert err.field == "path.points[0]"


@pytest.mark.parametrize(
    ("spec", "field"),
    [
        ({"type": "slide", "start": START, "direction": [1, 0, 0], "length_m": 0}, "length_m"),
        ({"type": "slide", "start": START, "direction": [1, 0, 0], "length_m": 1e300}, "length_m"),
        ({"type": "slide", "start": START, "direction": [1, 0, 0], "length_m": 1j}, "length_m"),
        ({"type": "slide", "start": START, "direction": [0, 0, 0], "length_m": 0.1}, "direction"),
        (
            {"type": "slide", "start": START, "direction": [1e200, 1e200, 0], "length_m": 0.1},
            "direction",
        ),
        (
            {
                "type": "screw",
                "axis_point": [0.4, 0, 0.3],
                "axis_direction": [0, 0, 1],
                "start_point": [0.45, 0, 0.3],
                "pitch_m_per_rev": 1e300,
                "sweep_deg": 90,
            },
            "pitch_m_per_rev",
        ),
        (
            {
                "type": "screw",
                "axis_point": [0.4, 0, 0.3],
                "axis_direction": [0, 0, 1],
                "start_point": [0.45, 0, 0.3],
                "pitch_m_per_rev": 0.1,
                "sweep_deg": 1e300,
            },
            "sweep_deg",
        ),
    ],
)
def test_huge_or_degenerate_scalars_name_the_field(spec: dict, field: str) -> None:
    assert _field(spec).field == f"path.{field}"


@pytest.mark.parametrize("turn_deg", [0.0, 10.0, 20.0, 30.0, 45.0])
def test_corners_the_estimator_follows_are_accepted(turn_deg: float) -> None:
    path = path_from_spec({"type": "polyline", "points": _corner(turn_deg)})
    assert math.degrees(path.sharpest_turn(KINK_SPAN_M)[2]) == pytest.approx(turn_deg, abs=1e-6)


@pytest.mark.parametrize("turn_deg", [46.0, 60.0, 90.0, 135.0, 180.0])
def test_sharper_corners_are_rejected_naming_the_vertex(turn_deg: float) -> None:
    points = _corner(turn_deg)
    err = _field({"type": "polyline", "points": points})
    assert err.field == "path.points[1]"
    assert err.value == points[1]
    assert f"turns {turn_deg:.1f} deg at this point" in err.reason
    assert f"max_kink_deg={MAX_KINK_DEG:g}" in err.reason
    assert "compound" in err.reason  # says how to declare a latch there


def test_the_vertex_index_counts_dropped_duplicates() -> None:
    a, b, c = _corner(90.0)
    err = _field({"type": "polyline", "points": [a, a, b, b, c]})
    assert err.field == "path.points[2]"


def test_a_corner_drawn_with_close_vertices_is_one_kink() -> None:
    points = _bend(90.0, radius_m=0.005)  # nine 10 deg turns within 8 mm of arc
    err = _field({"type": "polyline", "points": points})
    assert err.field == "path.points[1]"
    assert "between points[1] and points[" in err.reason


@pytest.mark.parametrize("radius_m", [0.015, 0.02, 0.05, 0.2])
def test_dense_points_along_a_curve_are_accepted(radius_m: float) -> None:
    path = path_from_spec({"type": "polyline", "points": _bend(90.0, radius_m, 1.0)})
    assert math.degrees(path.sharpest_turn(KINK_SPAN_M)[2]) <= MAX_KINK_DEG


def test_a_dense_circle_and_the_example_polyline_are_accepted() -> None:
    from pathlib import Path

    from predforce.scenario import load_scenario

    theta = np.linspace(0.0, math.pi, 5000)
    circle = np.column_stack([0.2 * np.cos(theta), 0.2 * np.sin(theta), 0.0 * theta])
    assert path_from_spec({"type": "polyline", "points": circle}).length_m > 0.6
    example = Path(__file__).resolve().parents[1] / "experiments/scenarios/polyline-arc.yaml"
    assert load_scenario(example).path["type"] == "polyline"


def test_a_kink_at_a_compound_join_is_a_latch_and_accepted() -> None:
    a, b, c = _corner(90.0)
    spec = {
        "type": "compound",
        "stages": [{"type": "polyline", "points": [a, b]}, {"type": "polyline", "points": [b, c]}],
    }
    path = path_from_spec(spec)
    assert path.latches_s == pytest.approx((0.1,))


def test_a_kink_inside_a_stage_names_the_stage() -> None:
    spec = {
        "type": "compound",
        "stages": [
            {"type": "slide", "start": START, "direction": [0, 1, 0], "length_m": 0.05},
            {"type": "polyline", "points": _corner(90.0)},
        ],
    }
    assert _field(spec).field == "path.stages[1].points[1]"


def test_max_kink_deg_accepts_a_kink_knowingly() -> None:
    spec = {"type": "polyline", "points": _corner(90.0), "max_kink_deg": 90}
    assert path_from_spec(spec).length_m == pytest.approx(0.2)
    spec["max_kink_deg"] = 89
    assert _field(spec).field == "path.points[1]"
    for bad in (0, -5, 181, math.nan, "90", True):
        spec["max_kink_deg"] = bad
        err = _field(spec)
        assert err.field == "path.max_kink_deg"
        assert err.value is bad or (bad != bad and err.value != err.value)


def test_a_spline_with_a_tight_turn_is_rejected() -> None:
    err = _field({"type": "spline", "points": _bend(90.0, radius_m=0.003)})
    assert err.field.startswith("path.points[")
    assert "max_kink_deg" in err.reason
    smooth = [[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0]]  # a 90 deg turn spread over ~10 cm
    assert path_from_spec({"type": "spline", "points": smooth}).length_m > 0.15


def test_too_many_points_within_the_kink_span_are_rejected_quickly() -> None:
    n = 20_000
    points = np.column_stack([np.arange(n) * 1e-6, np.zeros(n), np.zeros(n)])
    err = _field({"type": "polyline", "points": points})
    assert err.field == "path.points"
    assert "too dense" in err.reason


def test_a_kinked_polyline_is_rejected_when_the_scenario_loads() -> None:
    from predforce.scenario import scenario_from_dict

    with pytest.raises(ConfigError) as info:
        scenario_from_dict({"path": {"type": "polyline", "points": _corner(90.0)}})
    assert info.value.field == "path.points[1]"


_coordinate = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1.0, max_value=1.0),
    st.integers(-3, 3),
    st.sampled_from([None, "x", True, 1j]),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(["polyline", "spline"]),
    points=st.lists(
        st.one_of(st.lists(_coordinate, min_size=0, max_size=4), _coordinate),
        min_size=0,
        max_size=8,
    ),
)
def test_any_points_give_a_path_or_a_config_error(kind: str, points: list) -> None:
    try:
        path = path_from_spec({"type": kind, "points": points})
    except ConfigError as err:
        assert err.field.startswith("path.points") or err.field == "path"
        return
    s = np.linspace(0.0, path.length_m, 33)
    tangents = path.tangents(s)
    assert np.isfinite(path.points(s)).all()
    np.testing.assert_allclose(np.linalg.norm(tangents, axis=1), 1.0, atol=1e-9)
