"""Tests of robots/paths: geometry, differential consistency, clamping, factory errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from predforce.errors import ConfigError
from predforce.robots.paths import (
    PATH_TYPES,
    CompoundPath,
    ConstraintPath,
    HingePath,
    PolylinePath,
    ScrewPath,
    SlidePath,
    SplinePath,
    path_from_spec,
)

H = 1e-6  # finite-difference step [m]


def _circle_points(radius: float, n: int, sweep: float) -> list[list[float]]:
    return [[radius * math.cos(a), radius * math.sin(a), 0.3] for a in np.linspace(0.0, sweep, n)]


def _make_paths() -> dict[str, ConstraintPath]:
    hinge = HingePath([0.4, 0.0, 0.1], [0.0, 0.3, 1.0], [0.9, 0.2, 0.3], math.radians(120))
    slide = SlidePath([0.3, -0.2, 0.4], [1.0, 2.0, -0.5], 0.35)
    screw = ScrewPath([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.15, 0.0, 0.2], 0.08, -3.0 * math.pi)
    screw0 = ScrewPath([0.1, 0.1, 0.0], [1.0, 0.0, 0.0], [0.5, 0.1, 0.0], 0.2, math.pi)
    poly = PolylinePath([[0, 0, 0], [0.1, 0, 0], [0.1, 0, 0], [0.1, 0.2, 0], [0.3, 0.2, 0.1]])
    rng = np.random.default_rng(3)
    wiggle = np.cumsum(rng.uniform(0.02, 0.08, size=(9, 3)), axis=0)
    spline = SplinePath(wiggle)
    circle_spline = SplinePath(_circle_points(0.5, 40, math.pi))
    compound = CompoundPath([hinge, slide, poly])
    nested = CompoundPath([compound, screw])
    return {
        "hinge": hinge,
        "slide": slide,
        "screw": screw,
        "screw_r0": screw0,
        "polyline": poly,
        "spline": spline,
        "circle_spline": circle_spline,
        "compound": compound,
        "nested": nested,
    }


PATHS = _make_paths()
NAMES = sorted(PATHS)


def _interior_samples(path: ConstraintPath, n: int = 200) -> np.ndarray:
    """Arc lengths away from the ends and from corners (polyline vertices, joins)."""
    rng = np.random.default_rng(7)
    s = rng.uniform(0.0, path.length_m, size=n)
    corners = [0.0, path.length_m, *path.latches_s]
    for p in (path, *getattr(path, "stages", ())):
        if isinstance(p, PolylinePath):
            corners.extend(p.vertices_s)
    if isinstance(path, CompoundPath):
        for k, stage in enumerate(path.stages):
            if isinstance(stage, PolylinePath):
                corners.extend(path.stage_starts_s[k] + stage.vertices_s)
            if isinstance(stage, CompoundPath):
                for j, inner in enumerate(stage.stages):
                    if isinstance(inner, PolylinePath):
                        corners.extend(
                            path.stage_starts_s[k] + stage.stage_starts_s[j] + inner.vertices_s
                        )
    corners_arr = np.array(corners)
    keep = np.min(np.abs(s[:, None] - corners_arr[None, :]), axis=1) > 10 * H
    return s[keep]


@pytest.mark.parametrize("name", NAMES)
def test_length_positive_and_ends(name: str) -> None:
    path = PATHS[name]
    assert path.length_m > 0.0
    np.testing.assert_allclose(path.point(-1.0), path.point(0.0))
    np.testing.assert_allclose(path.point(path.length_m + 5.0), path.point(path.length_m))
    np.testing.assert_allclose(path.tangent(-1.0), path.tangent(0.0))


@pytest.mark.parametrize("name", NAMES)
def test_tangent_unit_and_matches_finite_difference(name: str) -> None:
    path = PATHS[name]
    for s in _interior_samples(path):
        t = path.tangent(s)
        assert t.shape == (3,)
        assert abs(np.linalg.norm(t) - 1.0) < 1e-12
        fd = (path.point(s + H) - path.point(s - H)) / (2 * H)
        np.testing.assert_allclose(fd, t, atol=1e-5)


@pytest.mark.parametrize("name", NAMES)
def test_vectorised_matches_scalar(name: str) -> None:
    path = PATHS[name]
    s = np.concatenate([np.linspace(-0.1, path.length_m + 0.1, 301), list(path.latches_s)])
    P = path.points(s)
    T = path.tangents(s)
    assert P.shape == (s.size, 3) and T.shape == (s.size, 3)
    np.testing.assert_allclose(P, np.array([path.point(x) for x in s]), atol=1e-12)
    np.testing.assert_allclose(T, np.array([path.tangent(x) for x in s]), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(T, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_rotation_orthonormal_and_rate_matches_finite_difference(name: str) -> None:
    path = PATHS[name]
    np.testing.assert_allclose(path.rotation(0.0), np.eye(3), atol=1e-12)
    for s in _interior_samples(path, 40):
        R = path.rotation(s)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert abs(np.linalg.det(R) - 1.0) < 1e-12
        dR = (path.rotation(s + H) - path.rotation(s - H)) / (2 * H)
        W = dR @ R.T  # [w]x
        w_fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(path.angular_rate_per_m(s), w_fd, atol=1e-5)


@pytest.mark.parametrize("name", NAMES)
def test_rigid_transform_carries_the_point(name: str) -> None:
    path = PATHS[name]
    p0 = path.point(0.0)
    for s in np.linspace(0.0, path.length_m, 23):
        R, t = path.rigid_transform(s)
        np.testing.assert_allclose(R @ p0 + t, path.point(s), atol=1e-12)
        np.testing.assert_allclose(R, path.rotation(s), atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=60, deadline=None)
@given(fraction=st.floats(-0.2, 1.2))
def test_point_tangent_rotation_is_the_three_calls_bit_for_bit(name: str, fraction: float) -> None:
    """The plant's one call per cycle gives exactly what the three calls give (the logs
    depend on every bit), at ends, joins and outside [0, L] (clamped) too."""
    path = PATHS[name]
    for s in (fraction * path.length_m, 0.0, path.length_m, *path.latches_s):
        point, tangent, rotation = path.point_tangent_rotation(s)
        assert np.array_equal(point, path.point(s))
        assert np.array_equal(tangent, path.tangent(s))
        assert np.array_equal(rotation, path.rotation(s))
    point[:] = 99.0  # the arrays are the caller's own
    assert not np.array_equal(path.point_tangent_rotation(s)[0], point)


@pytest.mark.parametrize("name", NAMES)
def test_bad_arc_length_raises(name: str) -> None:
    path = PATHS[name]
    with pytest.raises(ConfigError):
        path.point(float("nan"))
    with pytest.raises(ConfigError):
        path.tangent("abc")  # type: ignore[arg-type]
    with pytest.raises(ConfigError):
        path.points(np.array([0.0, np.nan]))
    with pytest.raises(ConfigError):
        path.tangents(np.zeros((2, 2)))


def test_returned_arrays_are_copies() -> None:
    for path in PATHS.values():
        t = path.tangent(0.01)
        t[:] = 0.0
        assert np.linalg.norm(path.tangent(0.01)) == pytest.approx(1.0)
        p = path.points([0.0])
        p[:] = 99.0
        assert not np.allclose(path.point(0.0), 99.0)


# ---------------------------------------------------------------------- specific paths


def test_hinge_right_handed_quarter_turn() -> None:
    path = HingePath([0, 0, 0], [0, 0, 1], [2.0, 0, 0.5], math.pi / 2)
    assert path.length_m == pytest.approx(math.pi)
    assert path.radius_m == pytest.approx(2.0)
    np.testing.assert_allclose(path.point(path.length_m), [0.0, 2.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(path.tangent(0.0), [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(path.angular_rate_per_m(0.3), [0.0, 0.0, 0.5])
    back = HingePath([0, 0, 0], [0, 0, 1], [2.0, 0, 0.5], -math.pi / 2)
    np.testing.assert_allclose(back.point(back.length_m), [0.0, -2.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(back.angular_rate_per_m(0.3), [0.0, 0.0, -0.5])


def test_hinge_validation() -> None:
    with pytest.raises(ConfigError) as err:
        HingePath([0, 0, 0], [0, 0, 1], [0, 0, 0.3], 1.0)
    assert err.value.field == "start_point"
    with pytest.raises(ConfigError) as err:
        HingePath([0, 0, 0], [0, 0, 0], [1, 0, 0], 1.0)
    assert err.value.field == "axis_direction"
    with pytest.raises(ConfigError) as err:
        HingePath([0, 0, 0], [0, 0, 1], [1, 0, 0], 0.0)
    assert err.value.field == "sweep_rad"
    with pytest.raises(ConfigError):
        HingePath([0, 0, 0], [0, 0, 1], [1, 0, 0], 7.0)
    with pytest.raises(ConfigError):
        HingePath([0, 0, np.nan], [0, 0, 1], [1, 0, 0], 1.0)


def test_screw_advance_and_length() -> None:
    path = ScrewPath([0, 0, 0], [0, 0, 1], [0.1, 0, 0], 0.05, 4 * math.pi)
    b = 0.05 / (2 * math.pi)
    assert path.length_m == pytest.approx(math.hypot(0.1, b) * 4 * math.pi)
    np.testing.assert_allclose(path.point(path.length_m), [0.1, 0.0, 0.1], atol=1e-12)
    # a pure screw on the axis: straight motion, grasp turning
    axial = ScrewPath([0, 0, 0], [0, 0, 1], [0, 0, 0], 0.1, math.pi)
    assert axial.length_m == pytest.approx(0.05)
    np.testing.assert_allclose(axial.tangent(0.02), [0, 0, 1], atol=1e-12)
    with pytest.raises(ConfigError):
        ScrewPath([0, 0, 0], [0, 0, 1], [0, 0, 0], 0.0, math.pi)


def test_slide_end_and_constant_rotation() -> None:
    path = SlidePath([1, 2, 3], [0, 0, 2], 0.5)
    np.testing.assert_allclose(path.point(0.5), [1, 2, 3.5])
    np.testing.assert_allclose(path.rotation(0.2), np.eye(3))
    np.testing.assert_allclose(path.angular_rate_per_m(0.2), np.zeros(3))
    with pytest.raises(ConfigError) as err:
        SlidePath([1, 2, 3], [0, 0, 1], 0.0)
    assert err.value.field == "length_m"


def test_polyline_duplicates_vertices_and_corners() -> None:
    path = PATHS["polyline"]
    assert path.vertices.shape == (4, 3)  # the duplicate [0.1, 0, 0] is dropped
    assert path.length_m == pytest.approx(0.1 + 0.2 + math.sqrt(0.05))
    np.testing.assert_allclose(path.tangent(0.1), [0, 1, 0])  # right-continuous at a vertex
    np.testing.assert_allclose(path.tangent(0.0999999), [1, 0, 0])
    last = np.array([0.2, 0.0, 0.1]) / math.sqrt(0.05)
    np.testing.assert_allclose(path.tangent(path.length_m), last)
    for bad in ([[0, 0, 0]], [[1, 1, 1], [1, 1, 1]], []):
        with pytest.raises(ConfigError):
            PolylinePath(bad)
    with pytest.raises(ConfigError) as err:
        PolylinePath([[0, 0, 0], [1, 0, 0], [1, 0]])
    assert err.value.field == "points[2]"
    # tiny steps that add up are compared with the last kept point
    creep = PolylinePath([[0, 0, 0], [0.9e-9, 0, 0], [-0.2e-9, 0, 0], [1, 0, 0]])
    assert creep.vertices.shape == (2, 3)
    # the vectorised input path gives the same as lists
    pts = np.random.default_rng(1).uniform(size=(50, 3))
    np.testing.assert_array_equal(PolylinePath(pts).vertices, PolylinePath(pts.tolist()).vertices)


def test_spline_interpolates_and_approximates_circle() -> None:
    path = PATHS["circle_spline"]
    # the circle's half length, to the accuracy of a natural spline through 40 samples
    assert path.length_m == pytest.approx(0.5 * math.pi, rel=1e-4)
    dense = path.points(np.linspace(0.0, path.length_m, 20001))
    for v in path.vertices:
        assert np.min(np.linalg.norm(dense - v, axis=1)) < 1e-4
    s = np.linspace(0.05, path.length_m - 0.05, 50)
    P = path.points(s)
    radial = np.linalg.norm(P[:, :2], axis=1)
    # natural end conditions cost ~4e-5 m near the ends with 0.04 m spacing
    np.testing.assert_allclose(radial, 0.5, atol=1e-4)
    np.testing.assert_allclose(radial[5:-5], 0.5, atol=1e-5)
    true_t = np.column_stack([-P[:, 1], P[:, 0], np.zeros(len(s))]) / radial[:, None]
    # natural end conditions (zero curvature at the ends) tilt the tangent near the
    # ends by up to ~3e-3; 0.2 m inside it is within 1e-4 of the circle's
    np.testing.assert_allclose(path.tangents(s), true_t, atol=3e-3)
    inner = (s > 0.2) & (s < path.length_m - 0.2)
    np.testing.assert_allclose(path.tangents(s)[inner], true_t[inner], atol=1e-4)
    # arc-length parametrisation: s matches the circle's arc
    ang = np.arctan2(P[:, 1], P[:, 0])
    np.testing.assert_allclose(0.5 * ang, s, atol=1e-4)


def test_spline_through_two_points_is_segment() -> None:
    path = SplinePath([[0, 0, 0], [0.3, 0.4, 0]])
    assert path.length_m == pytest.approx(0.5, rel=1e-12)
    np.testing.assert_allclose(path.point(0.25), [0.15, 0.2, 0.0], atol=1e-12)
    with pytest.raises(ConfigError):
        SplinePath([[0, 0, 0], [0, 0, 0]])


def test_compound_joins_latches_and_rotation() -> None:
    h1 = HingePath([0, 0, 0], [0, 0, 1], [1, 0, 0], math.pi / 2)
    h2 = HingePath([5, 5, 5], [0, 0, 1], [6, 5, 5], math.pi / 2)
    sl = SlidePath([9, 9, 9], [0, 0, 1], 0.2)
    path = CompoundPath([h1, h2, sl])
    L1 = math.pi / 2
    assert path.latches_s == pytest.approx((L1, 2 * L1))
    assert path.length_m == pytest.approx(2 * L1 + 0.2)
    # second stage translated to start at (0, 1, 0): its axis through (-1, 1, 0)
    np.testing.assert_allclose(path.point(L1), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(path.point(2 * L1), [-1, 2, 0], atol=1e-12)
    np.testing.assert_allclose(path.point(path.length_m), [-1, 2, 0.2], atol=1e-12)
    # rotations compose: two quarter turns about z then none
    Rz180 = np.diag([-1.0, -1.0, 1.0])
    np.testing.assert_allclose(path.rotation(path.length_m), Rz180, atol=1e-12)
    np.testing.assert_allclose(path.tangent(2 * L1), [0, 0, 1])  # later stage at the join
    nested = CompoundPath([path, SlidePath([0, 0, 0], [1, 0, 0], 0.1)])
    assert nested.latches_s == pytest.approx((L1, 2 * L1, 2 * L1 + 0.2))
    with pytest.raises(ConfigError):
        CompoundPath([])
    with pytest.raises(ConfigError) as err:
        CompoundPath([h1, "hinge"])  # type: ignore[list-item]
    assert err.value.field == "stages[1]"


# ---------------------------------------------------------------------- hypothesis

finite = st.floats(-2.0, 2.0, allow_nan=False)
vec = st.tuples(finite, finite, finite)


@settings(max_examples=40, deadline=None)
@given(
    axis_point=vec,
    axis_dir=vec,
    start=vec,
    pitch=st.floats(-0.3, 0.3),
    sweep=st.floats(0.1, 12.0),
    sign=st.sampled_from([-1.0, 1.0]),
    frac=st.floats(0.01, 0.99),
)
def test_screw_properties_hypothesis(
    axis_point: tuple[float, float, float],
    axis_dir: tuple[float, float, float],
    start: tuple[float, float, float],
    pitch: float,
    sweep: float,
    sign: float,
    frac: float,
) -> None:
    try:
        path = ScrewPath(axis_point, axis_dir, start, pitch, sign * sweep)
    except ConfigError:
        return  # degenerate axis or zero length: rejected cleanly
    if path.length_m < 1e-3:
        return
    s = frac * path.length_m
    t = path.tangent(s)
    assert abs(np.linalg.norm(t) - 1.0) < 1e-12
    fd = (path.point(s + H) - path.point(s - H)) / (2 * H)
    curvature = path.radius_m / max(path.radius_m**2 + (pitch / (2 * math.pi)) ** 2, 1e-12)
    np.testing.assert_allclose(fd, t, atol=1e-5 + 1e-6 * curvature)
    R, tr = path.rigid_transform(s)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R @ path.point(0.0) + tr, path.point(s), atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 30))
def test_polyline_and_spline_hypothesis(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1.0, 1.0, size=(n, 3))
    poly = PolylinePath(pts)
    assert poly.length_m == pytest.approx(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    np.testing.assert_allclose(poly.point(0.0), pts[0])
    np.testing.assert_allclose(poly.point(poly.length_m), pts[-1], atol=1e-12)
    spline = SplinePath(pts)
    np.testing.assert_allclose(spline.point(0.0), pts[0], atol=1e-12)
    np.testing.assert_allclose(spline.point(spline.length_m), pts[-1], atol=1e-9)
    assert spline.length_m >= poly.length_m * (1.0 - 1e-9)
    s = rng.uniform(0.0, spline.length_m, 50)
    T = spline.tangents(s)
    np.testing.assert_allclose(np.linalg.norm(T, axis=1), 1.0, atol=1e-12)
    # arc-length parametrisation: |dP/ds| = 1
    fd = (spline.points(s + H) - spline.points(s - H)) / (2 * H)
    inside = (s > 2 * H) & (s < spline.length_m - 2 * H)
    np.testing.assert_allclose(np.linalg.norm(fd[inside], axis=1), 1.0, atol=1e-4)


# ---------------------------------------------------------------------- factory

HINGE_SPEC = {
    "type": "hinge",
    "axis_point": [0.5, 0.0, 0.2],
    "axis_direction": [0, 0, 1],
    "start_point": [0.7, 0.0, 0.2],
    "sweep_deg": 90,
}


def test_factory_builds_every_type() -> None:
    specs = {
        "hinge": HINGE_SPEC,
        "slide": {"type": "slide", "start": [0, 0, 0], "direction": [1, 0, 0], "length_m": 0.2},
        "screw": {
            "type": "screw",
            "axis_point": [0, 0, 0],
            "axis_direction": [0, 0, 1],
            "start_point": [0.1, 0, 0],
            "pitch_m_per_rev": 0.05,
            "sweep_rad": 6.0,
        },
        # (a 90 deg corner is a kink the estimator cannot follow: see test_validation.py)
        "polyline": {"type": "polyline", "points": [[0, 0, 0], [0.1, 0, 0], [0.2, 0.05, 0]]},
        "spline": {"type": "spline", "points": [[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0]]},
        "compound": {
            "type": "compound",
            "stages": [HINGE_SPEC, {"type": "polyline", "points": [[0, 0, 0], [0, 0, 1]]}],
        },
    }
    assert set(specs) == set(PATH_TYPES)
    classes = {
        "hinge": HingePath,
        "slide": SlidePath,
        "screw": ScrewPath,
        "polyline": PolylinePath,
        "spline": SplinePath,
        "compound": CompoundPath,
    }
    for kind, spec in specs.items():
        path = path_from_spec(spec)
        assert type(path) is classes[kind]
    rad_spec = {k: v for k, v in HINGE_SPEC.items() if k != "sweep_deg"}
    rad = path_from_spec({**rad_spec, "sweep_rad": math.pi / 2})
    deg = path_from_spec(HINGE_SPEC)
    assert rad.length_m == pytest.approx(deg.length_m)
    np.testing.assert_allclose(rad.point(0.2), deg.point(0.2))


@pytest.mark.parametrize(
    ("spec", "field"),
    [
        ([1, 2], "path"),
        ({"points": [[0, 0, 0], [1, 0, 0]]}, "path.type"),
        ({"type": "circle"}, "path.type"),
        ({"type": 3}, "path.type"),
        ({"type": "polyline"}, "path.points"),
        ({"type": "polyline", "points": [[0, 0, 0], [1, 0, 0]], "colour": 1}, "path.colour"),
        (
            {"type": "polyline", "points": [[0, 0, 0], [1, 0, 0], [1, float("nan"), 0]]},
            "path.points[2]",
        ),
        ({"type": "polyline", "points": [[0, 0, 0], [1, 0]]}, "path.points[1]"),
        ({"type": "polyline", "points": [[0, 0, 0], [1, 0, float("inf")]]}, "path.points[1]"),
        ({"type": "polyline", "points": [[0, 0, 0], ["a", 0, 0]]}, "path.points[1]"),
        ({"type": "polyline", "points": "abc"}, "path.points"),
        ({"type": "polyline", "points": [[0, 0, 0], ["1", 0, 0]]}, "path.points[1]"),
        ({"type": "polyline", "points": [[0, 0, 0], [True, 0, 0]]}, "path.points[1]"),
        ({"type": "polyline", "points": [[0, 0, 0], [None, 0, 0]]}, "path.points[1]"),
        ({"type": "polyline", "points": [[0, 0, 0], [1, 0, 0], 5]}, "path.points[2]"),
        ({"type": "polyline", "points": 5}, "path.points"),
        ({"type": "polyline", "points": None}, "path.points"),
        ({"type": "spline", "points": [[0, 0, 0]]}, "path.points"),
        ({**HINGE_SPEC, "sweep_rad": 1.0}, "path.sweep_deg"),
        ({**HINGE_SPEC, "sweep_deg": 0}, "path.sweep_deg"),
        ({**HINGE_SPEC, "sweep_deg": "90"}, "path.sweep_deg"),
        ({**HINGE_SPEC, "start_point": [0.5, 0.0, 1.0]}, "path.start_point"),
        ({**HINGE_SPEC, "axis_direction": [0, 0]}, "path.axis_direction"),
        (
            {"type": "slide", "start": [0, 0, 0], "direction": [1, 0, 0], "length_m": -1},
            "path.length_m",
        ),
        (
            {"type": "slide", "start": [0, 0, 0], "direction": [0, 0, 0], "length_m": 1},
            "path.direction",
        ),
        ({"type": "compound", "stages": []}, "path.stages"),
        ({"type": "compound", "stages": HINGE_SPEC}, "path.stages"),
        (
            {"type": "compound", "stages": [HINGE_SPEC, {**HINGE_SPEC, "sweep_deg": float("nan")}]},
            "path.stages[1].sweep_deg",
        ),
        (
            {
                "type": "compound",
                "stages": [HINGE_SPEC, {"type": "polyline", "points": [[0, 0, 0], [0, 0]]}],
            },
            "path.stages[1].points[1]",
        ),
    ],
)
def test_factory_errors_name_the_field(spec: object, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        path_from_spec(spec)  # type: ignore[arg-type]
    assert err.value.field == field


def test_factory_unknown_type_lists_valid_types() -> None:
    with pytest.raises(ConfigError) as err:
        path_from_spec({"type": "helix"})
    for name in PATH_TYPES:
        assert name in str(err.value)


def test_factory_custom_field_prefix() -> None:
    with pytest.raises(ConfigError) as err:
        path_from_spec({"type": "polyline", "points": [[0, 0, 0]]}, field="scenario.path")
    assert err.value.field == "scenario.path.points"
