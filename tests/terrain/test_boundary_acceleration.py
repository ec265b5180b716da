"""The acceleration in the boundary's hydrostatic term of a spinning body (docs/terrain.md §8.3).

A rim spinning in place at omega has a centripetal acceleration omega^2 R at every marker.
With ``bce_acceleration="rigid"`` (Chrono's choice) it enters the Adami term, and the markers
facing the soil lose about rho omega^2 R d of pressure (d: marker-to-soil distance along the
radius): a suction that granular soil, which does not co-rotate with the rim, cannot exert.
With ``"body"`` (the default) only the body's translation enters, so the spinning rim keeps
bearing on the soil (its pressure still changes as the no-slip rim shears the soil).
"""

import pytest
from terrain_setups import BED_HI, SPACING, marker_records_after_a_spin, rim_markers

from rover_terrain_env.terrain import SPHSettings

RADIUS = 0.08  # m, outer rim
OMEGA = 40.0  # rad/s
CENTRE = (0.2, 0.2, BED_HI[2] + RADIUS - 0.02)  # the rim dips 2 cm into the bed


def bottom_marker_pressure(state, mode: str, omega: float) -> float:
    """Mean extrapolated pressure [Pa] of the markers below the bed surface after one step
    of the rim spinning at ``omega`` [rad/s] about its axle in the settled bed."""
    settings = SPHSettings(bce_acceleration=mode)
    markers = marker_records_after_a_spin(state, settings, rim_markers(RADIUS), CENTRE, omega)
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
