"""A discrete PID controller with the Chrono path-follower's difference rules.

The derivative is a plain backward difference and the integral the trapezoidal rule, with no
clamping and no anti-windup (``ChPathSteeringControllerPID`` / ``ChSpeedControllerPID``, see
docs/scenarios.md §2.3). The previous error starts at 0 after a reset, so the first
step gets the same derivative kick as in Chrono (the driver's start ramp scales it away).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

from rover_terrain_env.validation import ParameterError, check_known_keys, check_range

#: largest gain accepted anywhere (a sanity bound; the BO's bounds are narrower)
MAX_GAIN = 1.0e3


@dataclass(frozen=True, kw_only=True)
class PIDGains:
    """Proportional, integral and derivative gains of one PID loop.

    The defaults are the paper's steering gains (Kp 5.5, Ki 0, Kd 1). Units follow the loop:
    for steering the error is in m and the output a normalised steering command, so kp is in
    1/m, ki in 1/(m s) and kd in s/m.
    """

    kp: float = 5.5
    ki: float = 0.0
    kd: float = 1.0

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            object.__setattr__(
                self, name, check_range(f"pid.{name}", getattr(self, name), 0.0, MAX_GAIN)
            )

    @classmethod
    def from_dict(cls, values: Mapping[str, float], prefix: str = "pid") -> PIDGains:
        """Build gains from ``{"kp":..,"ki":..,"kd":..}``; missing keys take the defaults."""
        if not isinstance(values, Mapping):
            raise ParameterError(f"{prefix}={values!r} must be a mapping with keys kp, ki, kd")
        check_known_keys(prefix, values, ("kp", "ki", "kd"))
        return cls(**values)

    def to_dict(self) -> dict[str, float]:
        """Return ``{"kp":..,"ki":..,"kd":..}`` (floats)."""
        return {key: float(value) for key, value in asdict(self).items()}


class PID:
    """Discrete PID: ``u = kp e + ki int(e) + kd de/dt``.

    Args:
        gains: the loop's gains.
    """

    def __init__(self, gains: PIDGains) -> None:
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        """Zero the previous error and the integral."""
        self.error = 0.0
        self.integral = 0.0
        self.derivative = 0.0

    def step(self, error: float, dt: float) -> float:
        """Advance by ``dt`` seconds with the new ``error`` and return the (unclamped) output."""
        if dt <= 0.0:
            raise ParameterError(f"dt={dt!r} is out of range; allowed range (0, inf) s")
        self.derivative = (error - self.error) / dt
        self.integral += 0.5 * (error + self.error) * dt
        self.error = error
        g = self.gains
        return g.kp * error + g.ki * self.integral + g.kd * self.derivative
