"""Builders, outputs, snapshots and divergence detection of CRMTerrain."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from terrain_setups import BED_HI, SPACING, make_bed

from rover_terrain_env.terrain import CRMTerrain, TerrainDivergenceError
from rover_terrain_env.validation import ParameterError


def test_builders_place_particles_on_the_lattice():
    """A soil box [0, 0.4] x [0, 0.4] x [0, 0.1] at 2 cm holds 20 x 20 x 5 particles; the
    container adds 3 layers around it; overlapping soil is not duplicated."""
    terrain = make_bed()
    terrain.add_soil_box((0.0, 0.0, 0.0), (0.2, 0.2, 0.1))  # already filled: no new particles
    assert terrain.num_soil == 20 * 20 * 5
    walls = terrain.boundary_positions()
    floor = walls[walls[:, 2] < 0]
    assert len(floor) == 26 * 26 * 3
    assert np.isclose(walls[:, 2].min(), -2.5 * SPACING)
    x = terrain.positions()
    assert np.allclose(x.min(axis=0), 0.5 * SPACING)
    assert np.allclose(x.max(axis=0), np.array(BED_HI) - 0.5 * SPACING)


def test_corridor_follows_the_centerline():
    """Soil lies within width/2 of the polyline, walls just outside, floor below z = 0."""
    terrain = CRMTerrain(spacing=SPACING, arch="cpu")
    line = np.array([[0.0, 0.0], [0.6, 0.0], [0.6, 0.6]])
    n = terrain.add_corridor(line, width=0.2, depth=0.06)
    x = terrain.positions()
    assert n == len(x) > 0
    dist = np.minimum(
        np.where(x[:, 0] <= 0.6, np.abs(x[:, 1]), np.hypot(x[:, 0] - 0.6, x[:, 1])),
        np.where(x[:, 1] >= 0.0, np.abs(x[:, 0] - 0.6), np.inf),
    )
    assert dist.max() <= 0.1 + 1e-9
    assert x[:, 2].min() > 0 and x[:, 2].max() < 0.06
    walls = terrain.boundary_positions()
    assert walls[:, 2].min() < 0


def test_snapshot_restore_and_outputs(settled_bed, tmp_path):
    """restore() puts the soil back exactly; heightmap, VTK and PLY describe the same soil."""
    state, _ = settled_bed
    terrain = make_bed()
    terrain.restore(state)
    np.testing.assert_array_equal(terrain.positions(), state.x.astype(np.float64))
    for _ in range(3):
        terrain.step()
    assert not np.array_equal(terrain.positions(), state.x.astype(np.float64))
    terrain.restore(state)
    np.testing.assert_array_equal(terrain.positions(), state.x.astype(np.float64))
    assert terrain.time == state.time
    heights, x_edges, y_edges = terrain.heightmap()
    assert heights.shape == (len(x_edges) - 1, len(y_edges) - 1) == (20, 20)
    assert np.nanmean(heights) == pytest.approx(BED_HI[2], abs=0.5 * SPACING)
    vtk = terrain.export_vtk(tmp_path / "soil.vtk")
    ply = terrain.export_ply(tmp_path / "soil.ply")
    total = terrain.num_soil + terrain.num_boundary
    assert f"POINTS {total} float".encode() in vtk.read_bytes()[:200]
    assert f"element vertex {total}".encode() in ply.read_bytes()[:200]
    with pytest.raises(ValueError, match="soil particles"):
        terrain.restore(dataclasses.replace(state, x=state.x[:10]))


@pytest.mark.parametrize(
    ("corrupt", "message"),
    [
        ("nan", "non-finite"),
        ("fast", "faster than"),
        ("escape", "left the domain"),
    ],
)
def test_divergence_is_reported_with_what_and_where(settled_bed, corrupt, message):
    """NaN velocity, a particle at 10 c_s, or 5 % of the soil 1 m below the floor raise
    TerrainDivergenceError naming the problem and a particle position."""
    state, _ = settled_bed
    terrain = make_bed()
    v = state.v.copy()
    x = state.x.copy()
    if corrupt == "nan":
        v[7] = np.nan
    elif corrupt == "fast":
        v[7] = (220.0, 0.0, 0.0)
    else:
        x[: len(x) // 20, 2] -= 1.0
    terrain.restore(dataclasses.replace(state, v=v, x=x))
    with pytest.raises(TerrainDivergenceError, match=message) as info:
        for _ in range(3):
            terrain.step()
    assert "particle" in str(info.value) and " m" in str(info.value)


def test_time_step_rules(settled_bed):
    """Fixed rule dt = 0.4 h / c, c the fastest elastic wave; an explicit time_step
    overrides it. The variable rule (Chrono HEAD) min(fixed, 0.3 min_i min(h / (c + max_j
    |h mu_ij|), sqrt(h / |a_i|))) on a bed at rest is set by the wave speed (|h mu_ij| ~
    h |v| / d0 << c and sqrt(h/g) = 0.05 s >> h / c), so it is 0.3 / 0.4 = 0.75 of the fixed
    step within 5 %."""
    from rover_terrain_env.terrain import SPHSettings

    state, _ = settled_bed
    fixed = make_bed()
    h = 1.2 * SPACING
    assert fixed.dt == pytest.approx(0.4 * h / fixed.soil.wave_speed(fixed.settings.bulk_rate))
    assert make_bed(settings=SPHSettings(time_step=1e-4)).dt == 1e-4
    terrain = make_bed(settings=SPHSettings(variable_time_step=True))
    terrain.restore(state)
    steps = []
    for _ in range(10):
        terrain.step()
        steps.append(terrain.dt)
    assert all(0.0 < dt <= fixed.dt for dt in steps)
    assert np.allclose(steps, 0.75 * fixed.dt, rtol=0.05)
    assert np.abs(terrain.velocities()).max() < 0.05


def test_the_time_step_can_be_shortened_never_lengthened():
    terrain = CRMTerrain(spacing=SPACING, arch="cpu")
    stable = terrain.dt
    terrain.shorten_time_step(0.9 * stable)
    assert terrain.dt == pytest.approx(0.9 * stable)
    with pytest.raises(ParameterError, match="dt"):
        terrain.shorten_time_step(stable)
