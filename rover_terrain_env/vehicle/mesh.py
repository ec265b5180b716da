"""Watertight triangle mesh of a wheel design (for STL / 3D printing and mass properties).

Same frame as the markers: origin at the wheel centre, axle +y, azimuth from +x in x-z.

One watertight construction, no boolean union: the rim tube is swept around the axle on an
azimuth grid that contains every grouser foot's two edges (theta_k +/- asin(t / 2R)). Between
grousers the tube's outer face is a facet of the cylinder r = R; under a grouser that facet
is the grouser's foot and is left out, and the grouser plate (8 corners: the foot chord at
y = +/- W/2 and the tip at height g_h with half-width W/2 + g_h cot(alpha_g), sides at
tangential offsets +/- t/2) closes the surface there. The two parts share the foot's edges,
so the whole surface is one closed 2-manifold.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from rover_terrain_env.validation import check_range
from rover_terrain_env.vehicle.wheel import WheelDesign

#: Largest azimuth step of the rim polygon [deg]; area error ~ step^2 / 6 = 2e-4 (relative).
MAX_AZIMUTH_STEP_DEG = 2.0


def _azimuth_grid(wheel: WheelDesign) -> tuple[np.ndarray, np.ndarray]:
    """Sorted azimuths in [0, 2 pi) and, per segment i -> i+1, whether it is a grouser foot."""
    step = math.radians(MAX_AZIMUTH_STEP_DEG)
    half = wheel.grouser_half_angle
    feet = [(theta - half, theta + half) for theta in wheel.grouser_azimuths()]
    angles: list[float] = []
    foot_start: list[bool] = []
    # walk around from the first foot's end (or 0) and fill gaps with even steps
    if not feet:
        count = math.ceil(2.0 * math.pi / step)
        return np.arange(count) * (2.0 * math.pi / count), np.zeros(count, dtype=bool)
    for k, (start, end) in enumerate(feet):
        next_start = feet[(k + 1) % len(feet)][0] + (2.0 * math.pi if k == len(feet) - 1 else 0)
        angles.append(start)
        foot_start.append(True)
        gap = next_start - end
        pieces = max(1, math.ceil(gap / step))
        for j in range(pieces):
            angles.append(end + gap * j / pieces)
            foot_start.append(False)
    return np.mod(np.array(angles), 2.0 * math.pi), np.array(foot_start)


def _quad(a: int, b: int, c: int, d: int) -> list[list[int]]:
    return [[a, b, c], [a, c, d]]


def wheel_mesh(wheel: WheelDesign) -> trimesh.Trimesh:
    """Closed triangle mesh of the wheel (rim shell + grouser plates), wheel frame [m].

    Returns:
        A watertight, consistently wound ``trimesh.Trimesh`` with outward normals.
    """
    angles, is_foot = _azimuth_grid(wheel)
    count = angles.size
    radius, inner, half_w = wheel.rim_radius, wheel.inner_radius, 0.5 * wheel.width
    cos_a, sin_a = np.cos(angles), np.sin(angles)

    def ring(r: float, y: float) -> np.ndarray:
        return np.stack([r * cos_a, np.full(count, y), r * sin_a], axis=1)

    # vertex blocks: outer +y, outer -y, inner +y, inner -y (count each)
    vertices = [
        ring(radius, half_w),
        ring(radius, -half_w),
        ring(inner, half_w),
        ring(inner, -half_w),
    ]
    op, om, ip, im = (np.arange(count) + block * count for block in range(4))
    faces: list[list[int]] = []
    tip_u = radius + wheel.grouser_height
    tip_y = wheel.grouser_top_half_width
    half_t = 0.5 * wheel.grouser_thickness
    next_vertex = 4 * count
    for i in range(count):
        j = (i + 1) % count
        faces += _quad(ip[i], ip[j], im[j], im[i])  # inner cylinder
        faces += _quad(op[i], op[j], ip[j], ip[i])  # side y = +W/2
        faces += _quad(om[i], im[i], im[j], om[j])  # side y = -W/2
        if not is_foot[i]:
            faces += _quad(op[i], om[i], om[j], op[j])  # outer cylinder facet
            continue
        mid = 0.5 * (angles[i] + angles[j] + (2.0 * math.pi if angles[j] < angles[i] else 0.0))
        e_r = np.array([math.cos(mid), 0.0, math.sin(mid)])
        e_t = np.array([-math.sin(mid), 0.0, math.cos(mid)])
        e_y = np.array([0.0, 1.0, 0.0])
        tips = [
            tip_u * e_r + s * half_t * e_t + sy * tip_y * e_y for s in (-1, 1) for sy in (1, -1)
        ]
        vertices.append(np.array(tips))
        ta_p, ta_m, tb_p, tb_m = range(next_vertex, next_vertex + 4)
        next_vertex += 4
        faces += _quad(op[i], ta_p, ta_m, om[i])  # side s = -t/2
        faces += _quad(op[j], om[j], tb_m, tb_p)  # side s = +t/2
        faces += _quad(op[i], op[j], tb_p, ta_p)  # end y > 0 (flared by alpha_g)
        faces += _quad(om[i], ta_m, tb_m, om[j])  # end y < 0
        faces += _quad(ta_p, tb_p, tb_m, ta_m)  # tip
    mesh = trimesh.Trimesh(np.concatenate(vertices), np.array(faces), process=True)
    trimesh.repair.fix_normals(mesh)
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0.0):
        raise RuntimeError(f"wheel mesh of {wheel} is not a closed solid")
    return mesh


def analytic_volume(wheel: WheelDesign) -> float:
    """Exact solid volume of the design [m^3]: rim shell + n_g trapezoidal plates."""
    shell = math.pi * (wheel.rim_radius**2 - wheel.inner_radius**2) * wheel.width
    if not wheel.has_grousers:
        return shell
    mean_width = wheel.width + wheel.grouser_height * wheel.fan_cot
    return shell + wheel.n_g * wheel.grouser_thickness * wheel.grouser_height * mean_width


def export_stl(wheel: WheelDesign, path: str, scale: float = 1.0) -> trimesh.Trimesh:
    """Write the wheel mesh as binary STL; ``scale`` multiplies coordinates (1000 -> mm)."""
    scale = check_range("scale", scale, 0.0, None, lo_open=True)
    mesh = wheel_mesh(wheel)
    if scale != 1.0:
        mesh.apply_scale(scale)
    mesh.export(path, file_type="stl")
    return mesh
