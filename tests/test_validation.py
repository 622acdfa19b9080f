"""Validation at every boundary: scenario paths, CLI arguments and library calls.

Every bad input gets a :class:`~predforce.errors.ConfigError` (or a one-line CLI error)
that names the field and the value, or a documented safe reaction; never a traceback from
inside numpy or Pinocchio, and never a NaN passed on.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from predforce.control.filtering import PointFilter
from predforce.control.modes import (
    ForceAccommodationGenerator,
    Measurement,
    ModelBasedGenerator,
    PredictiveForceGenerator,
)
from predforce.control.orientation import OrientationFollower
from predforce.control.rule import (
    check_rotation,
    decompose,
    step_toward,
    target_command,
    turn_toward,
)
from predforce.control.tangent import ESTIMATOR_NAMES, make_estimator
from predforce.errors import ConfigError
from predforce.robots.arm import load_robot
from predforce.robots.paths import PolylinePath, SlidePath, SplinePath, path_from_spec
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
    assert path.join_turns_rad() == pytest.approx((math.pi / 2,))  # for a scenario check


def test_numbers_yaml_reads_as_text_get_a_hint() -> None:
    import yaml

    spec = yaml.safe_load("{type: polyline, points: [[0.45, 0, 0.3], [0.5, 1e-3, 0.3]]}")
    err = _field(spec)
    assert err.field == "path.points[1]"
    assert "write 1.0e-3" in err.reason
    spec = yaml.safe_load(
        "{type: slide, start: [0.45, 0, 0.3], direction: [1, 0, 0], length_m: 1e-1}"
    )
    err = _field(spec)
    assert (err.field, err.value) == ("path.length_m", "1e-1")
    assert "YAML" in err.reason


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


# ==================================================================== library calls

P = np.array([0.4, 0.1, 0.3])
T = np.array([0.6, 0.8, 0.0])
R = pin.exp3(np.array([0.1, 0.2, 0.3]))

BAD_POINTS: dict[str, Any] = {
    "shape (2,)": np.zeros(2),
    "shape (3, 1)": np.zeros((3, 1)),
    "shape (1, 3)": np.zeros((1, 3)),
    "shape ()": 5.0,
    "list of 2": [1.0, 2.0],
    "string": "abc",
    "bytes": b"abc",
    "None": None,
    "mapping": {"x": 1.0},
    "complex array": np.array([1 + 1j, 0, 0]),
    "complex list": [1 + 1j, 0, 0],
    "object array": np.array([1, 2, 3], dtype=object),
    "bool array": np.array([True, False, True]),
    "bool list": [True, False, 1],
    "string list": ["1", "2", "3"],
    "None in list": [1.0, None, 2.0],
    "datetime array": np.array(["2020-01-01"] * 3, dtype="datetime64[D]"),
    "NaN": np.array([math.nan, 0.0, 0.0]),
    "inf": np.array([0.0, math.inf, 0.0]),
    "inf and -inf": np.array([math.inf, -math.inf, 0.0]),
    "NaN list": [0.0, 0.0, math.nan],
    "1e7 m": np.array([1e7, 0.0, 0.0]),
    "1e300 m": [1e300, 1e300, 0.0],
}
GOOD_POINTS: dict[str, Any] = {
    "int array": np.array([0, 0, 1]),
    "int list": [0, 0, 1],
    "tuple": (0.0, 0.0, 1.0),
    "float32": np.array([0, 0, 1], dtype=np.float32),
    "numpy scalars": [np.float64(0), np.int32(0), np.float32(1)],
}


def _one_line(err: ConfigError) -> None:
    assert "\n" not in str(err)


@pytest.mark.parametrize("name", ESTIMATOR_NAMES)
@pytest.mark.parametrize("key", list(BAD_POINTS))
def test_estimator_update_rejects_bad_points_and_keeps_its_state(name: str, key: str) -> None:
    estimator = make_estimator(name, initial_tangent=[1, 0, 0])
    for i in range(30):
        estimator.update(np.array([0.001 * i, 0.0, 0.0]))
    before, samples = estimator.estimate, estimator.sample_count
    with pytest.raises(ConfigError) as info:
        estimator.update(BAD_POINTS[key])
    assert info.value.field == "p_act"
    _one_line(info.value)
    assert estimator.estimate is before and estimator.sample_count == samples


@pytest.mark.parametrize("name", ESTIMATOR_NAMES)
@pytest.mark.parametrize("key", list(GOOD_POINTS))
def test_estimator_update_accepts_ints_lists_and_other_float_dtypes(name: str, key: str) -> None:
    estimator = make_estimator(name)
    estimate = estimator.update(GOOD_POINTS[key])
    assert np.isfinite(estimate.tangent).all()


@pytest.mark.parametrize(
    ("name", "params", "field"),
    [
        ("kalman", {}, "estimator"),
        (5, {}, "estimator"),
        ("circle", {"window": 0.04}, "estimator.window"),
        ("circle", {"window_m": "0.04"}, "window_m"),
        ("circle", {"window_m": True}, "window_m"),
        ("circle", {"window_m": math.nan}, "window_m"),
        ("circle", {"window_m": 1e300}, "window_m"),
        ("window", {"noise_m": -1e-3}, "noise_m"),
        ("displacement", {"min_distance_m": 1j}, "min_distance_m"),
        ("circle", {"initial_tangent": [0, 0, 0]}, "initial_tangent"),
        ("circle", {"initial_tangent": "x"}, "initial_tangent"),
        ("circle", {"initial_tangent": [1, 0, math.inf]}, "initial_tangent"),
        ("circle", {"flip_confirm_samples": 1.5}, "flip_confirm_samples"),
    ],
)
def test_make_estimator_bad_arguments(name: Any, params: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        make_estimator(name, **params)
    assert info.value.field == field


def test_estimator_params_from_a_scenario_file_build_an_estimator() -> None:
    from predforce.scenario import scenario_from_dict

    scenario = scenario_from_dict(
        {
            "path": {"type": "slide", "start": START, "direction": [1, 0, 0], "length_m": 0.1},
            "estimator_params": {"flip_confirm_samples": 3, "window_m": 0.05},
        }
    )  # (the scenario keeps every estimator parameter as a float)
    estimator = make_estimator(scenario.estimator, **scenario.estimator_params)
    assert estimator.flip_confirm_samples == 3


@pytest.mark.parametrize("name", ESTIMATOR_NAMES)
@pytest.mark.parametrize("ahead", [math.nan, math.inf, "1", None])
def test_estimator_predict_rejects_bad_distances(name: str, ahead: Any) -> None:
    with pytest.raises(ConfigError) as info:
        make_estimator(name).predict(ahead)
    assert info.value.field == "ahead_m"


_in_range = st.floats(-5e5, 5e5) | st.floats(-1.0, 1.0) | st.sampled_from([0.0, 1e-300, -5e5])
_non_finite = st.sampled_from([math.nan, math.inf, -math.inf])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(ESTIMATOR_NAMES),
    points=st.lists(st.tuples(_in_range, _in_range, _in_range), min_size=1, max_size=60),
    initial=st.booleans(),
    noise_m=st.sampled_from([0.0, 1e-4]),
)
def test_any_finite_points_give_a_finite_unit_tangent_or_an_invalid_zero(
    name: str, points: list, initial: bool, noise_m: float
) -> None:
    estimator = make_estimator(
        name, noise_m=noise_m, initial_tangent=[0, 0, 1] if initial else None
    )
    for point in points:
        estimate = estimator.update(np.array(point))
        norm = float(np.linalg.norm(estimate.tangent))
        assert np.isfinite(estimate.tangent).all()
        # the zero vector only before any estimate, without an initial tangent (documented)
        assert abs(norm - 1.0) < 1e-9 or (norm == 0.0 and not initial and not estimate.valid)
        assert math.isfinite(estimate.residual_m) and math.isfinite(estimate.curvature_per_m)
        assert np.isfinite(estimator.predict(0.01)).all()


@settings(max_examples=100, deadline=None)
@given(
    name=st.sampled_from(ESTIMATOR_NAMES),
    point=st.tuples(_in_range, _in_range, _in_range),
    axis=st.integers(0, 2),
    bad=_non_finite | st.floats(min_value=1.1e6) | st.floats(max_value=-1.1e6),
)
def test_any_non_finite_or_far_point_raises(name: str, point: tuple, axis: int, bad: float) -> None:
    values = list(point)
    values[axis] = bad
    for form in (np.array(values), values):
        with pytest.raises(ConfigError) as info:
            make_estimator(name).update(form)
        assert info.value.field == "p_act"


# ----------------------------------------------------------------------- the rule
@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: decompose(np.zeros(2), T), "d"),
        (lambda: decompose([0.1, "x", 0], T), "d"),
        (lambda: decompose(np.array([math.nan, 0, 0]), T), "d"),
        (lambda: decompose(P, np.array([1.0, 1.0, 0.0])), "tangent"),  # not unit
        (lambda: decompose(P, np.array([math.nan, 0.0, 0.0])), "tangent"),
        (lambda: decompose(P, np.eye(3)), "tangent"),
        (lambda: target_command(P, 2 * T, 10.0, 2000.0), "tangent"),
        (lambda: target_command(np.array([math.inf, 0, 0]), T, 10.0, 2000.0), "p_act"),
        (lambda: target_command(P[:2], T, 10.0, 2000.0), "p_act"),
        (lambda: target_command(P, T, -1.0, 2000.0), "target_force_n"),
        (lambda: target_command(P, T, math.nan, 2000.0), "target_force_n"),
        (lambda: target_command(P, T, "10", 2000.0), "target_force_n"),
        (lambda: target_command(P, T, 10.0, 0.0), "stiffness_n_per_m"),
        (lambda: target_command(P, T, 10.0, math.inf), "stiffness_n_per_m"),
        (lambda: target_command(P, T, 10.0, 1e-320), "stiffness_n_per_m"),
        (lambda: step_toward(P, np.array([0.0, math.nan, 0.0]), 1e-3), "p_to"),
        (lambda: step_toward(np.array([math.inf, 0, 0]), P, 1e-3), "p_from"),
        (lambda: step_toward(P, np.zeros((3, 1)), 1e-3), "p_to"),
        (lambda: step_toward(P, P + 1.0, math.nan), "max_step_m"),
        (lambda: step_toward(P, P + 1.0, -1e-3), "max_step_m"),
        (lambda: step_toward(P, P + 1.0, "1"), "max_step_m"),
        (lambda: turn_toward(R, 2.0 * R, 1e-3), "rotation_to"),
        (lambda: turn_toward(R, np.diag([1.0, 1.0, -1.0]), 1e-3), "rotation_to"),
        (lambda: turn_toward(R, np.full((3, 3), math.nan), 1e-3), "rotation_to"),
        (lambda: turn_toward(R, np.eye(4), 1e-3), "rotation_to"),
        (lambda: turn_toward(R, "eye", 1e-3), "rotation_to"),
        (lambda: turn_toward(np.zeros((3, 3)), R, 1e-3), "rotation_from"),
        (lambda: turn_toward(np.eye(3), R, math.nan), "max_turn_rad"),
        (lambda: turn_toward(np.eye(3), R, -1.0), "max_turn_rad"),
    ],
)
def test_rule_functions_name_the_bad_argument(call: Any, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        call()
    assert info.value.field == field
    _one_line(info.value)


def test_rule_functions_accept_lists_ints_and_a_zero_tangent() -> None:
    np.testing.assert_allclose(target_command([0, 0, 0], [1, 0, 0], 10, 2000), [0.005, 0, 0])
    np.testing.assert_allclose(target_command(P, np.zeros(3), 10.0, 2000.0), P)  # no push
    split = decompose([1, 2, 3], np.zeros(3))
    np.testing.assert_allclose(split.d_cross, [1, 2, 3])
    np.testing.assert_allclose(step_toward([0, 0, 0], [1, 0, 0], 0.5), [0.5, 0, 0])
    np.testing.assert_allclose(step_toward(P, P + 1.0, math.inf), P + 1.0)
    np.testing.assert_allclose(turn_toward(np.eye(3).tolist(), R, math.inf), R)
    assert check_rotation("R", np.eye(3, dtype=int)).dtype == np.float64


# ------------------------------------------------------------------ the generators
def _generators() -> dict[str, Any]:
    path = SlidePath([0.4, 0.0, 0.3], [1.0, 0.0, 0.0], 0.2)
    return {
        "auto": PredictiveForceGenerator(make_estimator("circle"), 10.0, 2000.0, 0.0),
        "auto with lead": PredictiveForceGenerator(make_estimator("circle"), 10.0, 2000.0, 0.1),
        "model-based": ModelBasedGenerator(path, R, 10.0, 2000.0),
        "force-accommodation": ForceAccommodationGenerator([10.0, 0.0, 0.0], 2000.0),
    }


BAD_MEASUREMENTS: dict[str, tuple[Any, str, tuple[str, ...]]] = {
    # name: (measurement, field, generators that ignore the field)
    "NaN point": (Measurement(0.0, np.array([math.nan, 0, 0]), R), "p_act", ()),
    "point of 2": (Measurement(0.0, np.zeros(2), R), "p_act", ()),
    "string point": (Measurement(0.0, "0 0 0", R), "p_act", ()),
    "complex point": (Measurement(0.0, np.zeros(3, complex), R), "p_act", ()),
    "scaled rotation": (Measurement(0.0, P, 2.0 * R), "rotation_act", ("model-based",)),
    "reflection": (Measurement(0.0, P, -R), "rotation_act", ("model-based",)),
    "NaN rotation": (
        Measurement(0.0, P, np.full((3, 3), math.nan)),
        "rotation_act",
        ("model-based",),
    ),
    "vector rotation": (Measurement(0.0, P, np.ones(3)), "rotation_act", ("model-based",)),
    "NaN time": (
        Measurement(math.nan, P, R),
        "t_s",
        ("auto", "model-based", "force-accommodation"),
    ),
    "not a measurement": (np.zeros(3), "measurement", ()),
    "2-tuple": ((0.0, P), "measurement", ()),
}


@pytest.mark.parametrize("key", list(BAD_MEASUREMENTS))
def test_generators_reject_bad_measurements(key: str) -> None:
    measurement, field, ignored_by = BAD_MEASUREMENTS[key]
    for name, generator in _generators().items():
        generator.target(Measurement(0.0, P, R))
        if name in ignored_by:  # documented: the field is not used by this generator
            target = generator.target(measurement)
            assert np.isfinite(target.p_target).all(), name
            continue
        with pytest.raises(ConfigError) as info:
            generator.target(measurement)
        assert info.value.field == field, name
        _one_line(info.value)


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: PredictiveForceGenerator("circle", 10.0, 2000.0, 0.0), "estimator"),
        (
            lambda: PredictiveForceGenerator(make_estimator("circle"), 10.0, 0.0, 0.0),
            "stiffness_n_per_m",
        ),
        (
            lambda: PredictiveForceGenerator(make_estimator("circle"), math.nan, 1.0, 0.0),
            "target_force_n",
        ),
        (lambda: PredictiveForceGenerator(make_estimator("circle"), 10.0, 1.0, -0.1), "lead_s"),
        (
            lambda: PredictiveForceGenerator(make_estimator("circle"), 10.0, 1.0, 0.0, dt_s=0),
            "dt_s",
        ),
        (lambda: ModelBasedGenerator("slide", R, 10.0, 2000.0), "path"),
        (
            lambda: ModelBasedGenerator(SlidePath(P, T, 0.1), np.ones((3, 3)), 10.0, 2000.0),
            "grasp_rotation0",
        ),
        (lambda: ForceAccommodationGenerator([math.nan, 0, 0], 2000.0), "force_in_world_n"),
        (lambda: ForceAccommodationGenerator([1.0, 0], 2000.0), "force_in_world_n"),
        (lambda: ForceAccommodationGenerator([1.0, 0, 0], -5.0), "stiffness_n_per_m"),
    ],
)
def test_generator_constructors_name_the_bad_argument(make: Any, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        make()
    assert info.value.field == field


@settings(max_examples=100, deadline=None)
@given(
    point=st.tuples(_in_range, _in_range, _in_range),
    rotvec=st.tuples(*[st.floats(-3.0, 3.0)] * 3),
)
def test_the_auto_generator_never_returns_nan(point: tuple, rotvec: tuple) -> None:
    generator = _generators()["auto with lead"]
    rotation = pin.exp3(np.array(rotvec))
    for k in range(3):
        target = generator.target(Measurement(0.001 * k, np.array(point), rotation))
        assert np.isfinite(target.p_target).all()
        assert np.isfinite(target.rotation_target).all()


# -------------------------------------------------- filter, orientation, registry
@pytest.mark.parametrize(
    ("args", "field"),
    [
        ((0.0, 1e-3), "dt_s"),
        ((math.nan, 1e-3), "dt_s"),
        (("0.001", 1e-3), "dt_s"),
        ((1e-3, -1e-3), "measurement_noise_m"),
        ((1e-3, math.inf), "measurement_noise_m"),
        ((1e-3, 1e-3, 0.0), "acceleration_m_per_s2"),
    ],
)
def test_point_filter_constructor(args: tuple, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        PointFilter(*args)
    assert info.value.field == field


@pytest.mark.parametrize("noise_m", [0.0, 1e-3])
@pytest.mark.parametrize("key", ["NaN", "inf", "shape (2,)", "string", "None", "complex array"])
def test_point_filter_update_rejects_bad_points(noise_m: float, key: str) -> None:
    point_filter = PointFilter(1e-3, noise_m)
    point_filter.update(P)
    with pytest.raises(ConfigError) as info:
        point_filter.update(BAD_POINTS[key])
    assert info.value.field == "p_meas"
    assert np.isfinite(point_filter.update(P + 1e-4)).all()  # the state was not poisoned


def test_point_filter_accepts_lists_and_passes_through_when_disabled() -> None:
    assert PointFilter(1e-3, 0.0).update(P) is P
    np.testing.assert_allclose(PointFilter(1e-3, 1e-3).update([0, 0, 1]), [0, 0, 1])


def test_orientation_follower_checks_its_inputs() -> None:
    for kwargs, field in (
        ({"window_s": 0.0}, "window_s"),
        ({"dt_s": math.nan}, "dt_s"),
        ({"stride": 1.5}, "stride"),
        ({"window_s": 1e9}, "window_s"),
    ):
        with pytest.raises(ConfigError) as info:
            OrientationFollower(**kwargs)
        assert info.value.field == field
    follower = OrientationFollower(stride=1)
    follower.update(R)
    with pytest.raises(ConfigError) as info:
        follower.update(2.0 * R)
    assert info.value.field == "rotation_act"
    with pytest.raises(ConfigError) as info:
        follower.predict(R, math.nan)
    assert info.value.field == "lead_s"
    assert np.isfinite(follower.predict(R, 0.1)).all()


@pytest.mark.parametrize("name", ["r2d2", "Panda", "", 5, None])
def test_load_robot_unknown_name_lists_the_valid_ones(name: Any) -> None:
    with pytest.raises(ConfigError) as info:
        load_robot(name)
    assert info.value.field == "robot"
    assert "panda" in info.value.reason


def test_robot_calls_check_the_configuration() -> None:
    robot = load_robot("panda")
    for q in (
        np.zeros(6),
        "abc",
        [True] * 7,
        np.full(7, math.nan),
        np.zeros(7, complex),
        [0, [1], 0],
    ):
        with pytest.raises(ConfigError) as info:
            robot.tool_pose(q)  # type: ignore[arg-type]
        assert info.value.field == "q"
    assert robot.within_limits(robot.q_home.astype(int) * 0 + robot.q_home) is True
    with pytest.raises(ConfigError) as info:
        robot.within_limits(robot.q_home, math.nan)
    assert info.value.field == "tol_rad"
    with pytest.raises(ConfigError) as info:
        load_robot("panda", base_pose=np.eye(4))  # type: ignore[arg-type]
    assert info.value.field == "base_pose"


# ========================================================================= the CLI
def _cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """Exit status and stderr of ``predforce argv`` (argparse errors exit, others return)."""
    from predforce.cli import main

    try:
        status = main(argv)
    except SystemExit as stop:
        status = int(stop.code or 0)
    err = capsys.readouterr().err
    return status, err


def _assert_one_line_error(status: int, err: str, *words: str) -> None:
    assert status == 2, err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err
    for word in words:
        assert word in err, (word, err)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--delay-s", "-1"], ("--delay-s=-1.0", "delay_s")),
        (["--delay-s", "nan"], ("--delay-s=nan", "finite")),
        (["--delay-s", "inf"], ("--delay-s=inf", "finite")),
        (["--delay-s=-inf"], ("--delay-s=-inf", "finite")),  # ("-inf" alone looks like an option)
        (["--delay-s", "-inf"], ("argument --delay-s: expected one argument",)),
        (["--delay-s", "1e400"], ("--delay-s=inf",)),
        (["--delay-s", "one"], ("argument --delay-s", "'one'")),
        (["--duration-s", "abc"], ("argument --duration-s", "'abc'")),
        (["--duration-s", "0"], ("--duration-s=0.0",)),
        (["--duration-s", "nan"], ("--duration-s=nan",)),
        (["--duration-s", "1e-6"], ("--duration-s=1e-06", "dt_s")),
        (["--mode", "telepathy"], ("argument --mode", "'telepathy'")),
        (["--robot", "r2d2"], ("--robot='r2d2'", "panda")),
        (["--seed", "-1"], ("--seed=-1",)),
        (["--seed", "1.5"], ("argument --seed", "'1.5'")),
        (["--noise-m", "nan"], ("--noise-m=nan", "measurement_noise_m")),
        (["--noise-m", "1"], ("--noise-m=1.0",)),
        (["--device-rotation-deg", "inf"], ("--device-rotation-deg=inf",)),
        (["--solver", "cplex"], ("argument --solver", "'cplex'")),
        (["--operator", "robot"], ("argument --operator", "'robot'")),
        (["--placement", "moon"], ("argument --placement", "'moon'")),
        (["--delay-compensation", "maybe"], ("argument --delay-compensation", "'maybe'")),
        (["--port", "0"], ("--port=0",)),
        (["--port", "70000"], ("--port=70000",)),
        (["--port", "http"], ("argument --port", "'http'")),
        (["--host", " "], ("--host=' '",)),
        (["--frobnicate"], ("unrecognized arguments: --frobnicate",)),
        (["no-such-scenario"], ("scenario='no-such-scenario'", "built-ins")),
    ],
)
def test_cli_run_bad_options(
    argv: list[str], words: tuple[str, ...], tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    status, err = _cli(["run", *argv, "--out", str(tmp_path / "out"), "--quiet"], capsys)
    _assert_one_line_error(status, err, *words)
    assert not (tmp_path / "out" / "log.csv").exists()  # nothing ran


def test_cli_bad_files_and_folders(tmp_path: Any, capsys: pytest.CaptureFixture[str]) -> None:
    binary = tmp_path / "scenario.yaml"
    binary.write_bytes(b"\x84\xff\x00garbage")
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    a_dir = tmp_path / "a_dir"
    a_dir.mkdir()
    cases = [
        (["run", str(binary)], ("scenario=", "not a UTF-8 text file")),
        (["run", str(a_dir)], ("scenario=", "no such file")),
        (["run", "--out", str(a_file)], ("--out=", "exists and is not a folder")),
        (["run", "--out", str(a_file / "sub")], ("--out=", "cannot create the folder")),
        (["run", "--html", str(a_dir)], ("--html=", "is a folder")),
        (["run", "--html", str(a_file / "x.html")], ("--html=", "is not a folder")),
        (["replay", str(tmp_path / "missing"), "--html", str(tmp_path / "r.html")], ("run_dir=",)),
        (["replay", str(a_dir), "--html", str(a_dir)], ("--html=", "is a folder")),
        (["sweep", str(tmp_path / "missing.yaml"), "--out", str(a_dir)], ("grid=", "no such file")),
        (["sweep", str(binary), "--out", str(a_dir)], ("grid=", "not a UTF-8 text file")),
        (["sweep", str(binary), "--out", str(a_dir), "--jobs", "0"], ("--jobs=0",)),
        (["sweep", str(binary), "--out", str(a_dir), "--jobs", "x"], ("argument --jobs",)),
        (["sweep", str(binary)], ("the following arguments are required: --out",)),
        (["teleport"], ("invalid choice: 'teleport'",)),
    ]
    for argv, words in cases:
        out = [] if "--out" in argv or argv[0] != "run" else ["--out", str(tmp_path / "o")]
        status, err = _cli([*argv, *out], capsys)
        _assert_one_line_error(status, err, *words)


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root may write anywhere"
)
def test_cli_unwritable_out_folder(tmp_path: Any, capsys: pytest.CaptureFixture[str]) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        status, err = _cli(["run", "--out", str(locked), "--quiet"], capsys)
        _assert_one_line_error(status, err, "--out=", "not writable")
        status, err = _cli(["run", "--out", str(locked / "sub"), "--quiet"], capsys)
        _assert_one_line_error(status, err, "--out=", "cannot create the folder")
    finally:
        locked.chmod(0o700)


def test_cli_bad_value_in_a_scenario_file_names_the_field(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "kink.yaml"
    scenario.write_text(
        "path: {type: polyline, points: [[0.45, -0.1, 0.3], [0.55, -0.1, 0.3], [0.55, 0.0, 0.3]]}\n"
    )
    status, err = _cli(["run", str(scenario), "--out", str(tmp_path / "o")], capsys)
    _assert_one_line_error(status, err, "path.points[1]=[0.55, -0.1, 0.3]", "max_kink_deg")


def test_cli_error_through_the_console_entry_point(tmp_path: Any) -> None:
    import subprocess
    import sys

    completed = subprocess.run(
        [sys.executable, "-m", "predforce.cli", "run", "--delay-s", "nan", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert completed.returncode == 2
    assert completed.stderr == (
        "predforce: error: --delay-s=nan: must be finite (scenario field delay_s)\n"
    )
