"""Picture of a wheel design: the mesh (shaded) beside its BCE marker cloud."""

from __future__ import annotations

import numpy as np

from rover_terrain_env.vehicle.markers import wheel_markers
from rover_terrain_env.vehicle.mesh import wheel_mesh
from rover_terrain_env.vehicle.wheel import WheelDesign


def plot_wheel(wheel: WheelDesign, spacing: float, path: str) -> None:
    """Write a PNG: left the mesh, right the markers at ``spacing`` [m], same 3D view."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    mesh = wheel_mesh(wheel)
    markers = wheel_markers(wheel, spacing)
    figure = plt.figure(figsize=(11, 5.5))
    light = np.array([0.4, -0.6, 0.7]) / np.linalg.norm([0.4, -0.6, 0.7])
    shade = 0.35 + 0.65 * np.clip(mesh.face_normals @ light, 0.0, 1.0)
    colors = np.stack([0.55 * shade, 0.6 * shade, 0.7 * shade, np.ones_like(shade)], axis=1)
    left = figure.add_subplot(1, 2, 1, projection="3d")
    left.add_collection3d(Poly3DCollection(mesh.triangles, facecolors=colors, linewidths=0))
    left.set_title(f"mesh: {len(mesh.faces)} triangles, {mesh.volume * 1e6:.1f} cm^3")
    right = figure.add_subplot(1, 2, 2, projection="3d")
    radius = np.hypot(markers[:, 0], markers[:, 2])
    right.scatter(markers[:, 0], markers[:, 1], markers[:, 2], c=radius, s=2, cmap="viridis")
    right.set_title(f"BCE markers: {len(markers)} at d0 = {spacing * 1e3:g} mm")
    extent = wheel.r_o * 1.05
    for axes in (left, right):
        axes.set_xlim(-extent, extent)
        axes.set_ylim(-extent, extent)
        axes.set_zlim(-extent, extent)
        axes.set_box_aspect((1, 1, 1))
        axes.set_xlabel("x [m]")
        axes.set_ylabel("y (axle) [m]")
        axes.set_zlabel("z [m]")
        axes.view_init(elev=20, azim=-60)
    design = ", ".join(f"{key}={value:g}" for key, value in wheel.to_dict().items())
    figure.suptitle(f"wheel {design}")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
