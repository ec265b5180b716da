"""The flat-base press on a small real bed: where it starts and what its observer sees."""

from __future__ import annotations

import numpy as np
import pytest

from rover_terrain_env.terrain import CRMTerrain, Soil
from validation.cases.pressing import centred_ticks, press_from_contact, settled_bed

SPACING = 0.04  # [m]
SPEED = 0.05  # [m/s]


def block(spacing: float) -> np.ndarray:
    """A 2 x 2 x 3 block of markers with its lowest layer at z = 0 [m], shape (12, 3)."""
    ticks = centred_ticks(2, spacing)
    return np.array([(x, y, k * spacing) for k in range(3) for x in ticks for y in ticks])


@pytest.mark.parametrize("gap", [0.25, 0.75])
def test_the_press_starts_gap_spacings_above_contact_and_the_observer_sees_every_step(
    gap: float,
) -> None:
    """The first penetration, before the first step, is -gap spacings and the last is half a
    spacing past the travel; the observer is called once per step with the origin's height,
    which falls by speed x dt per step and maps onto the returned penetration as
    surface + d0 / 2 - height."""
    bed = settled_bed(Soil(), SPACING, (0.32, 0.32, 0.12), block(SPACING), 0.05, 20.0)
    seen: list[tuple[CRMTerrain, float]] = []
    s, forces = press_from_contact(
        bed, SPACING, 0.01, SPEED, gap=gap, observe=lambda t, origin: seen.append((t, origin[2]))
    )
    heights = np.array([z for _, z in seen])
    assert len(seen) == len(s) == len(forces)
    assert all(t is bed.terrain for t, _ in seen)
    assert s[0] == pytest.approx(-gap * SPACING, abs=1e-9)
    np.testing.assert_allclose(np.diff(heights), -SPEED * bed.terrain.dt, rtol=1e-6)
    np.testing.assert_allclose(s, bed.surface + 0.5 * SPACING - heights, atol=1e-12)
    last = 0.01 + 0.5 * SPACING  # the press ends half a spacing past its travel
    assert last - SPEED * bed.terrain.dt - 1e-9 < s[-1] <= last + 1e-9
