"""Bezier paths: geometry against closed forms and closest points against brute force."""

import math

import numpy as np
import pytest

from rover_terrain_env.control import BezierPath
from rover_terrain_env.validation import ParameterError


def quarter_circle(radius: float) -> BezierPath:
    """The standard cubic quarter circle: handles (4/3) tan(pi/8) R (``CirclePath``)."""
    k = 4.0 / 3.0 * math.tan(math.pi / 8.0) * radius
    knots = np.array([[radius, 0.0], [0.0, radius]])
    return BezierPath(knots, [[radius, -k], [k, radius]], [[radius, k], [-k, radius]])


def test_straight_path_closest_point_and_length():
    path = BezierPath.straight((0.0, 0.0), (5.0, 0.0))
    assert path.length == pytest.approx(5.0, rel=1e-12)
    near = path.closest_point((2.3, -0.4))
    assert near.point == pytest.approx([2.3, 0.0], abs=1e-9)
    assert near.distance == pytest.approx(0.4, abs=1e-9)
    assert near.arc_length == pytest.approx(2.3, abs=1e-6)


def test_quarter_circle_stays_on_the_circle():
    """The cubic quarter circle deviates radially by at most 2.7e-4 R (known bound), and its
    length is pi R / 2 to the same relative order."""
    radius = 0.8
    path = quarter_circle(radius)
    r = np.linalg.norm(path.sample(200), axis=1)
    assert np.max(np.abs(r - radius)) < 2.8e-4 * radius
    assert path.length == pytest.approx(math.pi * radius / 2, rel=5e-4)
    curvature = path.curvature(50)
    # CCW arc: positive curvature; a cubic arc's curvature swings by about +-2 % around 1/R
    assert np.allclose(curvature, 1.0 / radius, rtol=0.025)


def test_through_waypoints_interpolates_with_c1_tangents():
    x = np.linspace(0.0, 3.0, 13)
    points = np.column_stack([x, 0.2 * np.sin(x)])
    path = BezierPath.through_waypoints(points, handle_length=0.1)
    for i in range(path.num_segments):
        assert path.evaluate(i, 0.0) == pytest.approx(points[i], abs=1e-12)
        assert path.evaluate(i, 1.0) == pytest.approx(points[i + 1], abs=1e-12)
    for i in range(1, path.num_segments):
        left, right = path.derivative(i - 1, 1.0), path.derivative(i, 0.0)
        assert left == pytest.approx(right, abs=1e-12)
        central = points[i + 1] - points[i - 1]
        assert left[0] * central[1] - left[1] * central[0] == pytest.approx(0.0, abs=1e-12)
        assert np.linalg.norm(left) == pytest.approx(0.3, rel=1e-12)  # 3 x handle length


def test_closest_point_matches_brute_force():
    """Random queries near a wavy path: the refined distance equals the minimum over 2e4
    samples per segment to within the brute-force resolution (< 1e-6 m here)."""
    x = np.linspace(0.0, 4.0, 21)
    path = BezierPath.through_waypoints(np.column_stack([x, 0.2 * np.sin(1.6 * x)]), 0.1)
    dense = np.vstack([[path.evaluate(i, t) for t in np.linspace(0, 1, 2001)] for i in range(20)])
    rng = np.random.default_rng(1)
    for query in rng.uniform([0.0, -0.5], [4.0, 0.5], size=(40, 2)):
        brute = np.min(np.linalg.norm(dense - query, axis=1))
        near = path.closest_point(query)
        assert near.distance <= brute + 1e-12
        assert near.distance >= brute - 1e-6
        assert np.linalg.norm(path.evaluate(near.segment, near.t) - query) == pytest.approx(
            near.distance, abs=1e-12
        )


def test_segment_hint_tracks_locally():
    x = np.linspace(0.0, 4.0, 21)
    path = BezierPath.through_waypoints(np.column_stack([x, 0.0 * x]), 0.05)
    near = path.closest_point((2.05, 0.1), segment_hint=10)
    assert near.segment in (9, 10, 11)
    assert near.point == pytest.approx([2.05, 0.0], abs=1e-6)


def test_arc_length_round_trip():
    path = quarter_circle(1.0)
    for s in (0.1, 0.5, 1.2):
        point = path.point_at_arc_length(s)
        assert path.closest_point(point).arc_length == pytest.approx(s, abs=1e-4)
    assert path.point_at_arc_length(-1.0) == pytest.approx([1.0, 0.0])
    assert path.point_at_arc_length([0.0, 10.0]).shape == (2, 2)


def test_bad_waypoints_raise():
    with pytest.raises(ParameterError):
        BezierPath.through_waypoints([[0.0, 0.0]])
    with pytest.raises(ParameterError):
        BezierPath.through_waypoints([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(ParameterError, match="handle_length"):
        BezierPath.through_waypoints([[0.0, 0.0], [1.0, 0.0]], handle_length=0.0)
