"""The at-rest case at 2 cm with the default formulas (docs/validation.md §3).

The bed creeps into its weight (twice critical damping), so the hypoelastic law loads it in
uniaxial strain and its K0 must follow nu / (1 - nu) within the case's band. The middle of
the bed carries at most its weight, up to the d0 / 2 by which its depth is known (the side
walls can take part of the weight, never add to it), and the lateral stresses are equal.
"""

from __future__ import annotations

import pytest

from rover_terrain_env.terrain import Soil, SPHSettings
from validation.cases import at_rest

SOIL = Soil()
SPACING = 0.02  # [m]


@pytest.fixture(scope="module")
def settled() -> dict[str, float]:
    return at_rest.settled_stress(SOIL, SPHSettings(), SPACING)


def test_the_middle_carries_at_most_its_weight_and_equal_lateral_stress(settled) -> None:
    """sigma_zz above 0.8 of rho g z (a Janssen estimate for this bed gives 0.85 with full
    wall friction) and at most rho g (z + d0 / 2); sigma_xx = sigma_yy within 2 %."""
    lithostatic = SOIL.rho * at_rest.GRAVITY * settled["depth"]
    depth_bound = 1.0 + 0.5 * SPACING / settled["depth"]
    assert 0.8 < -settled["sigma_zz"] / lithostatic <= depth_bound
    assert settled["sigma_xx"] == pytest.approx(settled["sigma_yy"], rel=0.02)
    assert settled["sigma_xx"] < 0.0


def test_k0_follows_the_constitutive_law(settled) -> None:
    k0 = 0.5 * (settled["sigma_xx"] + settled["sigma_yy"]) / settled["sigma_zz"]
    model, _, _ = at_rest.model_k0(SOIL, "head")
    assert k0 == pytest.approx(model, rel=at_rest.MODEL_BAND)
