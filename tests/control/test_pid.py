"""PID loop: the difference rules of Chrono's controllers, checked against closed forms."""

import math

import pytest

from rover_terrain_env.control import PID, PIDGains
from rover_terrain_env.validation import ParameterError


def test_proportional_output_is_kp_times_error():
    pid = PID(PIDGains(kp=2.5, ki=0.0, kd=0.0))
    assert pid.step(0.4, 0.01) == pytest.approx(1.0, rel=1e-12)


def test_integral_is_trapezoidal_from_a_zero_previous_error():
    """Constant error e for n steps: the first trapezoid averages e with the reset value 0, so
    the integral is e dt (n - 1/2) exactly."""
    pid = PID(PIDGains(kp=0.0, ki=1.0, kd=0.0))
    e, dt, n = 0.3, 0.02, 50
    out = [pid.step(e, dt) for _ in range(n)][-1]
    assert out == pytest.approx(e * dt * (n - 0.5), rel=1e-12)


def test_derivative_is_backward_difference():
    """A ramp error a t has derivative a from the second step on (first step: kick from 0)."""
    pid = PID(PIDGains(kp=0.0, ki=0.0, kd=1.0))
    a, dt = 1.7, 0.01
    first = pid.step(a * dt, dt)
    assert first == pytest.approx(a, rel=1e-12)  # (a dt - 0) / dt
    for k in range(2, 6):
        assert pid.step(a * k * dt, dt) == pytest.approx(a, rel=1e-9)


def test_p_control_of_an_integrator_decays_geometrically():
    """Plant x' = u with u = kp (1 - x), explicit Euler: error_n = (1 - kp dt)^n exactly."""
    kp, dt, n = 4.0, 0.01, 100
    pid, x = PID(PIDGains(kp=kp, ki=0.0, kd=0.0)), 0.0
    for _ in range(n):
        x += pid.step(1.0 - x, dt) * dt
    assert 1.0 - x == pytest.approx((1.0 - kp * dt) ** n, rel=1e-9)


def test_pi_control_removes_a_constant_disturbance():
    """x' = u - d: P alone leaves error d / kp; PI drives it to zero (within 1e-3 after 20 s
    with kp 2, ki 1, a critically damped pair of poles at -1)."""
    dt, d = 0.001, 0.5
    pid, x = PID(PIDGains(kp=2.0, ki=1.0, kd=0.0)), 0.0
    for _ in range(20000):
        x += (pid.step(1.0 - x, dt) - d) * dt
    assert abs(1.0 - x) < 1e-3
    assert math.isfinite(pid.integral)


def test_reset_clears_state():
    pid = PID(PIDGains(kp=1.0, ki=1.0, kd=1.0))
    pid.step(1.0, 0.1)
    pid.reset()
    assert (pid.error, pid.integral) == (0.0, 0.0)


def test_gains_validation_and_dicts():
    assert PIDGains() == PIDGains(kp=5.5, ki=0.0, kd=1.0)
    gains = PIDGains.from_dict({"kp": 3, "kd": 0.5})
    assert gains.to_dict() == {"kp": 3.0, "ki": 0.0, "kd": 0.5}
    with pytest.raises(ParameterError, match=r"pid\.kp"):
        PIDGains(kp=-1.0)
    with pytest.raises(ParameterError, match="kq"):
        PIDGains.from_dict({"kq": 1.0})
    with pytest.raises(ParameterError, match=r"pid\.kp='5' is a string"):
        PIDGains.from_dict({"kp": "5"})
    with pytest.raises(ParameterError, match=r"pid\.kd=True is a boolean"):
        PIDGains.from_dict({"kd": True})
    with pytest.raises(ParameterError, match="dt"):
        PID(PIDGains()).step(1.0, 0.0)
