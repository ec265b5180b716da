"""Granular column collapse on a rigid floor: set-up, run to rest, deposit (docs/validation.md §2).

Two geometries: an axisymmetric column (a cylinder of radius ``COLUMN_RADIUS`` on a square
floor, built on the lattice as slabs one spacing thick) and a quasi-2-D column (length
``COLUMN_LENGTH`` against the back wall of a channel ``CHANNEL_WIDTH`` wide). The column starts
at rest with zero stress (docs/terrain.md §2.1) and is released at t = 0, which stands for the
quick lift of the experiments' gate. The run ends when the kinetic energy has fallen below
``REST_FRACTION`` of its peak after at least ``MIN_TIMES`` sqrt(h_i / g), or at
``MAX_TIMES`` sqrt(h_i / g); Lube et al. (2004) saw the flow stop at about 3 sqrt(h_i / g).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rover_terrain_env.progress import progress_bar
from rover_terrain_env.terrain import CRMTerrain, Soil, SPHSettings
from validation.cases import column_laws
from validation.deposit import Deposit, measure_deposit

COLUMN_RADIUS = 0.08  # r_i of the axisymmetric column [m]
COLUMN_LENGTH = 0.1  # d_i of the quasi-2-D column [m]
CHANNEL_WIDTH = 0.1  # width of the quasi-2-D channel [m]
GRAVITY = 9.81  # [m/s^2]
ROOM = 1.3  # floor reach beyond the column, in units of the law's runout [-]
REST_FRACTION = 0.01  # kinetic energy at rest, fraction of its peak [-]
MIN_TIMES, MAX_TIMES = 4.0, 8.0  # run length bounds in units of sqrt(h_i / g) [-]
SAMPLE_S = 0.01  # interval of the energy and front samples [s]
GEOMETRIES = ("axisymmetric", "quasi-2d")


@dataclass
class Collapse:
    """The outcome of one collapse.

    Attributes:
        geometry: "axisymmetric" or "quasi-2d".
        aspect: a = h_i / r_i (or h_i / d_i) [-].
        initial: r_i (or d_i) [m].
        deposit: final runout and height.
        times, energy, front: samples of time [s], kinetic energy [J] and front [m].
        coordinate, z: final spreading coordinate and height of every particle [m].
        particles: number of soil particles.
    """

    geometry: str
    aspect: float
    initial: float
    deposit: Deposit
    times: np.ndarray
    energy: np.ndarray
    front: np.ndarray
    coordinate: np.ndarray
    z: np.ndarray
    particles: int


def _lattice_up(value: float, spacing: float) -> float:
    return spacing * math.ceil(value / spacing - 1e-9)


def _build_axisymmetric(terrain: CRMTerrain, aspect: float) -> tuple[float, float]:
    """Add the cylinder and its floor; returns (centre coordinate [m], column height [m])."""
    d0, radius = terrain.spacing, COLUMN_RADIUS
    height = aspect * radius
    reach = radius * (1.0 + ROOM * column_laws.axisymmetric_runout(aspect)) + 4.0 * d0
    centre = _lattice_up(reach, d0)
    for i in range(int(2 * centre / d0)):
        x = (i + 0.5) * d0 - centre
        if abs(x) < radius:
            half = math.sqrt(radius**2 - x**2)
            lo = (centre + x - 0.5 * d0, centre - half, 0.0)
            terrain.add_soil_box(lo, (centre + x + 0.5 * d0, centre + half, height))
    terrain.add_container((0.0, 0.0, 0.0), (2 * centre, 2 * centre, 2 * d0))
    return centre, height


def _build_quasi_2d(terrain: CRMTerrain, aspect: float) -> float:
    """Add the column and its channel; returns the column height [m]."""
    d0, length = terrain.spacing, COLUMN_LENGTH
    height = aspect * length
    reach = length * (1.0 + ROOM * column_laws.quasi_2d_runout(aspect)) + 4.0 * d0
    terrain.add_soil_box((0.0, 0.0, 0.0), (length, CHANNEL_WIDTH, _lattice_up(height, d0)))
    channel_top = _lattice_up(height, d0) + 2 * d0
    terrain.add_container((0.0, 0.0, 0.0), (_lattice_up(reach, d0), CHANNEL_WIDTH, channel_top))
    return height


def collapse(
    geometry: str,
    aspect: float,
    spacing: float,
    soil: Soil,
    settings: SPHSettings | None = None,
    progress: bool = False,
) -> Collapse:
    """Release one column and run it to rest.

    Args:
        geometry: one of ``GEOMETRIES``.
        aspect: aspect ratio a [-].
        spacing: particle spacing d0 [m].
        soil: the material.
        settings: numerical settings (None: the defaults, formula set "chrono").
        progress: show a tqdm bar over simulated time.
    """
    terrain = CRMTerrain(soil=soil, spacing=spacing, settings=settings, arch="auto")
    if geometry == "axisymmetric":
        centre, height = _build_axisymmetric(terrain, aspect)
        initial = COLUMN_RADIUS

        def spread(x: np.ndarray) -> np.ndarray:
            return np.hypot(x[:, 0] - centre, x[:, 1] - centre)

    else:
        height = _build_quasi_2d(terrain, aspect)
        initial = COLUMN_LENGTH

        def spread(x: np.ndarray) -> np.ndarray:
            return np.maximum(x[:, 0], 0.0)

    scale = math.sqrt(height / GRAVITY)
    chunk = max(1, round(SAMPLE_S / terrain.dt))
    times, energy, front = [], [], []
    with progress_bar(MAX_TIMES * scale, progress) as bar:
        while terrain.time < MAX_TIMES * scale:
            for _ in range(chunk):
                terrain.step()
            x = terrain.positions()
            times.append(terrain.time)
            energy.append(0.5 * terrain.particle_mass * float((terrain.velocities() ** 2).sum()))
            front.append(measure_deposit(spread(x), x[:, 2], spacing).runout)
            bar.update(round(chunk * terrain.dt, 3))
            if terrain.time > MIN_TIMES * scale and energy[-1] < REST_FRACTION * max(energy):
                break
    x = terrain.positions()
    return Collapse(
        geometry=geometry,
        aspect=aspect,
        initial=initial,
        deposit=measure_deposit(spread(x), x[:, 2], spacing),
        times=np.array(times),
        energy=np.array(energy),
        front=np.array(front),
        coordinate=spread(x),
        z=x[:, 2],
        particles=terrain.num_soil,
    )
