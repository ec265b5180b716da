"""The acceleration in the boundary's hydrostatic term of a spinning body (docs/terrain.md §8.3).

A rim spinning in place at omega has a centripetal acceleration omega^2 R at every marker.
With ``bce_acceleration="rigid"`` (Chrono's choice) it enters the Adami term, and the markers
facing the soil lose about rho omega^2 R d of pressure (d: marker-to-soil distance along the
radius): a suction that granular soil, which does not co-rotate with the rim, cannot exert.
With ``"body"`` (the default) only the body's translation enters, so the spinning rim keeps
bearing on the soil (its pressure still changes as the no-slip rim shears the soil).
"""

import numpy as np
import pytest
from terrain_setups import BED_HI, SPACING, make_bed

from rover_terrain_env.terrain import SPHSettings
from rover_terrain_env.terrain.particles.arrays import BODY

RADIUS = 0.08  # m, outer rim
OMEGA = 40.0  # rad/s
CENTRE = (0.2, 0.2, BED_HI[2] + RADIUS - 0.02)  # the rim dips 2 cm into the bed


def rim_markers() -> np.ndarray:
    """Three layers of markers on a cylinder (axis y, width 0.1 m), about d0 apart."""
    layers = []
    for radius in (RADIUS, RADIUS - SPACING, RADIUS - 2 * SPACING):
        count = round(2 * np.pi * radius / SPACING)
        angles = np.arange(count) * 2 * np.pi / count
        for y in np.arange(-0.04, 0.041, SPACING):
            layers.append(
                np.stack([radius * np.cos(angles), np.full(count, y), radius * np.sin(angles)], 1)
            )
    return np.concatenate(layers)


def bottom_marker_pressure(state, mode: str, omega: float) -> float:
    """Mean extrapolated pressure [Pa] of the markers below the bed surface after one step
    of the rim spinning at ``omega`` [rad/s] about its axle in the settled bed."""
    terrain = make_bed(settings=SPHSettings(bce_acceleration=mode))
    body = terrain.add_body(rim_markers())
    terrain.restore(state)
    terrain.set_body_state(body, CENTRE, (1, 0, 0, 0), (0, 0, 0), (0, omega, 0))
    terrain.step()
    work, n = terrain._work, terrain._n_work
    records = work.rec.to_numpy()[:n].astype(np.float64)
    markers = records[work.typ.to_numpy()[:n] == BODY]
    below = markers[:, 2] < BED_HI[2] - 0.5 * SPACING
    return float(-markers[below, 6:9].sum(axis=1).mean() / 3.0)


def test_only_the_body_translation_enters_the_hydrostatic_term(settled_bed):
    state, _ = settled_bed
    body_rest = bottom_marker_pressure(state, "body", 0.0)
    body_spin = bottom_marker_pressure(state, "body", OMEGA)
    rigid_rest = bottom_marker_pressure(state, "rigid", 0.0)
    rigid_spin = bottom_marker_pressure(state, "rigid", OMEGA)
    assert rigid_rest == pytest.approx(body_rest, rel=1e-5)  # no rotation, no difference
    assert rigid_spin < 0.0 < rigid_rest  # the centripetal term turns contact into suction
    assert body_spin > 0.0  # the spinning rim still bears on the soil
    # what spinning changes beyond the soil's own response (shearing by the no-slip rim,
    # the same in both modes) is the centripetal term, most of the rigid mode's drop
    assert body_spin - rigid_spin > 0.5 * (rigid_rest - rigid_spin)
