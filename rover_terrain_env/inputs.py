"""Designs, gains and soil from what a user passes (objects, partial dicts or None), and the
check of whether a wheel is resolved at a particle spacing.

Every converter fills what is left out from a default and raises one ``ParameterError``
naming the bad key and its range. :func:`resolution_warning` says which wheel feature the
marker cloud cannot represent at a spacing (docs/scenarios.md §9.1). The vehicle and terrain
packages are imported on first use, so that importing this module (the CLI's ``--help``)
stays cheap.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import TYPE_CHECKING

from rover_terrain_env.control import PIDGains
from rover_terrain_env.validation import ParameterError

if TYPE_CHECKING:
    from rover_terrain_env.terrain import Soil
    from rover_terrain_env.vehicle import WheelDesign

#: The paper's soil (rho 1700 kg/m^3, mu_s = mu_2 = 0.6, no cohesion); the rest are the
#: terrain's ``Soil`` defaults (E 1e6 Pa, nu 0.3, I0 0.04). See docs/scenarios.md.
PAPER_SOIL: dict[str, float] = {"rho": 1700.0, "mu_s": 0.6, "mu_2": 0.6, "cohesion": 0.0}


def as_wheel(wheel: WheelDesign | Mapping[str, float] | None) -> WheelDesign:
    """A ``WheelDesign`` from a design, a dict of the five variables (missing keys from the
    default wheel), or None (the default wheel)."""
    from rover_terrain_env.vehicle import WheelDesign
    from rover_terrain_env.vehicle.rover import DEFAULT_WHEEL

    if wheel is None:
        return DEFAULT_WHEEL
    if isinstance(wheel, WheelDesign):
        return wheel
    if isinstance(wheel, Mapping):
        return WheelDesign.from_dict({**DEFAULT_WHEEL.to_dict(), **dict(wheel)})
    raise ParameterError(
        f"wheel={wheel!r} must be a WheelDesign or a dict of r_o, w_r, g_r, n_g, alpha_g"
    )


def as_study_wheel(
    wheel: WheelDesign | Mapping[str, float] | None, base: Mapping[str, float] | None = None
) -> WheelDesign:
    """A ``WheelDesign`` inside the study box (``vehicle.STUDY_BOUNDS``) from a design, a dict
    of some of the five variables (missing keys from ``base``, else the default wheel) or
    None. A value outside the box is reported with the box's range (``wheel.n_g=100``: [2,
    16]) before the design is built, so never with a geometric limit only such a wheel
    reaches."""
    from rover_terrain_env.vehicle.wheel import check_study_values

    if isinstance(wheel, Mapping):
        check_study_values(wheel)
        wheel = {**(base or {}), **wheel}
    return as_wheel(wheel).check_study_bounds()


def as_pid(pid: PIDGains | Mapping[str, float] | None, default: PIDGains) -> PIDGains:
    """``PIDGains`` from gains, a dict (missing keys from ``default``) or None (``default``)."""
    if pid is None:
        return default
    if isinstance(pid, PIDGains):
        return pid
    if isinstance(pid, Mapping):
        return PIDGains.from_dict({**default.to_dict(), **dict(pid)})
    raise ParameterError(f"pid={pid!r} must be PIDGains or a dict of kp, ki, kd")


def as_soil(
    soil: Soil | Mapping[str, float] | None,
    base: Mapping[str, float] | None = None,
    name: str = "soil",
) -> Soil:
    """A terrain ``Soil``: the given one, or the paper's soil updated by ``base`` and then by
    the dict ``soil``.

    The soil needs mu_2 >= mu_s; when only ``mu_s`` is given and it exceeds the mu_2 it
    inherits, the error names ``<name>.mu_s`` and its range [0, mu_2] (not ``mu_2``, which the
    user never set).
    """
    from rover_terrain_env.terrain import Soil

    if isinstance(soil, Soil):
        return soil
    if soil is not None and not isinstance(soil, Mapping):
        raise ParameterError(f"{name}={soil!r} must be a dict of soil parameters")
    given = dict(soil or {})
    values = {**PAPER_SOIL, **(base or {}), **given}
    try:
        return Soil.from_dict(values)
    except ParameterError:
        mu_s, mu_2 = values.get("mu_s"), values.get("mu_2")
        only_mu_s = "mu_s" in given and "mu_2" not in given
        numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in (mu_s, mu_2))
        if only_mu_s and numbers and 0.0 <= mu_2 < mu_s:
            raise ParameterError(
                f"{name}.mu_s={given['mu_s']!r} is out of range; allowed range "
                f"[0, mu_2={mu_2:g}] (mu_2 >= mu_s; give mu_2 too to go higher)"
            ) from None
        raise


class ResolutionWarning(UserWarning):
    """The particle spacing cannot represent a feature of the wheel, so the terrain sees a
    different wheel than the design (docs/scenarios.md §9.1)."""


def resolution_warning(
    wheel: WheelDesign, spacing: float, placement: str = "on_surface"
) -> str | None:
    """Which feature of ``wheel`` the BCE marker cloud at spacing ``spacing`` (d0) [m] does
    not resolve, as a short text, or None when the wheel is resolved.

    The criteria follow the marker layout of ``vehicle.markers`` (docs/vehicle.md §2.3,
    docs/scenarios.md §9.1):

    - rim: the rim shell holds fewer than ``MIN_BCE_LAYERS`` (3) marker layers, because the
      layers at R, R - d0, R - 2 d0, ... run out of radius (those under d0/4 are dropped;
      inset layers start at R - d0/2 and one within d0/4 of the axis lies on it);
      the boundary is then thinner than the kernel support 2h = 2.4 d0, so a soil particle
      at the rim sees too few boundary neighbours;
    - grousers: the design has grousers (g_r > 0, n_g > 0) but they are shorter than d0/2,
      so they get no marker layer and the terrain sees a plain rim of radius R = r_o - g_h.

    Args:
        wheel: the design.
        spacing: particle (marker) spacing d0 [m], > 0.
        placement: the markers' placement (``vehicle.MARKER_PLACEMENTS``); inset layers sit
            d0/2 deeper, so a rim may hold fewer.
    """
    from rover_terrain_env.vehicle.markers import (
        MIN_BCE_LAYERS,
        grouser_layer_heights,
        rim_layer_radii,
    )

    problems = []
    layers = rim_layer_radii(wheel, spacing, placement).size
    if layers < MIN_BCE_LAYERS:
        problems.append(
            f"rim of radius {wheel.rim_radius:.4g} m holds {layers} marker layer(s) "
            f"(the kernel needs {MIN_BCE_LAYERS})"
        )
    if wheel.has_grousers and grouser_layer_heights(wheel, spacing).size == 0:
        problems.append(
            f"grousers {wheel.grouser_height:.4g} m tall are under d0/2 = {0.5 * spacing:.4g} m "
            "and have no markers"
        )
    if not problems:
        return None
    return f"wheel under-resolved at d0 = {spacing:g} m: " + "; ".join(problems)


def warn_if_unresolved(
    wheel: WheelDesign, spacing: float, placement: str = "on_surface"
) -> str | None:
    """:func:`resolution_warning` of ``wheel`` at ``spacing`` [m] with the markers'
    ``placement``, also issued as a :class:`ResolutionWarning` when not None (for the
    caller's caller)."""
    message = resolution_warning(wheel, spacing, placement)
    if message is not None:
        warnings.warn(message, ResolutionWarning, stacklevel=3)
    return message
