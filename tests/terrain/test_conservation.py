"""Momentum conservation, mirror symmetry and determinism of the SPH update."""

from __future__ import annotations

import dataclasses

import numpy as np
from terrain_setups import BED_HI, SPACING, block_markers, make_bed

from rover_terrain_env.terrain import CRMTerrain


def test_linear_momentum_is_conserved_without_walls_and_gravity():
    """Total momentum of a free soil cube with random velocities stays constant.

    Every pair force (stress, viscosity) is computed from r_ij, v_ij and symmetric sums, so
    the force of j on i is the exact float negative of that of i on j; only rounding of the
    per-particle sums and of v += dt a changes the total. That is a random walk of about
    eps_f32 * |a| dt per particle and step: sqrt(n N) * 6e-8 * 0.1 m/s * m over n = 1000
    particles and N = 150 steps, i.e. ~1e-7 of sum m |v|. The bound 1e-5 of sum m |v| is
    100 times that, while one missing pair term (e.g. skipping j > i) breaks it by O(1).
    """
    terrain = CRMTerrain(spacing=SPACING, gravity=(0, 0, 0), arch="cpu")
    terrain.add_soil_box((0, 0, 0), (0.2, 0.2, 0.2))
    state = terrain.snapshot()
    rng = np.random.default_rng(0)
    drift = np.array([0.2, -0.1, 0.05])
    velocity = (rng.uniform(-0.1, 0.1, size=state.v.shape) + drift).astype(np.float32)
    terrain.restore(dataclasses.replace(state, v=velocity))
    mass = terrain.particle_mass
    start = mass * terrain.velocities().sum(axis=0)
    for _ in range(150):
        terrain.step()
    v = terrain.velocities()
    scale = mass * np.abs(v).sum()
    assert np.abs(v - velocity).max() > 0.01  # the field did evolve
    np.testing.assert_allclose(mass * v.sum(axis=0), start, atol=1e-5 * scale)


def _mirror_index(points: np.ndarray, axis: int, centre: float) -> np.ndarray:
    keys = {tuple(k): i for i, k in enumerate(np.round(points / (0.5 * SPACING)).astype(int))}
    mirrored = points.copy()
    mirrored[:, axis] = 2 * centre - mirrored[:, axis]
    return np.array([keys[tuple(k)] for k in np.round(mirrored / (0.5 * SPACING)).astype(int)])


def test_symmetric_indentation_stays_symmetric():
    """A block pushed into the middle of a bed keeps the mirror symmetry of the setup.

    Mirror particles sum their neighbours in a different order, so they differ by float32
    rounding (~2e-8 m per operation at 0.4 m), which grows only mildly over 200 steps of
    plastic flow: measured ~4e-7 m. Bounds: positions 1e-4 d0 = 2e-6 m, vertical stress
    1e-4 of its largest value. An asymmetric bug (one-sided neighbour search, a wrong
    gradient component, a cell missed at the grid edge) shifts particles by a good part of
    the ~1 cm indentation.
    """
    terrain = make_bed()
    body = terrain.add_body(block_markers((0.08, 0.08, 0.06), SPACING))
    start = terrain.positions()
    mirror_x = _mirror_index(start, 0, 0.5 * BED_HI[0])
    mirror_y = _mirror_index(start, 1, 0.5 * BED_HI[1])
    z = BED_HI[2] + 0.5 * SPACING + 0.03
    for _ in range(200):
        z -= 0.3 * terrain.dt
        terrain.set_body_state(body, (0.2, 0.2, z), (1, 0, 0, 0), (0, 0, -0.3), (0, 0, 0))
        terrain.step()
    x = terrain.positions()
    szz = terrain.stress()[:, 2, 2]
    assert np.abs(x - start).max() > 0.01  # it did deform
    tol = 1e-4 * SPACING
    assert np.abs(x[:, 0] + x[mirror_x, 0] - BED_HI[0]).max() < tol
    assert np.abs(x[:, 1] + x[mirror_y, 1] - BED_HI[1]).max() < tol
    assert np.abs(x[:, 2] - x[mirror_x, 2]).max() < tol
    assert np.abs(szz - szz[mirror_x]).max() < 1e-4 * np.abs(szz).max()
    force, torque = terrain.body_wrench(body)
    assert force[2] > 10.0
    assert np.abs(force[:2]).max() < 1e-3 * force[2]
    assert np.abs(torque).max() < 1e-3 * force[2] * 0.04


def test_same_input_gives_identical_results(settled_bed):
    """Two runs from the same state give bit-identical soil and body wrench: cells are sorted
    by particle index, so every pair sum has a fixed order, and the wrench is reduced per body
    serially in working order (no float atomics)."""
    state, _ = settled_bed
    runs = []
    for _ in range(2):
        terrain = make_bed()
        body = terrain.add_body(block_markers((0.08, 0.08, 0.06), SPACING))
        terrain.restore(state)
        for k in range(20):
            z = BED_HI[2] + 0.02 - 0.2 * k * terrain.dt
            terrain.set_body_state(body, (0.2, 0.2, z), (1, 0, 0, 0), (0.1, 0, -0.2), (0, 1, 0))
            terrain.step()
        runs.append((terrain.positions(), *terrain.body_wrench(body)))
    assert np.abs(runs[0][1]).max() > 1.0  # the block is in contact
    for first, second in zip(runs[0], runs[1], strict=True):
        np.testing.assert_array_equal(first, second)
