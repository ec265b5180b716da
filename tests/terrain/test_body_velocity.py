"""Where a body marker's prescribed rigid velocity is taken (docs/terrain.md §8.3).

A rim spins in place, dipping into a settled bed. The no-slip extrapolation gives each marker
the velocity 2 v_set - v_mean, v_set the rigid velocity of its velocity point and v_mean the
kernel mean of its soil neighbours, which start at rest and gain only one step's speed. With
``body_velocity="markers"`` v_set is the rigid velocity at the marker, omega r at its own
radius r; with ``"surface"`` it is the rigid velocity at the point the body gave, here the
marker moved out radially to the surface the soil meets, R + d0/2. The soil's mean is the
same in both runs of the same bed but for half a step's response, so the two extrapolations
differ by 2 omega (R + d0/2 - r) >= omega d0, which the test resolves to a tenth
at every marker.
"""

import numpy as np
import pytest
from terrain_setups import BED_HI, SPACING, make_bed, marker_records_after_a_spin, rim_markers

from rover_terrain_env.terrain import SPHSettings

RADIUS = 0.08  # m, outer rim layer
SURFACE = RADIUS + 0.5 * SPACING  # m, where the soil meets it
OMEGA = 5.0  # rad/s, about +y
CENTRE = np.array([0.2, 0.2, BED_HI[2] + RADIUS - 0.04])  # all three layers dip into the bed


def surface_points(markers: np.ndarray) -> np.ndarray:
    """Every marker moved out radially (in x-z) to the radius ``SURFACE``."""
    radius = np.hypot(markers[:, 0], markers[:, 2])
    points = markers.copy()
    points[:, [0, 2]] *= (SURFACE / radius)[:, None]
    return points


def bottom_marker_velocities(state, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Positions [m] and extrapolated velocities [m/s] (world frame, ``k x 3`` each) of the
    markers no higher than half a spacing above the bed's top (each has soil within about
    d0) after one step of the spinning rim."""
    markers = rim_markers(RADIUS)
    settings = SPHSettings(body_velocity=mode)
    records = marker_records_after_a_spin(
        state, settings, markers, CENTRE, OMEGA, surface_points(markers)
    )
    below = records[:, 2] < BED_HI[2] + 0.5 * SPACING
    return records[below, 0:3], records[below, 3:6]


def test_each_marker_prescribes_the_rigid_velocity_of_its_velocity_point(settled_bed):
    state, _ = settled_bed
    x, v_markers = bottom_marker_velocities(state, "markers")
    x_again, v_surface = bottom_marker_velocities(state, "surface")
    np.testing.assert_array_equal(x, x_again)
    arm = x - CENTRE
    radius = np.hypot(arm[:, 0], arm[:, 2])
    assert len(x) > 40
    assert radius.min() < RADIUS - 1.5 * SPACING  # the inner layers are in it
    out = arm.copy()
    out[:, [0, 2]] *= (SURFACE / radius)[:, None]
    spin = np.array([0.0, OMEGA, 0.0])
    expected = 2.0 * (np.cross(spin, out) - np.cross(spin, arm))
    # the soil's mean velocity, the same in both runs but for half a step's response
    error = np.linalg.norm(v_surface - v_markers - expected, axis=1)
    assert np.all(error < 0.1 * np.linalg.norm(expected, axis=1))


def test_body_velocity_is_checked() -> None:
    from rover_terrain_env.validation import ParameterError

    with pytest.raises(ParameterError, match=r"settings\.body_velocity"):
        SPHSettings(body_velocity="centre")


def test_velocity_points_must_match_the_markers() -> None:
    from rover_terrain_env.validation import ParameterError

    terrain = make_bed()
    with pytest.raises(ParameterError, match="velocity_points have shape"):
        terrain.add_body(rim_markers(RADIUS), np.zeros((3, 3)))
