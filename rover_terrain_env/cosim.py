"""The co-simulation coupler: wheel states to the terrain, terrain wrenches to the vehicle.

One meta-step (explicit force-displacement coupling, as Chrono::FSI):

1. read every wheel's pose and velocity from the vehicle (world frame), and estimate its
   linear and angular acceleration as the change of those velocities since the last
   exchange divided by the meta-step, low-passed with the time constant
   ``acceleration_filter_s`` (zero at the first exchange after ``send_states``);
2. advance the terrain ``exchange_interval`` SPH steps of ``terrain.dt``, the wheels moving
   rigidly with the read velocities (position extrapolated linearly, orientation rotated by
   the angular velocity) and their accelerations entering the boundary condition of the
   markers (docs/coupling.md §3.1, docs/terrain.md §8.3), the terrain wrench of each step
   accumulated;
3. hand the mean wrench per wheel (force, torque about the wheel centre; world frame) to the
   vehicle and advance it ``exchange_interval * vehicle_substeps`` steps of
   ``terrain.dt / vehicle_substeps``.

The default (1, 1) is the paper's: one meta-step = one SPH step = one vehicle step.
The coupler knows nothing of rovers: a "vehicle" is anything with ``wheel_states()``,
``set_wheel_wrenches(forces, torques)`` and ``step(n)`` (the rover, the single-wheel carriage).
Time spent in terrain steps, vehicle steps and the exchange itself is measured.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np

from rover_terrain_env.validation import check_int_range, check_range


class Vehicle(Protocol):
    """What the coupler needs from the multibody side (arrays over its k wheels)."""

    def wheel_states(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(pos (k,3) [m], quat (k,4) wxyz, lin_vel (k,3) [m/s], ang_vel (k,3) [rad/s])."""
        ...

    def set_wheel_wrenches(self, forces: np.ndarray, torques: np.ndarray) -> None:
        """World forces (k,3) [N] and torques (k,3) [N m] about each wheel centre."""
        ...

    def step(self, n: int = 1) -> None:
        """Advance n steps of the vehicle's own timestep."""
        ...


@dataclass(frozen=True, kw_only=True)
class CouplingSettings:
    """How often the two sides exchange data.

    Attributes:
        exchange_interval: SPH steps per meta-step (1 = exchange every SPH step, the paper's).
        vehicle_substeps: vehicle steps per SPH step (the vehicle step is dt / substeps).
        acceleration_filter_s: time constant [s] of the first-order low-pass filter on the
            wheel accelerations handed to the terrain; 0.02. Unfiltered (0), the step-to-step
            change of a light wheel's velocity feeds back through the boundary's hydrostatic
            term into the next soil force: an added-mass instability of the explicit
            coupling that launched the rover at 4 cm (docs/coupling.md §3.1).
    """

    exchange_interval: int = 1
    vehicle_substeps: int = 1
    acceleration_filter_s: float = 0.02

    def __post_init__(self) -> None:
        check_int_range("exchange_interval", self.exchange_interval, 1, 1000)
        check_int_range("vehicle_substeps", self.vehicle_substeps, 1, 1000)
        check_range("acceleration_filter_s", self.acceleration_filter_s, 0.0, 10.0, unit="s")


@dataclass
class CouplingTimers:
    """Wall time [s] spent in terrain steps, vehicle steps, and the exchange between them."""

    terrain_s: float = 0.0
    vehicle_s: float = 0.0
    coupling_s: float = 0.0

    def to_dict(self) -> dict[str, float]:
        """``{"terrain_s":.., "vehicle_s":.., "coupling_s":..}``."""
        return asdict(self)


def rotate_quaternion(quat_wxyz: np.ndarray, ang_vel: np.ndarray, duration: float) -> np.ndarray:
    """Orientations ``(k, 4)`` after rotating at the world angular velocities ``(k, 3)``
    [rad/s] for ``duration`` [s] (exact for a constant rate)."""
    angle_vec = ang_vel * duration
    angle = np.linalg.norm(angle_vec, axis=1, keepdims=True)
    half = 0.5 * angle
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = np.where(angle > 0.0, angle_vec / angle, 0.0)
    dw, dv = np.cos(half), np.sin(half) * axis  # (k,1), (k,3)
    w, v = quat_wxyz[:, :1], quat_wxyz[:, 1:]
    out_w = dw * w - np.sum(dv * v, axis=1, keepdims=True)
    out_v = dw * v + w * dv + np.cross(dv, v)
    return np.hstack([out_w, out_v])


class Coupler:
    """Advances a terrain and a vehicle together in meta-steps.

    Args:
        terrain: a ``CRMTerrain`` holding one body per vehicle wheel.
        vehicle: the multibody side (see :class:`Vehicle`), whose timestep must be
            ``terrain.dt / settings.vehicle_substeps``.
        bodies: terrain body id of each vehicle wheel, in the vehicle's wheel order.
        settings: exchange interval and vehicle substeps.
    """

    def __init__(
        self,
        terrain: Any,
        vehicle: Vehicle,
        bodies: Sequence[int],
        settings: CouplingSettings | None = None,
    ) -> None:
        self.terrain = terrain
        self.vehicle = vehicle
        self.bodies = list(bodies)
        self.settings = settings or CouplingSettings()
        self.timers = CouplingTimers()
        self.sph_steps = 0
        self.last_forces = np.zeros((len(self.bodies), 3))
        self.last_torques = np.zeros((len(self.bodies), 3))
        #: wheel velocities (linear, angular; (k, 3) each) read at the last exchange
        self._last_velocities: tuple[np.ndarray, np.ndarray] | None = None
        #: the filtered accelerations handed to the terrain at the last exchange
        self._accelerations = (np.zeros((len(self.bodies), 3)), np.zeros((len(self.bodies), 3)))

    def reset_counters(self) -> None:
        """Zero the timers and the SPH step count (at the start of an episode)."""
        self.timers = CouplingTimers()
        self.sph_steps = 0

    @property
    def meta_step(self) -> float:
        """Simulated time of one meta-step [s]."""
        return float(self.terrain.dt) * self.settings.exchange_interval

    def send_states(self) -> None:
        """Put every wheel body where the vehicle says it is now, at rest in acceleration
        (the next exchange differences the velocities from these)."""
        pos, quat, lin, ang = self.vehicle.wheel_states()
        self._last_velocities = (lin.copy(), ang.copy())
        zero = np.zeros_like(lin)
        self._accelerations = (zero, zero)
        self._send(pos, quat, lin, ang, zero, zero, 0.0)

    def exchange_memory(
        self,
    ) -> tuple[tuple[np.ndarray, np.ndarray] | None, tuple[np.ndarray, ...]]:
        """Copies of what the next exchange builds on: the wheel velocities read at the last
        one and the filtered accelerations (for saving and restoring a running episode)."""
        velocities = self._last_velocities
        saved = None if velocities is None else (velocities[0].copy(), velocities[1].copy())
        return saved, tuple(a.copy() for a in self._accelerations)

    def restore_exchange_memory(
        self, memory: tuple[tuple[np.ndarray, np.ndarray] | None, tuple[np.ndarray, ...]]
    ) -> None:
        """Put back what :meth:`exchange_memory` returned."""
        velocities, accelerations = memory
        self._last_velocities = (
            None if velocities is None else (velocities[0].copy(), velocities[1].copy())
        )
        lin_acc, ang_acc = accelerations
        self._accelerations = (lin_acc.copy(), ang_acc.copy())

    def accelerations(self, lin: np.ndarray, ang: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Linear [m/s^2] and angular [rad/s^2] accelerations ``(k, 3)`` of the wheels: the
        change of their velocities since the last exchange over the meta-step, low-passed
        with the time constant ``settings.acceleration_filter_s``; remembers both."""
        if self._last_velocities is None:
            self._last_velocities = (lin.copy(), ang.copy())
            return self._accelerations
        last_lin, last_ang = self._last_velocities
        tau = self.settings.acceleration_filter_s
        weight = 1.0 if tau <= 0.0 else min(1.0, self.meta_step / tau)
        old_lin, old_ang = self._accelerations
        lin_acc = old_lin + weight * ((lin - last_lin) / self.meta_step - old_lin)
        ang_acc = old_ang + weight * ((ang - last_ang) / self.meta_step - old_ang)
        self._last_velocities = (lin.copy(), ang.copy())
        self._accelerations = (lin_acc, ang_acc)
        return lin_acc, ang_acc

    def _send(
        self,
        pos: np.ndarray,
        quat: np.ndarray,
        lin: np.ndarray,
        ang: np.ndarray,
        lin_acc: np.ndarray,
        ang_acc: np.ndarray,
        lead: float,
    ) -> None:
        if lead > 0.0:
            pos = pos + lin * lead
            quat = rotate_quaternion(quat, ang, lead)
        for i, body in enumerate(self.bodies):
            self.terrain.set_body_state(
                body, pos[i], quat[i], lin[i], ang[i], lin_acc[i], ang_acc[i]
            )

    def advance(self) -> None:
        """One meta-step (see the module docstring). May raise ``TerrainDivergenceError``."""
        clock = time.perf_counter
        t0 = clock()
        terrain_time = 0.0
        interval = self.settings.exchange_interval
        pos, quat, lin, ang = self.vehicle.wheel_states()
        lin_acc, ang_acc = self.accelerations(lin, ang)
        forces = np.zeros((len(self.bodies), 3))
        torques = np.zeros_like(forces)
        dt = float(self.terrain.dt)
        for k in range(interval):
            self._send(pos, quat, lin, ang, lin_acc, ang_acc, k * dt)
            ts = clock()
            self.terrain.step()
            terrain_time += clock() - ts
            for i, body in enumerate(self.bodies):
                force, torque = self.terrain.body_wrench(body)
                forces[i] += force
                torques[i] += torque
        if interval > 1:
            forces /= interval
            torques /= interval
        self.last_forces, self.last_torques = forces, torques
        self.vehicle.set_wheel_wrenches(forces, torques)
        tv = clock()
        self.vehicle.step(interval * self.settings.vehicle_substeps)
        end = clock()
        self.sph_steps += interval
        self.timers.terrain_s += terrain_time
        self.timers.vehicle_s += end - tv
        self.timers.coupling_s += (end - t0) - terrain_time - (end - tv)
