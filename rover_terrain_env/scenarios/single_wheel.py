"""Single-wheel rig: one wheel on a carriage free to move forward and to sink.

The carriage carries ``mass`` (wheel included) and has two degrees of freedom, x and z; the
wheel spins about its axle (world +y) either at the constant rate ``omega`` (free slip) or, when
``slip`` is given, the carriage speed is prescribed as v = omega r_o (1 - slip) and only z is
free. A slope is made by tilting gravity by ``slope_deg`` about y (uphill = +x). The soil bin
spans x in [0, length], y in [-width/2, width/2], z in [0, depth]. Reported over time: slip
1 - v / (omega r_o), sinkage (initial surface - lowest point of the outer radius), drawbar pull
(the net longitudinal soil force beyond what the slope takes: F_x + m g_x) and the driving
torque -T_y; their means are taken after ``steady_start_s`` (NaN / JSON null when the run
is shorter).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from rover_terrain_env.validation import check_range


@dataclass(frozen=True, kw_only=True)
class SingleWheelParams:
    """Every number of the single-wheel rig (SI units; the slope in degrees)."""

    length: float = 1.2
    width: float = 0.4
    depth: float = 0.12
    wall_height: float = 0.1
    start_x: float = 0.25
    drop_gap: float = 0.005
    mass: float = 1.71
    omega: float = 2.0
    slope_deg: float = 0.0
    slip: float | None = None
    duration_s: float = 3.0
    ramp_s: float = 0.2
    settle_s: float = 0.2
    steady_start_s: float = 1.0
    sample_period_s: float = 0.01
    active_domain_m: float = 0.4
    gravity: float = 9.81

    def check(self) -> None:
        """Raise ParameterError for impossible values."""
        check_range("length", self.length, 0.2, 50.0, unit="m")
        check_range("width", self.width, 0.05, 10.0, unit="m")
        check_range("depth", self.depth, 0.02, 2.0, unit="m")
        check_range("rig.mass", self.mass, 0.0, 1e3, lo_open=True, unit="kg")
        check_range("rig.omega", self.omega, 0.0, 100.0, unit="rad/s")
        check_range("rig.slope_deg", self.slope_deg, -45.0, 45.0, unit="deg")
        if self.slip is not None:
            check_range("rig.slip", self.slip, -1.0, 1.0, hi_open=True)
        check_range("duration_s", self.duration_s, 0.0, 600.0, lo_open=True, unit="s")
        check_range("steady_start_s", self.steady_start_s, 0.0, 600.0, unit="s")
        check_range("sample_period_s", self.sample_period_s, 1e-5, 1.0, unit="s")
        check_range("gravity", self.gravity, 0.0, 100.0, unit="m/s^2")

    def gravity_vector(self) -> tuple[float, float, float]:
        """World gravity [m/s^2] tilted by the slope (a climb toward +x)."""
        angle = math.radians(self.slope_deg)
        return (-self.gravity * math.sin(angle), 0.0, -self.gravity * math.cos(angle))

    def to_dict(self) -> dict[str, object]:
        """The parameters as a JSON-able dict."""
        return dataclasses.asdict(self)


def build(params: SingleWheelParams, seed: int = 0) -> SingleWheelParams:
    """Validate and return the rig parameters (deterministic; ``seed`` is unused)."""
    del seed
    params.check()
    return params
