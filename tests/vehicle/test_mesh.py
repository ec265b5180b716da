"""Wheel mesh: watertight, volume and inertia against closed forms, STL export."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from rover_terrain_env.vehicle import WheelDesign, WheelInertia, wheel_mesh
from rover_terrain_env.vehicle.mesh import analytic_volume, export_stl

DESIGNS = [
    WheelDesign(r_o=0.1, w_r=1.0, g_r=0.15, n_g=8, alpha_g=90.0),
    WheelDesign(r_o=0.05, w_r=0.7, g_r=0.3, n_g=16, alpha_g=135.0),
    WheelDesign(r_o=0.14, w_r=1.4, g_r=0.3, n_g=16, alpha_g=45.0),
    WheelDesign(r_o=0.08, w_r=1.1, g_r=0.0, n_g=2, alpha_g=60.0),
    WheelDesign(r_o=0.12, w_r=0.9, g_r=0.1, n_g=3, alpha_g=110.0),
]


@pytest.mark.parametrize("wheel", DESIGNS, ids=lambda w: f"{w.to_dict()}")
def test_mesh_is_a_closed_solid_with_the_designed_volume(wheel: WheelDesign) -> None:
    """Volume vs the exact solid (shell pi (R^2 - Ri^2) W plus n_g trapezoidal plates
    t g_h (W + g_h cot alpha)) within 0.3 %: the rim polygon (<= 2 deg steps) loses
    step^2 / 6 = 2e-4 of the annulus, and each plate stands on its foot chord, which adds
    t * R (1 - cos phi) ~ t^3 / (8 R) per unit width (< 0.1 % of the wheel)."""
    mesh = wheel_mesh(wheel)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.is_volume
    assert mesh.volume == pytest.approx(analytic_volume(wheel), rel=3e-3)
    lo, hi = mesh.bounds
    assert hi[1] == pytest.approx(wheel.axial_half_extent, abs=1e-12)
    assert lo[1] == pytest.approx(-wheel.axial_half_extent, abs=1e-12)
    assert np.max(np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 2])) == pytest.approx(
        math.hypot(wheel.r_o, 0.5 * wheel.grouser_thickness if wheel.has_grousers else 0.0)
    )


def test_grouser_volume_shows_the_fan_angle() -> None:
    """Mesh volume minus the bare rim's equals n_g t g_h (W + g_h cot alpha) within 2 %: the
    plate base sits on the foot chord, R (1 - cos phi) = t^2 / (8 R) = 0.15 mm below the rim
    surface, i.e. 1 % of the 15 mm plate height."""
    bare = wheel_mesh(WheelDesign(r_o=0.085, w_r=0.1 / 0.085, g_r=0.0, n_g=8, alpha_g=90.0))
    for alpha in (45.0, 90.0, 135.0):
        wheel = WheelDesign(r_o=0.1, w_r=1.0, g_r=0.15, n_g=8, alpha_g=alpha)
        plates = wheel_mesh(wheel).volume - bare.volume
        expected = 8 * 0.01 * 0.015 * (0.1 + 0.015 / math.tan(math.radians(alpha)))
        assert plates == pytest.approx(expected, rel=0.02)


def test_mesh_inertia_matches_the_thick_cylindrical_shell() -> None:
    """No grousers: a hollow cylinder, m = rho pi (R^2 - Ri^2) W, Iyy = m (R^2 + Ri^2) / 2,
    Ixx = Izz = m (3 (R^2 + Ri^2) + W^2) / 12; the 2 deg polygon is within 0.1 %."""
    wheel = WheelDesign(r_o=0.1, w_r=1.0, g_r=0.0, n_g=8, alpha_g=90.0)
    density = 1240.0
    props = WheelInertia.from_mesh(wheel, density)
    r2 = 0.1**2 + 0.08**2
    mass = density * math.pi * (0.1**2 - 0.08**2) * 0.1
    assert props.mass == pytest.approx(mass, rel=1e-3)
    assert props.inertia[1] == pytest.approx(mass * r2 / 2.0, rel=1e-3)
    assert props.inertia[0] == pytest.approx(mass * (3.0 * r2 + 0.01) / 12.0, rel=1e-3)
    assert props.inertia[2] == pytest.approx(props.inertia[0], rel=1e-6)


def test_art_default_inertia_is_spindle_wheel_and_tire() -> None:
    """0.0137509 + 0.07 + 0.2 kg; spin 3.2e-7 + 1.36e-4 + 1e-3 + 1.6e-7 (axle shaft) kg m^2."""
    art = WheelInertia.art_default()
    assert art.mass == pytest.approx(0.2837509)
    assert art.inertia == pytest.approx((8.7184e-4, 1.13648e-3, 8.7184e-4))


def test_stl_export_round_trips(tmp_path: Path) -> None:
    """The STL (metres, or millimetres with scale 1000) reloads as the same closed solid."""
    wheel = DESIGNS[0]
    path = tmp_path / "wheel.stl"
    export_stl(wheel, str(path))
    loaded = trimesh.load(path, file_type="stl")
    assert loaded.is_watertight
    assert loaded.volume == pytest.approx(wheel_mesh(wheel).volume, rel=1e-6)
    export_stl(wheel, str(tmp_path / "mm.stl"), scale=1000.0)
    in_mm = trimesh.load(tmp_path / "mm.stl", file_type="stl")
    assert in_mm.volume == pytest.approx(loaded.volume * 1e9, rel=1e-6)
