"""Granular column collapse: spreading, rest, final slope, and convergence with d0."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from rover_terrain_env.terrain import CRMTerrain, Soil

COLUMN = 0.12  # m, square side
HEIGHT = 0.24  # m
FLOOR = 0.72  # m, container side
CENTRE = 0.5 * FLOOR
RUN_TIME = 0.5  # s ~ 7 sqrt(H/g): collapse plus most of the creep
MU = 0.6  # friction of the default soil, tan(phi): phi = 31.0 deg


def collapse(spacing: float) -> dict[str, np.ndarray | float]:
    """Release a 0.12 x 0.12 x 0.24 m column (no walls around it) on a floor; run RUN_TIME."""
    terrain = CRMTerrain(soil=Soil(mu_s=MU, mu_2=MU), spacing=spacing, arch="cpu")
    lo = CENTRE - 0.5 * COLUMN
    terrain.add_soil_box((lo, lo, 0.0), (lo + COLUMN, lo + COLUMN, HEIGHT))
    terrain.add_container((0, 0, 0), (FLOOR, FLOOR, 0.04))
    energies = []
    chunk = max(1, int(0.02 / terrain.dt))
    while terrain.time < RUN_TIME:
        for _ in range(chunk):
            terrain.step()
        energies.append(0.5 * terrain.particle_mass * (terrain.velocities() ** 2).sum())
    x = terrain.positions()
    return {"x": x, "spacing": spacing, "energy": np.array(energies)}


@pytest.fixture(scope="module")
def collapse_2cm():
    return collapse(0.02)


def _radius(x: np.ndarray) -> np.ndarray:
    return np.hypot(x[:, 0] - CENTRE, x[:, 1] - CENTRE)


def flank_angle(x: np.ndarray, spacing: float) -> float:
    """Slope [deg] of a line fitted to the top surface height vs radius over the flank.

    Top surface: the highest particle (+ d0/2) in radial bins of width d0, from 2 d0 out
    to the radius holding 95 % of the particles.
    """
    r = _radius(x)
    outer = np.percentile(r, 95)
    edges = np.arange(2 * spacing, outer, spacing)
    centres, tops = [], []
    for a, b in itertools.pairwise(edges):
        inside = (r >= a) & (r < b)
        if inside.any():
            centres.append(0.5 * (a + b))
            tops.append(x[inside, 2].max() + 0.5 * spacing)
    slope = np.polyfit(centres, tops, 1)[0]
    return math.degrees(math.atan(-slope))


def test_column_spreads_and_rests_below_the_friction_angle(collapse_2cm):
    """The released column collapses, spreads and stops with a flank no steeper than phi.

    * rest: kinetic energy at the end below 5 % of its peak (the peak, ~ m g H / 4, is
      reached during the fall; what remains is slow creep of the heap);
    * spreading: mean radius of the particles grows to > 1.8 times that of the column
      (0.046 m), i.e. the column did not stand;
    * slope: the fitted flank angle is at most phi = atan(mu) = 31 deg plus 4 deg: each top
      height is known to +-d0/2, and a fit over ~6 bins spanning ~0.1 m has a standard error
      of about (d0/sqrt(12)) / (0.1 m * sqrt(6/12)) = 0.08 rad ~ 2 deg at 2 cm; 4 deg is two
      standard errors. It must also be at least 8 deg: a frictionless soil spreads to a film.
    """
    x, energy = collapse_2cm["x"], collapse_2cm["energy"]
    assert energy[-1] < 0.05 * energy.max()
    initial_mean_radius = 0.0459  # mean distance of a uniform 0.12 m square from its centre
    assert _radius(x).mean() > 1.8 * initial_mean_radius
    angle = flank_angle(x, 0.02)
    phi = math.degrees(math.atan(MU))
    assert 8.0 < angle < phi + 4.0


def test_runout_converges_with_refinement(collapse_2cm):
    """The final mean particle radius R changes less from 3 cm to 2 cm than from 4 cm to
    3 cm: |R(3) - R(2)| < |R(4) - R(3)|.

    This is the validation case's refinement study one step coarser (4 -> 3 -> 2 cm instead of
    3 -> 2 -> 1.5 cm) to keep CI short. The mean radius averages over all particles, so its
    run-to-run noise is far below the differences measured (1.2e-2 m and 1e-3 m).
    """
    radii = {0.02: _radius(collapse_2cm["x"]).mean()}
    for spacing in (0.04, 0.03):
        radii[spacing] = _radius(collapse(spacing)["x"]).mean()
    assert abs(radii[0.03] - radii[0.02]) < abs(radii[0.04] - radii[0.03])
