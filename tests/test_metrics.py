"""Metrics and objective on synthetic trajectories with answers known in closed form."""

import math

import numpy as np
import pytest

from rover_terrain_env.metrics import (
    OBJECTIVE_PRESETS,
    EpisodeMetrics,
    ObjectiveConstants,
    ObjectiveWeights,
    composite,
    polyline_distance,
    polyline_length,
)
from rover_terrain_env.validation import ParameterError

LINE = np.array([[0.0, 0.0], [4.0, 0.0]])


def test_polyline_distance_segments_and_corners():
    corner = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    pts = np.array([[0.5, 0.2], [1.3, 0.5], [2.0, -1.0], [-3.0, 4.0]])
    expected = [0.2, 0.3, math.sqrt(2.0), 5.0]
    assert polyline_distance(pts, corner) == pytest.approx(expected, abs=1e-12)
    assert polyline_length(corner) == pytest.approx(2.0)


def test_rms_cross_track_of_a_sine_wobble():
    """y = A sin(2 pi x / lambda) sampled uniformly over whole periods: RMS = A / sqrt(2);
    samples before the 0.5 s start are ignored (they sit 1 m off the line)."""
    metrics = EpisodeMetrics(LINE)
    amplitude, n = 0.03, 400
    for k in range(50):
        metrics.add_sample(0.01 * k, (1.0, 1.0), (1.0, 0.0), 0.0)
    for k in range(n):
        x = 4.0 * k / n
        metrics.add_sample(
            0.5 + 0.01 * k, (x, amplitude * math.sin(2 * math.pi * 4 * k / n)), (1.0, 0.0), 0.0
        )
    assert metrics.rms_error_m == pytest.approx(amplitude / math.sqrt(2), rel=1e-9)


def test_mean_power_counts_only_after_the_transient():
    """100 W before 0.5 s, 12 W after: the mean is 12 W."""
    metrics = EpisodeMetrics(LINE)
    for k in range(200):
        t = 0.01 * k
        metrics.add_sample(t, (0.0, 0.0), (1.0, 0.0), 100.0 if t < 0.5 else 12.0)
    assert metrics.mean_power_w == pytest.approx(12.0)


def test_side_slip_rms_skips_slow_samples():
    """Constant body velocity (1, tan 0.1): beta = 0.1 rad; samples under 0.1 m/s are skipped."""
    metrics = EpisodeMetrics(LINE)
    for k in range(10):
        metrics.add_sample(0.01 * k, (0.0, 0.0), (0.01, 0.05), 0.0)  # slow: atan2 would be 1.37
    for k in range(10, 100):
        metrics.add_sample(0.01 * k, (0.0, 0.0), (1.0, math.tan(0.1)), 0.0)
    assert metrics.side_slip_rms_rad == pytest.approx(0.1, rel=1e-12)


def test_objective_presets_on_known_values():
    """t = 2 s, L = 3.5 m, e = 0.01 m, P = 20 W. Paper: r_t = 10 * 2 / (3.5 / 5) = 28.571,
    e_n = 10, p_n = 10. Code: r_t = 10 * 1.5 / (3.5 / 3) = 12.857, e_n = 3.333, p_n = 2."""
    paper = ObjectiveConstants.preset("paper").terms(2.0, 3.5, 0.01, 20.0)
    assert paper == pytest.approx({"r_t": 200 / 7, "e_n": 10.0, "p_n": 10.0})
    code = OBJECTIVE_PRESETS["code"].terms(2.0, 3.5, 0.01, 20.0)
    assert code == pytest.approx({"r_t": 90 / 7, "e_n": 10 / 3, "p_n": 2.0})
    weights = ObjectiveWeights()
    assert composite(paper, weights) == pytest.approx(0.4 * 200 / 7 + 0.2 * 10 + 0.4 * 10)
    pull_only = ObjectiveWeights(w_s=1.0, w_t=0.0, w_p=0.0)
    assert composite({"r_t": 3.0, "e_n": float("nan"), "p_n": float("nan")}, pull_only) == 3.0
    with pytest.raises(ParameterError, match="objective preset"):
        ObjectiveConstants.preset("bogus")


def test_running_objective_reaches_the_final_value():
    """objective_so_far is 0 before any sample and equals J from the final metrics at the end;
    its per-sample increments therefore sum to J."""
    metrics = EpisodeMetrics(LINE, constants=ObjectiveConstants())
    weights = ObjectiveWeights()
    assert metrics.objective_so_far(weights) == 0.0
    previous, total = 0.0, 0.0
    for k in range(1, 301):
        t = 0.01 * k
        metrics.add_sample(t, (t, 0.02), (1.0, 0.0), 15.0)
        now = metrics.objective_so_far(weights)
        total += now - previous
        previous = now
    expected = ObjectiveConstants().terms(3.0, 4.0, 0.02, 15.0)
    assert total == pytest.approx(composite(expected, weights), rel=1e-12)
    metrics.finish_time_s = 2.5
    assert metrics.terms()["r_t"] == pytest.approx(10 * 2.5 / (4.0 / 5.0))


def test_weights_validation():
    assert ObjectiveWeights.from_dict({"w_s": 0.5, "w_t": 0.0, "w_p": 0.5}).to_dict()["w_p"] == 0.5
    with pytest.raises(ParameterError, match="must equal 1"):
        ObjectiveWeights(w_s=0.5, w_t=0.5, w_p=0.5)
    with pytest.raises(ParameterError, match=r"weights\.w_t"):
        ObjectiveWeights(w_s=1.0, w_t=-0.2, w_p=0.2)


def test_weighted_terms_sum_to_the_running_objective():
    """The env's reward terms: w_s r_t + w_t e_n + w_p p_n add up to objective_so_far exactly,
    and a term with zero weight is exactly 0."""
    metrics = EpisodeMetrics(LINE)
    weights = ObjectiveWeights(w_s=0.5, w_t=0.0, w_p=0.5)
    assert metrics.objective_terms_so_far(weights).tolist() == [0.0, 0.0, 0.0]
    for k in range(1, 120):
        metrics.add_sample(0.01 * k, (0.01 * k, 0.01), (1.0, 0.0), 30.0)
    terms = metrics.objective_terms_so_far(weights)
    assert terms[1] == 0.0
    assert terms.sum() == pytest.approx(metrics.objective_so_far(weights), rel=1e-15)
