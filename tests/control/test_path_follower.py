"""Path follower: sentinel error geometry, start hold and ramp, throttle/brake logic, and a
closed loop on a kinematic bicycle."""

import math

import numpy as np
import pytest

from rover_terrain_env.control import BezierPath, FollowerSettings, PathFollower, PIDGains

STRAIGHT = BezierPath.straight((0.0, 0.0), (10.0, 0.0))
QUAT_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def follower(kp=1.0, kd=0.0, **settings) -> PathFollower:
    cfg = {"zero_duration_s": 0.0, "ramp_duration_s": 0.0, **settings}
    return PathFollower(STRAIGHT, PIDGains(kp=kp, ki=0.0, kd=kd), FollowerSettings(**cfg))


def test_sentinel_error_is_positive_when_the_path_is_to_the_left():
    """Rover 0.1 m right of the line, heading along it: the sentinel's target is 0.1 m to the
    left, so steering = kp * 0.1 (left)."""
    f = follower(kp=5.5)
    cmd = f.advance(1.0, 0.01, np.array([1.0, -0.1, 0.2]), QUAT_IDENTITY, 0.0)
    assert f.sentinel_error == pytest.approx(0.1, abs=1e-9)
    assert f.sentinel == pytest.approx([1.5, -0.1])
    assert cmd.steering == pytest.approx(0.55, abs=1e-9)


def test_heading_error_magnitude_is_lookahead_times_sin_yaw():
    """On the line, yawed +0.1 rad: sentinel at 0.5 (cos, sin)(0.1) -> error -0.5 sin 0.1."""
    f = follower()
    f.advance(1.0, 0.01, np.array([1.0, 0.0, 0.0]), yaw_quat(0.1), 0.0)
    assert f.sentinel_error == pytest.approx(-0.5 * math.sin(0.1), abs=1e-9)
    assert f.heading_error(np.array([1.0, 0.0]), 0.1) == pytest.approx(0.1)
    assert f.cross_track_error(np.array([1.0, 0.3])) == pytest.approx(0.3)
    assert f.cross_track_error(np.array([1.0, -0.3])) == pytest.approx(-0.3)


def test_lookahead_points_in_body_frame():
    f = follower()
    pts = f.lookahead_points(np.array([2.0, 0.0]), math.pi / 2, np.array([0.5, 1.0]))
    # path runs along +x; the rover faces +y, so points ahead on the path lie to its right (-y)
    assert pts == pytest.approx(np.array([[0.0, -0.5], [0.0, -1.0]]), abs=1e-6)


def test_hold_then_ramp():
    f = follower(kp=1.0, zero_duration_s=0.5, ramp_duration_s=2.0, fixed_throttle=0.7)
    pos = np.array([1.0, -0.1, 0.0])
    hold = f.advance(0.3, 0.01, pos, QUAT_IDENTITY, 0.0)
    assert (hold.steering, hold.throttle, hold.brake) == (0.0, 0.0, 0.0)
    assert f.steering_pid.error == 0.0  # controllers not advanced during the hold
    cmd = f.advance(1.5, 0.01, pos, QUAT_IDENTITY, 0.0)
    assert cmd.throttle == pytest.approx(0.7 * 0.5)
    assert cmd.steering == pytest.approx(0.1 * 0.5)


def test_brake_hold_when_braking_is_used():
    f = follower(zero_duration_s=0.5, use_brake=True)
    assert f.advance(0.1, 0.01, np.zeros(3), QUAT_IDENTITY, 0.0).brake == 1.0


def test_speed_logic_throttle_backoff_and_brake():
    """Chrono's rules with Kp-only speed gains 0.1 (u = 0.1 (v* - v)), target 3 m/s."""
    f = follower(speed_gains=PIDGains(kp=0.1, ki=0.0, kd=0.0), use_brake=True)
    pos = np.zeros(3)
    too_fast = f.advance(1.0, 0.01, pos, QUAT_IDENTITY, 3.5)  # u = -0.05, previous throttle 0
    assert (too_fast.throttle, too_fast.brake) == (0.0, pytest.approx(0.05))
    slow = f.advance(1.01, 0.01, pos, QUAT_IDENTITY, 0.0)  # u = 0.3
    assert (slow.throttle, slow.brake) == (pytest.approx(0.3), 0.0)
    backoff = f.advance(1.02, 0.01, pos, QUAT_IDENTITY, 3.5)  # previous throttle 0.3 > 0.2
    assert (backoff.throttle, backoff.brake) == (pytest.approx(0.95), 0.0)
    saturated = f.advance(1.03, 0.01, pos, QUAT_IDENTITY, -20.0)
    assert saturated.throttle == 1.0


def test_brake_is_zeroed_by_default():
    f = follower(speed_gains=PIDGains(kp=0.1, ki=0.0, kd=0.0))
    assert f.advance(1.0, 0.01, np.zeros(3), QUAT_IDENTITY, 5.0).brake == 0.0


def test_closed_loop_bicycle_converges_to_the_line():
    """Kinematic bicycle (wheelbase 0.465 m, max road-wheel angle 0.512 rad, 1 m/s) starting
    0.2 m off the line. Linearised, y'' + a L_a y' + a v y = 0 with a = v kp delta_max / W
    (kp 4: a = 4.4 1/s, poles -1.1 +- 1.8i), so after the 0.5 s ramp the offset decays like
    exp(-1.1 t) to ~3e-4 m at 6 s; 5 mm leaves room for the nonlinear start."""
    wheelbase, max_angle, v, dt = 0.465, 0.512, 1.0, 0.01
    f = PathFollower(
        STRAIGHT,
        PIDGains(kp=4.0, ki=0.0, kd=0.0),
        FollowerSettings(zero_duration_s=0.0, ramp_duration_s=0.5),
    )
    x, y, yaw = 0.5, -0.2, 0.0
    for k in range(1, 601):
        cmd = f.advance(k * dt, dt, np.array([x, y, 0.0]), yaw_quat(yaw), v)
        yaw += v / wheelbase * math.tan(cmd.steering * max_angle) * dt
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
    assert abs(y) < 5e-3
    assert abs(yaw) < 0.02


def test_tracking_state_and_preview_points():
    """Rover 0.2 m left of the line, yawed -0.1 rad: cross-track +0.2, heading -0.1; preview
    points at lookahead + k * 0.25 m ahead on the line, in the (unrotated) body frame."""
    f = follower()
    state = f.tracking_state(np.array([1.0, 0.2]), -0.1)
    assert (state.cross_track_error, state.heading_error) == pytest.approx((0.2, -0.1))
    assert state.arc_length == pytest.approx(1.0, abs=1e-6)
    pts = f.preview_points_body(np.array([1.0, 0.0]), 0.0, 3, 0.25)
    assert pts == pytest.approx(np.array([[0.75, 0.0], [1.0, 0.0], [1.25, 0.0]]), abs=1e-9)
