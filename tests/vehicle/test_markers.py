"""BCE marker cloud: counts, radii, axial extent with the fan flare, grousers, spacing, symmetry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rover_terrain_env.validation import ParameterError
from rover_terrain_env.vehicle import WheelDesign, wheel_markers, wheel_velocity_points
from rover_terrain_env.vehicle.markers import grouser_layer_heights, rim_layer_radii

D0 = 0.005
CENTRE = WheelDesign(r_o=0.1, w_r=1.0, g_r=0.15, n_g=8, alpha_g=90.0)


def _radii(markers: np.ndarray) -> np.ndarray:
    return np.hypot(markers[:, 0], markers[:, 2])


def test_marker_count_of_the_centre_design_at_5_mm() -> None:
    """Hand count at d0 = 5 mm for r_o 0.1, w 0.1, g_h 0.015, 8 grousers at 90 deg.

    Rim: 5 layers (int(0.02/0.005) + 1) at r = 85, 80, 75, 70, 65 mm with round(2 pi r/d0) =
    107 + 101 + 94 + 88 + 82 = 472 markers per row, 21 rows over 0.1 m -> 9912.
    Grousers: tip layers at 15, 10, 5 mm above the rim, 3 rows across 1 cm, 21 rows along
    0.1 m -> 189 per grouser, 1512 for 8. Total 11424 (the paper's generator gives 13146: it
    uses one azimuth count for all layers and repeats the rim layer inside each grouser).
    """
    markers = wheel_markers(CENTRE, D0)
    assert markers.shape == (11424, 3)
    assert markers.dtype == np.float64


def test_radii_range_from_inner_rim_layer_to_grouser_tip() -> None:
    """Innermost layer R - 4 d0; outermost markers are the tip corners at
    sqrt((R + g_h)^2 + (t/2)^2)."""
    radii = _radii(wheel_markers(CENTRE, D0))
    assert radii.min() == pytest.approx(0.065, abs=1e-12)
    assert radii.max() == pytest.approx(math.hypot(0.1, 0.005), abs=1e-12)
    smooth = wheel_markers(WheelDesign(r_o=0.1, w_r=1.0, g_r=0.0, n_g=8, alpha_g=90.0), D0)
    assert _radii(smooth).max() == pytest.approx(0.1, abs=1e-12)


@pytest.mark.parametrize("alpha_g", [45.0, 60.0, 90.0, 120.0, 135.0])
def test_axial_extent_includes_the_fan_flare(alpha_g: float) -> None:
    """Grouser tip spans |y| <= W/2 + g_h cot(alpha_g) (the paper's Delta); the rim |y| <= W/2.
    The cloud is symmetric, so min y = -max y exactly."""
    wheel = WheelDesign(r_o=0.1, w_r=1.0, g_r=0.15, n_g=8, alpha_g=alpha_g)
    markers = wheel_markers(wheel, D0)
    expected = max(0.05, 0.05 + 0.015 / math.tan(math.radians(alpha_g)))
    assert markers[:, 1].max() == pytest.approx(expected, abs=1e-12)
    assert markers[:, 1].min() == pytest.approx(-expected, abs=1e-12)
    tips = markers[_radii(markers) > 0.0999]
    assert np.abs(tips[:, 1]).max() == pytest.approx(
        0.05 + 0.015 / math.tan(math.radians(alpha_g)), abs=1e-12
    )
    if alpha_g == 60.0:  # the paper's example: about +/- 0.0587 m
        assert expected == pytest.approx(0.0587, abs=5e-5)


@pytest.mark.parametrize("n_g", [2, 5, 8, 16])
def test_number_of_grousers_by_azimuth_clustering(n_g: int) -> None:
    """Markers above the rim fall into n_g azimuth clusters, 2 pi / n_g apart."""
    wheel = WheelDesign(r_o=0.1, w_r=1.0, g_r=0.2, n_g=n_g, alpha_g=70.0)
    markers = wheel_markers(wheel, D0)
    above = markers[_radii(markers) > wheel.rim_radius + 0.5 * D0]
    azimuth = np.sort(np.mod(np.arctan2(above[:, 2], above[:, 0]) + 0.1, 2.0 * math.pi))
    gaps = np.diff(np.concatenate([azimuth, azimuth[:1] + 2.0 * math.pi]))
    clusters = int(np.sum(gaps > 0.2))  # a plate is < 0.01 m / 0.08 m = 0.13 rad wide
    assert clusters == n_g


@pytest.mark.parametrize("spacing", [0.005, 0.01, 0.02])
def test_nearest_marker_spacing_is_about_d0(spacing: float) -> None:
    """Lattice spacing: the median nearest-neighbour distance is d0 within 10 % (layers are d0
    apart radially, rows d0 apart axially, arcs round(2 pi r / d0) per layer), and no two
    markers are closer than d0/2 (no duplicates where grousers meet the rim)."""
    wheel = WheelDesign(r_o=0.12, w_r=1.1, g_r=0.2, n_g=10, alpha_g=60.0)
    markers = wheel_markers(wheel, spacing)
    distance, _ = cKDTree(markers).query(markers, k=2)
    nearest = distance[:, 1]
    assert np.median(nearest) == pytest.approx(spacing, rel=0.1)
    assert nearest.min() > 0.5 * spacing


def test_mirror_and_rotation_symmetry() -> None:
    """Mirroring y -> -y maps the whole cloud onto itself; a rotation by 2 pi / n_g about the
    axle maps the grouser markers onto themselves (the rim rings need not have n_g | count)."""
    wheel = WheelDesign(r_o=0.1, w_r=1.0, g_r=0.15, n_g=8, alpha_g=60.0)
    markers = wheel_markers(wheel, D0)
    tree = cKDTree(markers)
    mirrored = markers * np.array([1.0, -1.0, 1.0])
    assert tree.query(mirrored)[0].max() < 1e-12
    grousers = markers[_radii(markers) > wheel.rim_radius + 0.5 * D0]
    angle = 2.0 * math.pi / 8
    rotation = np.array(
        [[math.cos(angle), 0, -math.sin(angle)], [0, 1, 0], [math.sin(angle), 0, math.cos(angle)]]
    )
    assert cKDTree(grousers).query(grousers @ rotation.T)[0].max() < 1e-12


def test_coarse_spacing_keeps_three_rim_layers_and_the_grousers() -> None:
    """At d0 = 2 cm the 2 cm shell would hold 2 layers; the BCE needs 3 (kernel support
    2.4 d0), so layers at R, R - d0, R - 2 d0. A 1.5 cm grouser (>= d0/2) keeps its tip layer
    (the paper's generator would drop grousers under 2 d0)."""
    radii = rim_layer_radii(CENTRE, 0.02)
    np.testing.assert_allclose(radii, [0.085, 0.065, 0.045])
    markers = wheel_markers(CENTRE, 0.02)
    assert np.sum(_radii(markers) > 0.09) == 8 * 6  # 1 layer x 1 row x 6 axial rows x 8


@pytest.mark.parametrize("spacing", [0.02, 0.005])
def test_velocity_points_lie_on_the_surface_the_soil_meets(spacing: float) -> None:
    """Each rim marker's velocity point is the nearest point of the surface the soil meets,
    d0/2 beyond the markers: out radially to R + d0/2 where that cylinder is nearer than the
    rim's side |y| = W/2 + d0/2 (the whole outer layer), else the marker itself (on a side
    the rotation about y gives the same velocity). Grouser markers stay where they are."""
    markers = wheel_markers(CENTRE, spacing)
    points = wheel_velocity_points(CENTRE, spacing)
    assert points.shape == markers.shape
    rim = _radii(markers) < CENTRE.rim_radius + 1e-9
    np.testing.assert_array_equal(points[~rim], markers[~rim])
    np.testing.assert_array_equal(points[:, 1], markers[:, 1])
    azimuth = np.arctan2(markers[:, 2], markers[:, 0])
    np.testing.assert_allclose(np.arctan2(points[:, 2], points[:, 0]), azimuth, atol=1e-12)
    surface = CENTRE.rim_radius + 0.5 * spacing
    to_cylinder = surface - _radii(markers)
    to_side = 0.5 * CENTRE.width + 0.5 * spacing - np.abs(markers[:, 1])
    moved = rim & (to_cylinder <= to_side + 1e-12)
    np.testing.assert_allclose(_radii(points[moved]), surface, rtol=1e-12)
    np.testing.assert_array_equal(points[rim & ~moved], markers[rim & ~moved])
    outer = rim & np.isclose(_radii(markers), CENTRE.rim_radius)
    assert np.all(moved[outer])
    assert np.any(rim & ~moved)  # the inner layers' end rows face the sides


@pytest.mark.parametrize("spacing", [0.02, 0.005])
def test_inset_markers_sit_half_a_spacing_inside_every_face(spacing: float) -> None:
    """Inset layers are the surface layers moved d0/2 inwards: rim layers at R - d0/2 - k d0,
    rim rows out to |y| = W/2 - d0/2, grouser layers at the same heights above the outer rim
    layer (tips at r_o - d0/2, not r_o), so that the soil, stopping d0/2 beyond the layers,
    meets the design's rim, sides and grouser tips."""
    half = 0.5 * spacing
    np.testing.assert_allclose(
        rim_layer_radii(CENTRE, spacing, "inset"), rim_layer_radii(CENTRE, spacing) - half
    )
    for placement, inset in (("on_surface", 0.0), ("inset", half)):
        markers = wheel_markers(CENTRE, spacing, placement)
        azimuths = np.asarray(CENTRE.grouser_azimuths())
        theta = np.arctan2(markers[:, 2], markers[:, 0])
        gap = np.abs(np.angle(np.exp(1j * (theta[:, None] - azimuths[None, :]))))
        nearest = azimuths[np.argmin(gap, axis=1)]
        u = markers[:, 0] * np.cos(nearest) + markers[:, 2] * np.sin(nearest)
        grouser = u > CENTRE.rim_radius - inset + 1e-9
        assert u[grouser].max() == pytest.approx(CENTRE.r_o - inset, abs=1e-12)
        assert np.abs(markers[~grouser, 1]).max() == pytest.approx(
            0.5 * CENTRE.width - inset, abs=1e-12
        )
        heights = np.unique((u[grouser] - (CENTRE.rim_radius - inset)).round(9))
        np.testing.assert_allclose(heights, np.sort(grouser_layer_heights(CENTRE, spacing)))


@pytest.mark.parametrize("spacing", [0.02, 0.005])
def test_inset_velocity_points_lie_on_the_design_surface(spacing: float) -> None:
    """With inset markers the surface the soil meets is the design's: every outer-layer
    velocity point lies on r = R and the moved points stay within |y| <= W/2."""
    markers = wheel_markers(CENTRE, spacing, "inset")
    points = wheel_velocity_points(CENTRE, spacing, "inset")
    outer = np.isclose(_radii(markers), CENTRE.rim_radius - 0.5 * spacing)
    np.testing.assert_allclose(_radii(points[outer]), CENTRE.rim_radius, rtol=1e-12)
    moved = np.any(points != markers, axis=1)
    np.testing.assert_allclose(_radii(points[moved]), CENTRE.rim_radius, rtol=1e-12)
    assert np.abs(points[:, 1]).max() <= 0.5 * CENTRE.width + 1e-12


def test_an_inset_rim_that_would_leave_its_core_empty_fills_the_axis() -> None:
    """The smallest wheel at 3 cm: surface layers at 50 and 20 mm (a layer at -10 mm is
    dropped). Inset, the layers would be 35 and 5 mm; the 5 mm layer (within d0/4 of the axis)
    becomes one marker per row on the axis, so no hole wider than d0 is left inside the rim;
    its velocity point is its own (the centre's)."""
    smallest = WheelDesign(r_o=0.05, w_r=0.7, g_r=0.0, n_g=2, alpha_g=90.0)
    np.testing.assert_allclose(rim_layer_radii(smallest, 0.03), [0.05, 0.02])
    np.testing.assert_allclose(rim_layer_radii(smallest, 0.03, "inset"), [0.035, 0.0])
    markers = wheel_markers(smallest, 0.03, "inset")
    axis = _radii(markers) == 0.0
    assert axis.sum() == 1  # one row: W - d0 = 5 mm
    points = wheel_velocity_points(smallest, 0.03, "inset")
    np.testing.assert_array_equal(points[axis], markers[axis])
    assert np.all(np.isfinite(points))


def test_an_unknown_placement_is_refused() -> None:
    with pytest.raises(ParameterError, match=r"placement='outside'.*on_surface.*inset"):
        wheel_markers(CENTRE, D0, "outside")


def test_bad_spacing_is_refused() -> None:
    with pytest.raises(ParameterError, match="spacing"):
        wheel_markers(CENTRE, 0.0)
    with pytest.raises(ParameterError, match="spacing"):
        wheel_markers(CENTRE, 0.2)
