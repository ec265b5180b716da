"""Small CPU setups shared by the terrain tests (coarse spacing, small boxes)."""

from __future__ import annotations

import numpy as np

from rover_terrain_env.terrain import CRMTerrain, Soil, SPHSettings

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
