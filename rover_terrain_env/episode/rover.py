"""One closed-loop episode of the rover on CRM terrain.

:class:`RoverEpisode` owns a terrain, a rover, the scenario's path follower and the metric
accumulators. The terrain (Taichi fields, soil, walls and the four wheel bodies) is built once
and snapshotted; each :meth:`RoverEpisode.reset` restores the snapshot, swaps only the wheel
markers when the design changes, and rebuilds the (cheap) MuJoCo rover. :meth:`advance` runs
co-simulation meta-steps; the driver and the metrics are updated every control period, at
the first meta-step boundary at or past each mark, and the driver's PIDs integrate over the
time actually elapsed since the previous update (docs/scenarios.md §2.3, §8.1).
:meth:`RoverEpisode.save_state` and :meth:`RoverEpisode.restore_state` take a running episode
back to a saved moment; :meth:`RoverEpisode.trajectory` returns its samples so far.

An episode ends with a named status, never an exception (docs/scenarios.md §8.2): "ok" (the
goal reached) and "timeout" (the goal not reached in the time limit) are scored with a finite
J, the timeout's time term at the limit; "diverged" (terrain divergence, non-finite or runaway
vehicle state), "flipped" (chassis tilted past ``FLIP_TILT_RAD``), "stuck" (too little path
progress) and "left_terrain" (a wheel centre off the soil) are failures with J = NaN.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time as wallclock
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from rover_terrain_env.control import DriverCommand, PathFollower, PIDGains
from rover_terrain_env.cosim import Coupler, CouplingSettings, CouplingTimers
from rover_terrain_env.fidelity import resolve_spacing
from rover_terrain_env.inputs import as_pid, as_soil, as_study_wheel, warn_if_unresolved
from rover_terrain_env.metrics import (
    PRUNED_STATUS,
    SCORED_STATUSES,
    EpisodeMetrics,
    ObjectiveConstants,
    ObjectiveWeights,
    composite,
)
from rover_terrain_env.results import EpisodeResult, arch_name
from rover_terrain_env.scenarios import (
    DEFAULT_PRESET,
    PRESETS,
    RoverScenario,
    get_scenario,
    scenario_entry,
    scenario_names,
)
from rover_terrain_env.validation import (
    ParameterError,
    check_choice,
    check_known_keys,
    check_range,
)
from rover_terrain_env.vehicle.markers import MARKER_PLACEMENTS

if TYPE_CHECKING:
    from rover_terrain_env.terrain import CRMTerrain, Soil, SPHSettings, TerrainState
    from rover_terrain_env.vehicle import Rover, WheelDesign
    from rover_terrain_env.vehicle.rover import ChassisState

#: chassis tilt (angle between its z axis and world up) that counts as flipped [rad]
FLIP_TILT_RAD = math.radians(60.0)
#: chassis speed above which the state counts as diverged [m/s] (paper code: v_z > 15)
RUNAWAY_SPEED_MPS = 15.0
#: chassis angular rate above which the state counts as diverged [rad/s] (paper code: 10)
RUNAWAY_RATE_RADPS = 10.0
#: chassis height above the soil above which it counts as diverged [m] (paper code: 0.8)
RUNAWAY_HEIGHT_M = 0.8
#: time after which the runaway checks apply [s] (paper code: 0.3)
RUNAWAY_CHECK_START_S = 0.3
#: gap between the wheel bottoms and the soil at the start [m] (the rover settles during the
#: 0.5 s hold; the paper's code drops it from 0.3 m)
START_GAP_M = 0.005
TRAJECTORY_KEYS = (
    "t",
    "x",
    "y",
    "z",
    "yaw",
    "roll",
    "pitch",
    "speed",
    "lateral_speed",
    "steering",
    "throttle",
    "power",
    "cross_track",
)


#: gravity of the paper's runs, world frame z-up [m/s^2]
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)

#: neighbour lists of rover episodes are reused for up to this many SPH steps (the paper's
#: code: ``num_proximity_search_steps = 10``), with a skin that triggers an earlier rebuild
ROVER_REBUILD_INTERVAL = 10
#: neighbour-list skin [h] of rover episodes (chosen by measurement: docs/terrain.md §14.2)
ROVER_NEIGHBOR_SKIN = 0.3
#: fixed SPH step of rover episodes, dt = ROVER_CFL h / c (c: the fastest elastic wave of the
#: formula set); below the paper's 0.74, which diverges at coarse spacings (docs/terrain.md §9.2,
#: §14.1)
ROVER_CFL = 0.6


def rover_sph_settings(**overrides: Any) -> SPHSettings:
    """The terrain numerics of rover episodes (list reuse, skin and step ratio above);
    ``overrides`` replace further :class:`~rover_terrain_env.terrain.SPHSettings` fields."""
    from rover_terrain_env.terrain import SPHSettings

    return SPHSettings(
        rebuild_interval=ROVER_REBUILD_INTERVAL,
        neighbor_skin=ROVER_NEIGHBOR_SKIN,
        cfl_factor=ROVER_CFL,
        **overrides,
    )


def aligned_time_step(stable_dt: float, control_period: float, exchange_interval: int) -> float:
    """The longest SPH step [s] up to ``stable_dt`` whose coupling exchanges (of
    ``exchange_interval`` steps each) fit a whole number of times into ``control_period`` [s],
    so that every control instant falls exactly on an exchange."""
    exchanges = math.ceil(control_period / (stable_dt * exchange_interval))
    return min(stable_dt, control_period / (exchanges * exchange_interval))


@dataclasses.dataclass(frozen=True)
class EpisodeState:
    """A saved moment of a :class:`RoverEpisode` (:meth:`RoverEpisode.save_state`).

    Attributes:
        wheel, pid, seed, soil, path_overrides: the episode's design, seed, soil and path.
        terrain: the soil state and terrain clock.
        vehicle: the rover's MuJoCo integration state (``mjSTATE_INTEGRATION``: time, qpos,
            qvel, act, warm start, ctrl, applied forces, ...).
        command: the driver command held by the rover; drawbar_load: the drawbar's
            (point in the chassis frame [m], force [N]) or None.
        follower, metrics: copies of the path follower (PID memories) and the metrics.
        time: episode time [s]; status: None while running.
        clock: next control instant [s], last control instant [s] or None, last goal sample.
        progress: path progress at the start and so far [m].
        trajectory: the samples so far (:meth:`RoverEpisode.trajectory`).
        coupler: SPH steps, wall timers, last wheel forces (4, 3) [N] and torques [N m],
            and the exchange memory (``Coupler.exchange_memory``: last wheel velocities and
            filtered accelerations).
        wall_s: wall time of the episode so far [s].
    """

    wheel: WheelDesign
    pid: PIDGains
    seed: int
    soil: Soil
    path_overrides: dict[str, float]
    terrain: TerrainState
    vehicle: np.ndarray
    command: DriverCommand
    drawbar_load: tuple[np.ndarray, np.ndarray] | None
    follower: PathFollower
    metrics: EpisodeMetrics
    time: float
    status: str | None
    clock: tuple[float, float | None, tuple[float, float] | None]
    progress: tuple[float, float]
    trajectory: dict[str, list[float]]
    coupler: tuple[int, CouplingTimers, np.ndarray, np.ndarray, Any]
    wall_s: float


class RoverEpisode:
    """A resettable closed-loop rover episode on CRM terrain.

    Args:
        scenario: a rover scenario of the registry (``scenario_names("rover")``).
        spacing: particle spacing d0 [m] or a fidelity preset name (``FIDELITY_PRESETS``).
        arch: Taichi backend, "auto", "cpu" or "cuda".
        soil: soil parameters (dict or ``Soil``); default the paper's.
        gravity: world gravity [m/s^2].
        max_time: time limit [s]; default the scenario's.
        scenario_overrides: named scenario parameters to change (see the scenario's Params);
            they take precedence over the preset's values.
        objective: "paper" or "code" constants, or an ``ObjectiveConstants``; None: the
            constants of ``preset``.
        coupling: exchange interval and vehicle substeps (raised where the SPH step exceeds
            the rover's longest stable step, ``vehicle.rover.MAX_TIMESTEP_S``).
        sph_settings: terrain ``SPHSettings`` (default: the terrain defaults with neighbour
            lists reused for ``ROVER_REBUILD_INTERVAL`` steps, skin ``ROVER_NEIGHBOR_SKIN``,
            and the step ratio ``ROVER_CFL``).
        control_period: driver and metric period [s]; default the scenario's (10 ms).
        preset: ``"paper"`` or ``"code"`` (``scenarios.PRESETS``): the scenario's path and
            look-ahead and, unless ``objective`` is given, J's constants
            (docs/scenarios.md §1.5).
    """

    def __init__(
        self,
        scenario: str = "sine",
        spacing: float | str = 0.02,
        arch: str = "auto",
        soil: Mapping[str, float] | Soil | None = None,
        gravity: tuple[float, float, float] = DEFAULT_GRAVITY,
        max_time: float | None = None,
        scenario_overrides: Mapping[str, Any] | None = None,
        *,
        objective: str | ObjectiveConstants | None = None,
        coupling: CouplingSettings | None = None,
        sph_settings: SPHSettings | None = None,
        control_period: float | None = None,
        preset: str = DEFAULT_PRESET,
        marker_placement: str = "on_surface",
    ) -> None:
        self.entry = scenario_entry(scenario, choices=scenario_names("rover"))
        self.scenario_name = scenario
        self.spacing = resolve_spacing(spacing)
        self.arch = arch
        self.gravity = tuple(float(g) for g in gravity)
        if len(self.gravity) != 3 or not all(math.isfinite(g) for g in self.gravity):
            raise ParameterError(f"gravity={gravity!r} must be 3 finite numbers [m/s^2]")
        self.max_time = (
            None
            if max_time is None
            else check_range("max_time", max_time, 0.0, 3600.0, lo_open=True, unit="s")
        )
        self.scenario_overrides = dict(scenario_overrides or {})
        self.preset = check_choice("preset", preset, PRESETS)
        self.marker_placement = check_choice(
            "marker_placement", marker_placement, MARKER_PLACEMENTS
        )
        if isinstance(objective, ObjectiveConstants):
            self.objective_preset, self.constants = "custom", objective
        else:
            self.objective_preset = self.preset if objective is None else objective
            self.constants = ObjectiveConstants.preset(self.objective_preset)
        self.coupling = coupling or CouplingSettings()
        if sph_settings is not None and sph_settings.variable_time_step:
            raise ParameterError(
                "sph_settings.variable_time_step=True is not supported in a co-simulation "
                "(the rover steps with a fixed dt); allowed: False"
            )
        self.sph_settings = sph_settings
        self._control_period = (
            None
            if control_period is None
            else check_range("control_period", control_period, 1e-5, 1.0, unit="s")
        )
        self.soil = as_soil(soil)
        self.scenario: RoverScenario = get_scenario(
            scenario, self.scenario_overrides, 0, self.preset
        )
        self._scenario_seed = 0
        self._path_overrides: dict[str, float] = {}
        self.terrain: CRMTerrain | None = None
        self.rover: Rover | None = None
        self.coupler: Coupler | None = None
        self._snapshot: TerrainState | None = None
        self._terrain_soil: Soil | None = None
        self._terrain_wheel: WheelDesign | None = None
        self.status: str | None = None
        self.wheel: WheelDesign | None = None
        self.pid: PIDGains | None = None
        self.resolution_warning: str | None = None
        self.seed = 0

    # ------------------------------------------------------------------ construction
    @property
    def control_period(self) -> float:
        """Driver / metric period [s]."""
        return self._control_period or self.scenario.control_period_s

    @property
    def time_limit(self) -> float:
        """Episode time limit [s]."""
        return self.max_time if self.max_time is not None else self.scenario.max_time_s

    def _start_pose(self) -> tuple[tuple[float, float, float], float]:
        x, y = self.scenario.start_xy
        z = self.scenario.soil_top_z + self.rover.ride_height() + START_GAP_M
        return (x, y, z), self.scenario.start_yaw

    def _build_rover(self, wheel: WheelDesign) -> None:
        from rover_terrain_env.vehicle import Rover

        dt = float(self.terrain.dt) / self.coupling.vehicle_substeps
        self.rover = Rover(wheel=wheel, timestep=dt, ground="none", gravity=self.gravity)

    def _build_terrain(self, wheel: WheelDesign) -> None:
        from rover_terrain_env.terrain import CRMTerrain
        from rover_terrain_env.vehicle import wheel_markers, wheel_velocity_points
        from rover_terrain_env.vehicle.rover import MAX_TIMESTEP_S

        settings = self.sph_settings or rover_sph_settings()
        terrain = CRMTerrain(
            soil=self.soil,
            spacing=self.spacing,
            gravity=self.gravity,
            arch=self.arch,
            settings=settings,
        )
        self.scenario.build_terrain(terrain)
        terrain.shorten_time_step(
            aligned_time_step(terrain.dt, self.control_period, self.coupling.exchange_interval)
        )
        # coarse spacings have long SPH steps: subdivide them for the multibody
        substeps = math.ceil(terrain.dt / MAX_TIMESTEP_S)
        if substeps > self.coupling.vehicle_substeps:
            self.coupling = dataclasses.replace(self.coupling, vehicle_substeps=substeps)
        markers = wheel_markers(wheel, self.spacing, self.marker_placement)
        points = wheel_velocity_points(wheel, self.spacing, self.marker_placement)
        bodies = [terrain.add_body(markers, points) for _ in range(4)]
        size = self.scenario.active_domain_m
        terrain.set_active_domain(size=(size, size, size) if size else None, delay=0.0)
        self.terrain = terrain
        self._build_rover(wheel)
        self.coupler = Coupler(terrain, self.rover, bodies, self.coupling)
        position, yaw = self._start_pose()
        self.rover.reset(position=position, yaw=yaw)
        self.coupler.send_states()
        if self.scenario.settle_time_s > 0.0:
            terrain.settle(self.scenario.settle_time_s)
        self._snapshot = terrain.snapshot()
        self._terrain_soil, self._terrain_wheel = self.soil, wheel

    # ------------------------------------------------------------------ episode API
    def reset(
        self,
        wheel: WheelDesign | Mapping[str, float] | None = None,
        pid: PIDGains | Mapping[str, float] | None = None,
        seed: int = 0,
        soil: Soil | Mapping[str, float] | None = None,
        path_overrides: Mapping[str, float] | None = None,
    ) -> None:
        """Start a new episode with this design.

        Args:
            wheel: ``WheelDesign`` or dict (r_o, w_r, g_r, n_g, alpha_g); must lie in the
                study's bounds. None: the default wheel.
            pid: steering ``PIDGains`` or dict (missing keys from the scenario's default).
            seed: recorded with the result; where the scenario's path is seeded (the
                racetrack) it also picks the path.
            soil: soil parameters for this episode (dict or ``Soil``); None keeps the
                current soil. A new soil rebuilds the terrain; a new wheel only its markers.
            path_overrides: parameters that shape only the reference path for this episode
                (the scenario's ``path_keys``, e.g. the sine ``amplitude``), on top of the
                constructor's ``scenario_overrides``; the terrain is kept.

        Warns with ``ResolutionWarning`` when the spacing does not resolve the wheel
        (docs/scenarios.md §9.1); the result records the same text.
        """
        started = wallclock.perf_counter()
        wheel, _ = self.design_from_options(wheel, None)
        self.resolution_warning = warn_if_unresolved(wheel, self.spacing, self.marker_placement)
        self.seed = int(seed)
        if self.entry.seeded_path and self.seed != self._scenario_seed:
            self.scenario = get_scenario(
                self.scenario_name, self.scenario_overrides, self.seed, self.preset
            )
            self._scenario_seed = self.seed
            self.terrain = None
        path_overrides = dict(path_overrides or {})
        if path_overrides != self._path_overrides:
            allowed = self.entry.path_keys
            check_known_keys("path_overrides", path_overrides, allowed)
            merged = {**self.scenario_overrides, **path_overrides}
            self.scenario = get_scenario(
                self.scenario_name, merged, self._scenario_seed, self.preset
            )
            self._path_overrides = path_overrides
        if soil is not None:
            self.soil = as_soil(soil)
        pid = as_pid(pid, self.scenario.default_pid)
        if self.terrain is None or self.soil != self._terrain_soil:
            self._build_terrain(wheel)
        else:
            from rover_terrain_env.vehicle import wheel_markers, wheel_velocity_points

            self.terrain.restore(self._snapshot)
            if wheel != self._terrain_wheel:
                markers = wheel_markers(wheel, self.spacing, self.marker_placement)
                points = wheel_velocity_points(wheel, self.spacing, self.marker_placement)
                for body in self.coupler.bodies:
                    self.terrain.set_body_markers(body, markers, points)
                self._terrain_wheel = wheel
            if wheel != self.rover.wheel:
                self._build_rover(wheel)
                self.coupler.vehicle = self.rover
        self.wheel, self.pid = wheel, pid
        position, yaw = self._start_pose()
        self.rover.reset(position=position, yaw=yaw)
        self.coupler.send_states()
        self.coupler.reset_counters()
        self.path = self.scenario.path
        self.follower = PathFollower(self.path, pid, self.scenario.follower)
        self.metrics = EpisodeMetrics(
            self.scenario.reference,
            self.scenario.path_length_m,
            self.constants,
            distance=self.scenario.cross_track_distance,
        )
        self.time = 0.0
        self.status = None
        self.command = DriverCommand(0.0, 0.0, 0.0)
        self._next_control = 0.0
        self._last_control: float | None = None
        self._last_goal: tuple[float, float] | None = None
        self._start_progress = self.follower.closest(np.array(position)).arc_length
        self.progress_m = 0.0
        self._trajectory: dict[str, list[float]] = {key: [] for key in TRAJECTORY_KEYS}
        self._drawbar_load: tuple[np.ndarray, np.ndarray] | None = None
        self._wall_s = wallclock.perf_counter() - started

    @property
    def weights(self) -> ObjectiveWeights:
        """The scenario's default objective weights."""
        return self.scenario.weights

    @property
    def steering_command(self) -> float:
        """Steering command in [-1, 1] applied in the current control period."""
        return self.command.steering

    def design_from_options(
        self,
        wheel: WheelDesign | Mapping[str, float] | None = None,
        pid: PIDGains | Mapping[str, float] | None = None,
    ) -> tuple[WheelDesign, PIDGains]:
        """Validated (``WheelDesign``, ``PIDGains``) from designs, dicts (missing keys take the
        defaults) or None; raises ``ParameterError`` naming the bad key and its range (the
        study box's range for a variable given as a number outside it)."""
        return as_study_wheel(wheel), as_pid(pid, self.scenario.default_pid)

    @property
    def done(self) -> bool:
        """True once the episode has ended (goal or failure)."""
        return self.status is not None

    def advance(
        self,
        duration: float,
        steering: float | None = None,
        steering_offset: float = 0.0,
        throttle: float | None = None,
    ) -> None:
        """Simulate ``duration`` seconds (or until the episode ends).

        Args:
            duration: simulated time to advance [s].
            steering: steering command in [-1, 1] replacing the follower's; None: follower.
            steering_offset: added to the steering command (residual), then clamped.
            throttle: throttle in [0, 1] replacing the follower's (brake 0); None: follower.
        """
        if self.rover is None:
            raise ParameterError("call reset() before advance()")
        check_range("duration", duration, 0.0, 3600.0, unit="s")
        if self.done:
            return
        started = wallclock.perf_counter()
        end = self.time + duration
        eps = 1e-9
        from rover_terrain_env.terrain import TerrainDivergenceError

        while self.time < end - eps and not self.done:
            if self.time >= self._next_control - eps:
                self._control_update(steering, steering_offset, throttle)
                self._next_control += self.control_period
                if self.done:
                    break
            try:
                self.coupler.advance()
            except TerrainDivergenceError:
                self.status = "diverged"
            self.time += self.coupler.meta_step
        self._wall_s += wallclock.perf_counter() - started

    # ------------------------------------------------------------------ internals
    def _control_update(
        self, steering: float | None, offset: float, throttle: float | None
    ) -> None:
        chassis = self.rover.chassis_state()
        t = self.time
        if self._check_failure(chassis):
            return
        # the instants fall on meta-step boundaries: the PIDs get the real elapsed time
        dt = self.control_period if self._last_control is None else t - self._last_control
        self._last_control = t
        cmd = self.follower.advance(t, dt, chassis.position, chassis.quat, chassis.forward_speed)
        steer = cmd.steering if steering is None else float(steering)
        steer = min(1.0, max(-1.0, steer + offset))
        thr, brake = (
            (cmd.throttle, cmd.brake)
            if throttle is None
            else (min(1.0, max(0.0, float(throttle))), 0.0)
        )
        self.command = DriverCommand(steer, thr, brake)
        self.rover.set_controls(steering=steer, throttle=thr, brake=brake)
        drawbar = self.scenario.drawbar
        if drawbar is not None:
            point = np.asarray(drawbar.attachment_body)
            force = drawbar.force(t, self.rover.point_to_world(point))
            self.rover.set_external_force(point, force)
            self._drawbar_load = (point, np.asarray(force, dtype=float))
        power = float(self.rover.motor_power())
        self.metrics.add_sample(
            t, chassis.position, (chassis.forward_speed, chassis.lateral_speed), power
        )
        self._record(t, chassis, power)
        self.progress_m = self.follower.closest(chassis.position).arc_length - self._start_progress
        self._check_goal(t, chassis.position)

    def _record(self, t: float, chassis: ChassisState, power: float) -> None:
        values = (
            t,
            chassis.position[0],
            chassis.position[1],
            chassis.position[2],
            chassis.yaw,
            chassis.roll,
            chassis.pitch,
            chassis.forward_speed,
            chassis.lateral_speed,
            self.command.steering,
            self.command.throttle,
            power,
            self.metrics.last_error_m,
        )
        for key, value in zip(TRAJECTORY_KEYS, values, strict=True):
            self._trajectory[key].append(float(value))

    def _check_goal(self, t: float, position: np.ndarray) -> None:
        distance = self.scenario.goal_distance(position)
        if distance <= 0.0:
            finish = t
            if self._last_goal is not None and self._last_goal[1] > 0.0:
                t0, d0 = self._last_goal
                finish = t0 + (t - t0) * d0 / (d0 - distance)
            self.metrics.finish_time_s = finish
            self.status = "ok"
        self._last_goal = (t, distance)

    def _check_failure(self, chassis: ChassisState) -> bool:
        t = self.time
        status = None
        state = np.concatenate([chassis.position, chassis.lin_vel, chassis.ang_vel, chassis.quat])
        height = chassis.position[2] - self.scenario.soil_top_z
        if not np.all(np.isfinite(state)):
            status = "diverged"
        elif _tilt(chassis.quat) > FLIP_TILT_RAD:
            status = "flipped"
        elif t > RUNAWAY_CHECK_START_S and (
            np.linalg.norm(chassis.lin_vel) > RUNAWAY_SPEED_MPS
            or np.max(np.abs(chassis.ang_vel)) > RUNAWAY_RATE_RADPS
            or height > RUNAWAY_HEIGHT_M
        ):
            status = "diverged"
        elif not self.scenario.on_terrain(self.rover.wheel_states()[0][:, :2]):
            status = "left_terrain"
        elif t > self.scenario.stuck_time_s and self.progress_m < self.scenario.stuck_progress_m:
            status = "stuck"
        elif t >= self.time_limit - 1e-9:
            status = "timeout"
        self.status = status
        return status is not None

    def objective_lower_bound(self, weights: ObjectiveWeights | None = None) -> float:
        """A lower bound on this episode's final J from its time so far: w_s r_t(t).

        The goal is reached at ``self.time`` or later (a timeout charges the time limit), so
        the time term can only grow; the error term is never negative, and neither is the
        power term when the motors do net positive work over the run, as they do for a rover
        driving to its goal (docs/scenarios.md §8.3).
        """
        weights = weights or self.scenario.weights
        if weights.w_s <= 0.0:
            return 0.0
        return weights.w_s * self.metrics.terms(self.time)["r_t"]

    def prune(self) -> None:
        """End a running episode with status ``"pruned"`` (J censored: see
        :meth:`objective_lower_bound`); a finished episode keeps its status."""
        if self.status is None:
            self.status = PRUNED_STATUS

    def trajectory(self) -> dict[str, list[float]]:
        """The samples so far, one per control update: a copy of ``{key: [...]}`` for the
        keys of :data:`TRAJECTORY_KEYS` (t [s]; x, y, z [m] of the chassis reference point;
        yaw, roll, pitch [rad]; speed, lateral_speed [m/s]; steering, throttle [1]; power
        [W]; cross_track [m])."""
        return {key: list(values) for key, values in self._trajectory.items()}

    # ------------------------------------------------------------------ state
    def save_state(self) -> EpisodeState:
        """Everything a running episode changes, to go on from here later (:meth:`restore_state`).

        The state holds the design, the soil state (a terrain snapshot), the rover's MuJoCo
        integration state and held inputs, copies of the path follower and the metric
        accumulators, the coupler's counters and the episode clock. Saving changes nothing.
        """
        if self.rover is None:
            raise ParameterError("call reset() before save_state()")
        import mujoco

        rover = self.rover
        kind = mujoco.mjtState.mjSTATE_INTEGRATION
        vehicle = np.empty(mujoco.mj_stateSize(rover.model, kind))
        mujoco.mj_getState(rover.model, rover.data, vehicle, kind)
        shared = self._shared_objects()
        coupler = self.coupler
        return EpisodeState(
            wheel=self.wheel,
            pid=self.pid,
            seed=self.seed,
            soil=self.soil,
            path_overrides=dict(self._path_overrides),
            terrain=self.terrain.snapshot(),
            vehicle=vehicle,
            command=self.command,
            drawbar_load=self._drawbar_load,
            follower=copy.deepcopy(self.follower, dict(shared)),
            metrics=copy.deepcopy(self.metrics, dict(shared)),
            time=self.time,
            status=self.status,
            clock=(self._next_control, self._last_control, self._last_goal),
            progress=(self._start_progress, self.progress_m),
            trajectory=self.trajectory(),
            coupler=(
                coupler.sph_steps,
                dataclasses.replace(coupler.timers),
                coupler.last_forces.copy(),
                coupler.last_torques.copy(),
                coupler.exchange_memory(),
            ),
            wall_s=self._wall_s,
        )

    def restore_state(self, state: EpisodeState) -> None:
        """Go back to a state of :meth:`save_state` (of this episode object).

        When the design, seed, soil or path differ from the current episode's, the episode is
        reset to them first (as ``reset`` would, terrain rebuild included), then the saved
        state is put back. The first SPH step after a restore rebuilds the neighbour lists,
        so stepping on from a restored state repeats itself exactly, and matches the run that
        was saved to float32 rounding (list rebuilds reorder the pair sums).
        """
        import mujoco

        same = (
            self.rover is not None
            and (state.wheel, state.pid, state.seed, state.soil)
            == (self.wheel, self.pid, self.seed, self.soil)
            and state.path_overrides == self._path_overrides
        )
        if not same:
            self.reset(state.wheel, state.pid, state.seed, state.soil, state.path_overrides)
        self.terrain.restore(state.terrain)
        rover = self.rover
        command = state.command
        rover.set_controls(command.steering, command.throttle, command.brake)
        mujoco.mj_setState(
            rover.model, rover.data, state.vehicle, mujoco.mjtState.mjSTATE_INTEGRATION
        )
        rover.set_external_force(*(state.drawbar_load or (np.zeros(3), np.zeros(3))))
        mujoco.mj_step1(rover.model, rover.data)
        self.command = command
        self._drawbar_load = state.drawbar_load
        shared = self._shared_objects()
        self.follower = copy.deepcopy(state.follower, dict(shared))
        self.metrics = copy.deepcopy(state.metrics, dict(shared))
        self.time, self.status = state.time, state.status
        self._next_control, self._last_control, self._last_goal = state.clock
        self._start_progress, self.progress_m = state.progress
        self._trajectory = {key: list(values) for key, values in state.trajectory.items()}
        steps, timers, forces, torques, memory = state.coupler
        coupler = self.coupler
        coupler.sph_steps, coupler.timers = steps, dataclasses.replace(timers)
        coupler.last_forces, coupler.last_torques = forces.copy(), torques.copy()
        coupler.restore_exchange_memory(memory)
        self._wall_s = state.wall_s

    def _shared_objects(self) -> dict[int, Any]:
        """Deep-copy memo that keeps the scenario and its path shared, not copied (they do
        not change during an episode)."""
        return {id(self.scenario): self.scenario, id(self.path): self.path}

    # ------------------------------------------------------------------ results
    def result(
        self, weights: ObjectiveWeights | None = None, record_trajectory: bool = False
    ) -> EpisodeResult:
        """The episode's metrics and objective.

        J is finite for the scored statuses (``metrics.SCORED_STATUSES``): at the goal with the
        interpolated finish time, at a timeout with the time limit as ``time_s`` and in the
        time term; a failure has J = NaN and ``time_s`` the time it ended at
        (docs/scenarios.md §8.2).
        """
        weights = weights or self.scenario.weights
        metrics = self.metrics
        if self.status == "timeout":
            time_s = self.time_limit
        elif metrics.finish_time_s is not None:
            time_s = metrics.finish_time_s
        else:
            time_s = self.time
        terms = metrics.terms(time_s)
        timers = self.coupler.timers.to_dict()
        return EpisodeResult(
            scenario=self.scenario_name,
            spacing=self.spacing,
            wheel=self.wheel.to_dict(),
            pid=self.pid.to_dict(),
            seed=self.seed,
            status=self.status or "running",
            time_s=time_s,
            rms_error_m=metrics.rms_error_m,
            mean_power_w=metrics.mean_power_w,
            side_slip_rms_rad=metrics.side_slip_rms_rad,
            objective=composite(terms, weights) if self.status in SCORED_STATUSES else float("nan"),
            objective_bound=self.objective_lower_bound(weights)
            if self.status == PRUNED_STATUS
            else None,
            objective_terms=terms,
            weights=weights.to_dict(),
            wall_s=self._wall_s,
            sim_steps=self.coupler.sph_steps,
            particles=int(self.terrain.num_soil),
            timing=timers,
            objective_preset=self.objective_preset,
            preset=self.preset,
            resolution_warning=self.resolution_warning,
            formula_set=self.terrain.settings.formula_set,
            terrain_settings=self.terrain.settings.to_dict(),
            marker_placement=self.marker_placement,
            soil=self.soil.to_dict(),
            arch=arch_name(),
            trajectory={k: list(v) for k, v in self._trajectory.items()}
            if record_trajectory
            else None,
        )


def _tilt(quat: np.ndarray) -> float:
    """Angle between the body z axis and world up [rad]."""
    _, x, y, _ = quat
    return math.acos(max(-1.0, min(1.0, 1 - 2 * (x * x + y * y))))
