"""How a case's bed settles into its weight before the test, and the state it is left in
(docs/validation.md §3.3).

A bed made at zero stress falls into its weight when gravity acts. Lightly damped (the
pressing cases' 20 /s, a twentieth to a fortieth of critical for their beds' fundamental
modes) it overshoots and rings down, hangs part of its weight on no-slip walls and keeps a lateral
stress about 50 % above its law's; damped at twice critical it creeps into its weight in
uniaxial strain and its K0 is its law's. ``BED_SETTLES`` names the two, and
:func:`settle_damping` gives the damping of each.
"""

from __future__ import annotations

import math

import numpy as np

from rover_terrain_env.terrain import Soil
from rover_terrain_env.validation import check_choice

GRAVITY = 9.81  # [m/s^2]
LIGHT_DAMPING = 20.0  # the pressing cases' settle damping [1/s]
DAMPING_RATIO = 2.0  # quasi-static settle damping over the critical damping [-]
BED_SETTLES = ("light_damping", "quasi_static")


def quasi_static_damping(soil: Soil, bulk_rate: str, depth: float) -> float:
    """``DAMPING_RATIO`` times the critical damping 2 omega [1/s] of the fundamental vertical
    mode of a bed of ``soil`` ``depth`` [m] deep, a quarter P wave over its depth: omega =
    pi c_p / (2 depth), with the P-wave speed of the formula set's bulk rate ``bulk_rate``
    (``Soil.effective_moduli``). For the default soil with the bulk rate of the formula set
    ``"chrono"`` (``"head"``) and 0.2 m: omega = 221 rad/s, damping 884 /s."""
    omega = math.pi * soil.effective_moduli(bulk_rate).p_wave_speed / (2.0 * depth)
    return DAMPING_RATIO * 2.0 * omega


def settle_damping(settle: str, soil: Soil, bulk_rate: str, depth: float) -> float:
    """The velocity damping [1/s] of the settle ``settle`` (one of ``BED_SETTLES``) for a bed
    of ``soil`` ``depth`` [m] deep with the bulk rate ``bulk_rate``."""
    check_choice("bed_settle", settle, BED_SETTLES)
    if settle == "light_damping":
        return LIGHT_DAMPING
    return quasi_static_damping(soil, bulk_rate, depth)


def at_rest_state(
    positions: np.ndarray,
    stress: np.ndarray,
    region: np.ndarray,
    spacing: float,
    rho: float,
    surface: float | None = None,
) -> dict[str, float]:
    """The state of a settled bed in ``region`` (boolean, n): K0 = (sigma_xx + sigma_yy) /
    (2 sigma_zz) of the region's mean stresses, the share of the weight above it that
    sigma_zz carries (rho g times the mean depth below ``surface`` [m], by default the
    highest particle centre plus d0 / 2, right for a flat bed), and its particle count.
    ``positions`` (n, 3) [m], ``stress`` (n, 3, 3) [Pa] (tension positive), world frame with
    z up; ``rho`` [kg/m^3]."""
    z = positions[:, 2]
    sigma_zz = float(np.mean(stress[region, 2, 2]))
    horizontal = 0.5 * float(np.mean(stress[region, 0, 0]) + np.mean(stress[region, 1, 1]))
    top = z.max() + 0.5 * spacing if surface is None else surface
    depth = float(np.mean(top - z[region]))
    return {
        "k0": horizontal / sigma_zz,
        "sigma_zz_over_weight": -sigma_zz / (rho * GRAVITY * depth),
        "particles": int(region.sum()),
    }
