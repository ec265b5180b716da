"""Running the single-wheel rig: a 2-DOF carriage coupled to the CRM terrain.

The carriage (its set-up: :mod:`rover_terrain_env.scenarios.single_wheel`; docs/coupling.md)
implements the coupler's vehicle interface for one wheel, integrated with semi-implicit Euler at
the SPH step: m dv/dt = F_soil + m g in x (free-slip mode; prescribed in slip mode) and z; the
wheel spin rate follows omega ramped over ``ramp_s`` after a ``settle_s`` rest under its load.
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from rover_terrain_env.cosim import Coupler
from rover_terrain_env.fidelity import resolve_spacing
from rover_terrain_env.inputs import as_soil, as_wheel, warn_if_unresolved
from rover_terrain_env.progress import progress_bar
from rover_terrain_env.results import EpisodeResult, arch_name
from rover_terrain_env.scenarios import get_scenario
from rover_terrain_env.scenarios.single_wheel import SingleWheelParams
from rover_terrain_env.validation import ParameterError, check_choice, check_range
from rover_terrain_env.vehicle.markers import MARKER_PLACEMENTS

if TYPE_CHECKING:
    from rover_terrain_env.terrain import CRMTerrain, SPHSettings
    from rover_terrain_env.vehicle import WheelDesign

#: keys of the rig's time series
SERIES_KEYS = (
    "t",
    "x",
    "z",
    "speed",
    "omega",
    "slip",
    "sinkage_m",
    "drawbar_n",
    "torque_nm",
    "normal_n",
)


class Carriage:
    """One wheel on a carriage free in x and z (world frame; axle along +y).

    Args:
        params: the rig parameters.
        radius: outer wheel radius r_o [m] (slip and sinkage reference).
        timestep: integration step [s] (the SPH step).
    """

    def __init__(self, params: SingleWheelParams, radius: float, timestep: float) -> None:
        self.params = params
        self.radius = radius
        self.timestep = timestep
        self.gravity = np.array(params.gravity_vector())
        self.time = 0.0
        self.position = np.array([params.start_x, 0.0, params.depth + radius + params.drop_gap])
        self.velocity = np.zeros(3)
        self.angle = 0.0
        self.force = np.zeros(3)
        self.torque = np.zeros(3)

    def spin_rate(self, t: float) -> float:
        """Wheel spin rate about +y at time ``t`` [rad/s] (rest, then linear ramp)."""
        p = self.params
        if t < p.settle_s:
            return 0.0
        ramp = 1.0 if p.ramp_s <= 0.0 else min(1.0, (t - p.settle_s) / p.ramp_s)
        return p.omega * ramp

    def wheel_states(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pose and velocity of the single wheel, each with a leading axis of length 1."""
        half = 0.5 * self.angle
        quat = np.array([[math.cos(half), 0.0, math.sin(half), 0.0]])
        omega = np.array([[0.0, self.spin_rate(self.time), 0.0]])
        return self.position[None].copy(), quat, self.velocity[None].copy(), omega

    def set_wheel_wrenches(self, forces: np.ndarray, torques: np.ndarray) -> None:
        """Soil force (1, 3) [N] and torque (1, 3) [N m] about the wheel centre."""
        self.force = np.asarray(forces, dtype=float)[0].copy()
        self.torque = np.asarray(torques, dtype=float)[0].copy()

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps: semi-implicit Euler of the carriage, prescribed spin."""
        p, dt, mass = self.params, self.timestep, self.params.mass
        for _ in range(n):
            acceleration = self.force / mass + self.gravity
            omega = self.spin_rate(self.time + dt)  # semi-implicit: rates at the new time
            if p.slip is not None or self.time < p.settle_s:
                self.velocity[0] = omega * self.radius * (1.0 - (p.slip or 0.0))
            else:
                self.velocity[0] += acceleration[0] * dt
            self.velocity[2] += acceleration[2] * dt
            self.position += self.velocity * dt
            self.angle += omega * dt
            self.time += dt

    def sample(self) -> dict[str, float]:
        """Current slip, sinkage [m], drawbar pull [N], driving torque [N m], soil normal
        force F_z [N], carriage x, z [m] and speed [m/s], spin rate [rad/s]."""
        omega = self.spin_rate(self.time)
        rolling = omega * self.radius
        return {
            "t": self.time,
            "x": float(self.position[0]),
            "z": float(self.position[2]),
            "speed": float(self.velocity[0]),
            "omega": omega,
            "slip": 1.0 - self.velocity[0] / rolling if rolling > 1e-9 else 0.0,
            "sinkage_m": self.params.depth - (float(self.position[2]) - self.radius),
            "drawbar_n": float(self.force[0] + self.params.mass * self.gravity[0]),
            "torque_nm": float(-self.torque[1]),
            "normal_n": float(self.force[2]),
        }


def run_single_wheel(
    wheel: WheelDesign | Mapping[str, float] | None = None,
    *,
    spacing: float | str = 0.02,
    seed: int = 0,
    soil: Mapping[str, float] | None = None,
    arch: str = "auto",
    overrides: Mapping[str, Any] | None = None,
    max_time: float | None = None,
    progress: bool = False,
    record_trajectory: bool = False,
    sph_settings: SPHSettings | None = None,
    on_sample: Callable[[CRMTerrain, float], None] | None = None,
    bed_settle_s: float = 0.0,
    bed_settle_damping: float = 0.0,
    marker_placement: str = "on_surface",
) -> EpisodeResult:
    """Run the rig with ``wheel`` (any positive geometry) and return its result.

    ``sph_settings`` are the terrain's numerical settings (default: ``SPHSettings()``, the
    default formula set). With ``bed_settle_s`` > 0 [s] the bin settles that long before the
    wheel is set on it, every particle active and velocities damped at
    ``bed_settle_damping`` [1/s] (``CRMTerrain.settle``); by default it falls into its weight
    under the resting wheel (docs/validation.md §3.3). ``on_sample``, if given, is called
    with the terrain and the time [s] at every sample of the series, to read fields the
    result does not keep (the particles' densities and stresses, the forces on the wheel's
    markers). ``marker_placement`` is where the wheel's marker layers sit against its design
    surfaces (``vehicle.MARKER_PLACEMENTS``, docs/vehicle.md §2.3).

    ``overrides`` are :class:`SingleWheelParams` fields (e.g. mass, omega, slope_deg, slip,
    length, width, depth); ``max_time`` replaces ``duration_s``. The result's ``extra`` holds
    the steady means of slip, sinkage_m, drawbar_n, torque_nm and their series. A wheel the
    spacing does not resolve gives a ``ResolutionWarning`` and the result's
    ``resolution_warning`` (docs/scenarios.md §9.1).
    """
    from rover_terrain_env.terrain import CRMTerrain, TerrainDivergenceError
    from rover_terrain_env.vehicle import wheel_markers, wheel_velocity_points

    started = wallclock.perf_counter()
    check_range("bed_settle_s", bed_settle_s, 0.0, 60.0, unit="s")
    check_choice("marker_placement", marker_placement, MARKER_PLACEMENTS)
    check_range("bed_settle_damping", bed_settle_damping, 0.0, 1e6, unit="1/s")
    if bed_settle_damping > 0.0 and bed_settle_s == 0.0:
        raise ParameterError(
            f"bed_settle_damping={bed_settle_damping!r} 1/s without a settle; allowed: 0 when "
            "bed_settle_s = 0"
        )
    spacing = resolve_spacing(spacing)
    values = dict(overrides or {})
    if max_time is not None:
        values["duration_s"] = max_time
    params: SingleWheelParams = get_scenario("single-wheel", values, seed)
    wheel = as_wheel(wheel)
    soil_model = as_soil(soil)
    resolution = warn_if_unresolved(wheel, spacing, marker_placement)
    terrain = CRMTerrain(
        soil=soil_model,
        spacing=spacing,
        gravity=params.gravity_vector(),
        arch=arch,
        settings=sph_settings,
    )
    half = 0.5 * params.width
    terrain.add_soil_box(lo=(0.0, -half, 0.0), hi=(params.length, half, params.depth))
    terrain.add_container(
        lo=(0.0, -half, 0.0), hi=(params.length, half, params.depth + params.wall_height)
    )
    body = terrain.add_body(
        wheel_markers(wheel, spacing, marker_placement),
        wheel_velocity_points(wheel, spacing, marker_placement),
    )
    size = params.active_domain_m
    terrain.set_active_domain(size=(size, size, size) if size else None, delay=0.0)
    if bed_settle_s > 0.0:
        parked = (params.start_x, 0.0, params.depth + params.wall_height + 2.0 * wheel.r_o)
        terrain.set_body_state(body, parked, (1, 0, 0, 0), (0, 0, 0), (0, 0, 0))
        terrain.settle(bed_settle_s, damping=bed_settle_damping)
    carriage = Carriage(params, wheel.r_o, float(terrain.dt))
    coupler = Coupler(terrain, carriage, [body])
    series: dict[str, list[float]] = {key: [] for key in SERIES_KEYS}
    status, next_sample = "ok", 0.0
    x_end = params.length - wheel.r_o - 2 * spacing
    with progress_bar(params.duration_s, progress) as bar:
        while carriage.time < params.duration_s - 1e-9:
            if carriage.time >= next_sample - 1e-9:
                for key, value in carriage.sample().items():
                    series[key].append(value)
                if on_sample is not None:
                    on_sample(terrain, carriage.time)
                next_sample += params.sample_period_s
                bar.update(round(params.sample_period_s, 3))
            try:
                coupler.advance()
            except TerrainDivergenceError:
                status = "diverged"
            if status == "ok" and not np.all(np.isfinite(carriage.position)):
                status = "diverged"
            elif status == "ok" and carriage.position[0] > x_end:
                status = "left_terrain"
            if status != "ok":
                break
    steady = np.asarray(series["t"]) >= params.steady_start_s
    means = {
        key: float(np.mean(np.asarray(series[key])[steady])) if np.any(steady) else float("nan")
        for key in ("slip", "sinkage_m", "drawbar_n", "torque_nm")
    }
    power = np.asarray(series["torque_nm"]) * np.asarray(series["omega"])
    mean_power = float(np.mean(power[steady])) if np.any(steady) else float("nan")
    extra: dict[str, Any] = {**means, "series": series, "rig": params.to_dict()}
    if bed_settle_s > 0.0:
        extra["bed_settle"] = {"s": bed_settle_s, "damping_per_s": bed_settle_damping}
    nan = float("nan")
    return EpisodeResult(
        scenario="single-wheel",
        spacing=spacing,
        wheel=wheel.to_dict(),
        pid={},
        seed=seed,
        status=status,
        time_s=carriage.time,
        rms_error_m=nan,
        mean_power_w=mean_power,
        side_slip_rms_rad=nan,
        objective=nan,
        objective_terms={},
        weights={},
        wall_s=wallclock.perf_counter() - started,
        sim_steps=coupler.sph_steps,
        particles=int(terrain.num_soil),
        timing=coupler.timers.to_dict(),
        objective_preset="none",
        preset="none",
        resolution_warning=resolution,
        formula_set=terrain.settings.formula_set,
        terrain_settings=terrain.settings.to_dict(),
        marker_placement=marker_placement,
        soil=soil_model.to_dict(),
        arch=arch_name(),
        trajectory={key: list(series[key]) for key in ("t", "x", "z")}
        if record_trajectory
        else None,
        extra=extra,
    )
