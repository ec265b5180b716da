"""A bed settled from zero stress: lithostatic stress, rest, and a resting block's balance."""

from __future__ import annotations

import numpy as np
import pytest
from terrain_setups import BED_HI, GRAVITY, SPACING, block_markers, make_bed

RHO = 1700.0
SOUND_SPEED = 22.14  # m/s, default soil


def test_lithostatic_stress_after_settling(settled_bed):
    """Vertical stress of the settled bed is rho g depth, and particles are nearly at rest.

    Tolerances:
    * speed: a bed released with zero stress is loaded impulsively by its weight; the
      largest velocity of that elastic wave is v0 = sigma/(rho c) = g H / c = 0.044 m/s for
      H = 0.1 m. After SETTLE_TIME the artificial viscosity must have removed at least half of
      it: max |v| < 0.5 g H / c.
    * stress: per layer, mean sigma_zz of the particles at least 0.1 m from the side walls
      within 15 % of -rho g (H - z). Two effects are allowed: the remaining ringing (stress
      amplitude rho c v <= rho g H / 2 at the floor, but averaged over 100 particles of a layer
      and measured a quarter period after the damping, it is ~5 %), and the shear the no-slip
      walls take from the weight (Janssen effect; ~5 % for a 0.4 m wide, 0.1 m deep bin with
      K ~ 0.8). A missing gravity term, a wrong mass or a sign error in the Adami stress
      extrapolation (floor pressure off by 2 rho g d0 ~ 700 Pa) breaks this by > 20 %.
      The top layer is left out: it carries only half a layer of weight (167 Pa), so the
      particle-scale noise of the free surface is comparable to its stress.
    """
    state, _ = settled_bed
    depth = BED_HI[2]
    assert np.abs(state.v).max() < 0.5 * GRAVITY * depth / SOUND_SPEED
    x = state.x.astype(np.float64)
    sigma_zz = state.sig[:, 2].astype(np.float64)
    interior = np.all(np.abs(x[:, :2] - 0.2) < 0.1, axis=1)
    for layer in range(round(depth / SPACING) - 1):
        z = (layer + 0.5) * SPACING
        near = interior & (np.abs(x[:, 2] - z) < 0.25 * SPACING)
        assert near.sum() > 50
        expected = -RHO * GRAVITY * (depth - z)
        assert sigma_zz[near].mean() == pytest.approx(expected, rel=0.15), f"layer z={z:.3f}"


def test_block_reaches_vertical_force_balance(settled_bed):
    """A free 3 kg block put on the bed comes to rest where the soil carries its weight.

    The block (0.12 x 0.12 x 0.06 m of markers) moves only vertically under gravity and the
    soil force, integrated with semi-implicit Euler at the terrain step. After 0.2 s the
    mean vertical force over the last 0.1 s must equal M g within 3 %: the block-soil
    oscillation (stiffness ~ E A / H ~ 1.4e5 N/m, period ~ 0.03 s) is averaged over > 3
    periods, leaving < 1 % of its measured ~3 % amplitude; 3 % also covers the float32
    force sum. The block must sink (sinkage > 0) but not by more than d0: the contact
    pressure 2 kPa is far below the bearing capacity (~20 kPa for phi = 31 deg).
    """
    state, _ = settled_bed
    terrain = make_bed()
    body = terrain.add_body(block_markers((0.12, 0.12, 0.06), SPACING))
    terrain.restore(state)
    mass = 3.0
    z_start = BED_HI[2] + SPACING + 0.03 - 0.5 * SPACING
    z, vz = z_start, 0.0
    forces = []
    steps = int(0.3 / terrain.dt)
    for _ in range(steps):
        terrain.set_body_state(body, (0.2, 0.2, z), (1, 0, 0, 0), (0, 0, vz), (0, 0, 0))
        terrain.step()
        force, _ = terrain.body_wrench(body)
        vz += terrain.dt * (force[2] / mass - GRAVITY)
        z += terrain.dt * vz
        forces.append(force)
    forces = np.array(forces)
    window = forces[-int(0.1 / terrain.dt) :]
    assert window[:, 2].mean() == pytest.approx(mass * GRAVITY, rel=0.03)
    assert np.abs(window[:, :2].mean(axis=0)).max() < 0.01 * mass * GRAVITY
    assert 0.0 < z_start - z < SPACING
