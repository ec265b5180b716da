"""The radius whose surface speed a spinning rim's markers impose on the soil they touch.

The soil's velocity gradient takes the markers' extrapolated velocities 2 v_set - v_mean
(docs/terrain.md §8.3) with the weights V_j grad W. For a soil particle at the bottom of the
smooth wheel of the wheel-drawbar case (docs/validation.md §5), standing d0/2 beyond the outer
marker layer on the mid-plane, the rim's part of its shear rate dv_x/dz is that of a wall
moving at the velocity sum_j v_set,j,x dW_j/dz / sum_j dW_j/dz. For a rim spinning at omega
about its centre this is -omega r_k at the bottom; r_k is the radius the soil is sheared
with, against the radius R + d0/2 at which it meets the rim. With ``body_velocity="markers"``
each marker prescribes the rigid velocity at its own radius, with ``"surface"`` that of its
velocity point (``wheel_velocity_points``). The soil particle sits either under a column of
markers or halfway between two; both are reported. Prints JSON.

Usage::

    python scripts/bce_kinematic_radius.py --spacing 0.02 0.015 0.01 0.005
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np
from _json_output import print_json

from rover_terrain_env.terrain import SPHSettings
from rover_terrain_env.terrain.sph.smoothing import evaluate_kernel
from rover_terrain_env.validation import check_range
from rover_terrain_env.vehicle import wheel_markers, wheel_velocity_points
from validation.cases import wheel_tests


def kinematic_radius(spacing: float) -> dict[str, float]:
    """r_k [m] of the smooth test wheel at ``spacing`` [m] with either velocity point, for a
    soil particle under a marker column and between two, and the contact radius R + d0/2."""
    check_range("spacing", spacing, 0.002, 0.03, unit="m")
    import taichi as ti

    ti.init(arch=ti.cpu, offline_cache=True, log_level=ti.WARN)
    wheel = wheel_tests.wheel_design("smooth")
    settings = SPHSettings()
    h = settings.h_factor * spacing
    markers = wheel_markers(wheel, spacing)
    points = {"markers": markers, "surface": wheel_velocity_points(wheel, spacing)}
    contact = wheel.rim_radius + 0.5 * spacing
    outer_count = max(round(2.0 * math.pi * wheel.rim_radius / spacing), 3)
    pitch = 2.0 * math.pi / outer_count
    # the outer-layer marker column nearest the bottom (azimuth -pi/2 in the x-z plane)
    bottom = round(-0.5 * math.pi / pitch) * pitch
    result: dict[str, float] = {"spacing_m": spacing, "contact_radius_m": contact}
    for place, phase in (("under_marker", 0.0), ("between_markers", 0.5)):
        azimuth = bottom + phase * pitch
        soil = contact * np.array([math.cos(azimuth), 0.0, math.sin(azimuth)])
        _, grad = evaluate_kernel(settings.kernel, soil - markers, h)
        weight = grad[:, 2]
        for name, at in points.items():
            # rigid rotation about +y at unit rate: v_x = z of the velocity point
            speed = float(np.sum(at[:, 2] * weight) / np.sum(weight))
            result[f"{name}_{place}_m"] = -speed
    return result


def main(argv: list[str] | None = None) -> int:
    """Print the radii at every ``--spacing`` as JSON; exit code 2 on bad input."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spacing", type=float, nargs="+", default=[0.02, 0.01, 0.005])
    args = parser.parse_args(argv)
    return print_json(lambda: [kinematic_radius(s) for s in args.spacing])


if __name__ == "__main__":
    sys.exit(main())
