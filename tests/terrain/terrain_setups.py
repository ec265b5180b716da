"""Small CPU setups shared by the terrain tests (coarse spacing, small boxes)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rover_terrain_env.terrain import CRMTerrain, Soil, SPHSettings
from rover_terrain_env.terrain.particles.arrays import BODY

SPACING = 0.02  # m
BED_LO = (0.0, 0.0, 0.0)
BED_HI = (0.4, 0.4, 0.1)  # 20 x 20 x 5 particles at 2 cm
WALL_TOP = 0.2  # m
SETTLE_TIME = 0.15  # s: ~30 P-wave transits of the bed depth (4 H / c = 0.018 s)
GRAVITY = 9.81


def make_bed(
    spacing: float = SPACING,
    settings: SPHSettings | None = None,
    soil: Soil | None = None,
    hi: tuple[float, float, float] = BED_HI,
) -> CRMTerrain:
    """A soil box [0, hi] in a container with 3-layer BCE floor and walls, on the CPU."""
    terrain = CRMTerrain(soil=soil, spacing=spacing, arch="cpu", settings=settings)
    terrain.add_soil_box(BED_LO, hi)
    terrain.add_container(BED_LO, (hi[0], hi[1], WALL_TOP))
    return terrain


def block_markers(size: tuple[float, float, float], spacing: float) -> np.ndarray:
    """Markers filling a box of ``size`` [m] on a ``spacing`` lattice, centred on the origin."""
    axes = [np.arange(0.5 * spacing, s, spacing) - 0.5 * s for s in size]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    return grid.reshape(-1, 3)


def buried_sphere(
    seed: int, spacing: float = 0.04, settings: SPHSettings | None = None
) -> tuple[CRMTerrain, int]:
    """A 0.8 x 0.4 x 0.16 m bed in a container with a half-buried spherical shell of 300
    random markers (radius 0.1 m, centre (0.4, 0.2, 0.16)), after one step (lists built).
    Returns the terrain and the body id."""
    terrain = CRMTerrain(spacing=spacing, arch="cpu", settings=settings or SPHSettings())
    terrain.add_soil_box((0.0, 0.0, 0.0), (0.8, 0.4, 0.16))
    terrain.add_container((0.0, 0.0, 0.0), (0.8, 0.4, 0.24))
    shell = np.random.default_rng(seed).normal(size=(300, 3))
    shell *= 0.1 / np.linalg.norm(shell, axis=1, keepdims=True)
    body = terrain.add_body(shell)
    terrain.set_body_state(body, (0.4, 0.2, 0.16), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0))
    terrain.step()
    return terrain, body


def rim_markers(radius: float, spacing: float = SPACING) -> np.ndarray:
    """Three layers of markers on a cylinder of outer ``radius`` [m] (axis y, width 0.08 m),
    about ``spacing`` apart, outer layer first."""
    layers = []
    for r in (radius, radius - spacing, radius - 2 * spacing):
        count = round(2 * np.pi * r / spacing)
        angles = np.arange(count) * 2 * np.pi / count
        for y in np.arange(-0.04, 0.041, spacing):
            layers.append(np.stack([r * np.cos(angles), np.full(count, y), r * np.sin(angles)], 1))
    return np.concatenate(layers)


def marker_records_after_a_spin(
    state: object,
    settings: SPHSettings,
    markers: np.ndarray,
    centre: Sequence[float],
    omega: float,
    velocity_points: np.ndarray | None = None,
) -> np.ndarray:
    """The pair records (``k x 16``: position, BCE velocity, BCE stress, ...) of the body
    markers after one step of a body spinning at ``omega`` [rad/s] about +y through
    ``centre`` [m], put into the default bed restored to ``state``."""
    terrain = make_bed(settings=settings)
    body = terrain.add_body(markers, velocity_points)
    terrain.restore(state)
    terrain.set_body_state(body, centre, (1, 0, 0, 0), (0, 0, 0), (0, omega, 0))
    terrain.step()
    work, n = terrain._work, terrain._n_work
    records = work.rec.to_numpy()[:n].astype(np.float64)
    return records[work.typ.to_numpy()[:n] == BODY]
