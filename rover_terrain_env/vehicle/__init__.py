"""Vehicle side: parametric wheels (BCE markers, mesh, inertia) and the ARTcar in MuJoCo.

The vehicle knows nothing of SPH: the coupler reads :meth:`Rover.wheel_states` and feeds
terrain wrenches back through :meth:`Rover.set_wheel_wrenches`. Importing this package does
not import MuJoCo or trimesh; :class:`Rover` and :func:`wheel_mesh` load them on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rover_terrain_env.vehicle.art_car import RoverParams
from rover_terrain_env.vehicle.inertia import WheelInertia
from rover_terrain_env.vehicle.markers import (
    MARKER_PLACEMENTS,
    wheel_markers,
    wheel_velocity_points,
)
from rover_terrain_env.vehicle.mjcf import WHEEL_ORDER
from rover_terrain_env.vehicle.wheel import (
    DESIGN_KEYS,
    STUDY_BOUNDS,
    STUDY_LANDMARKS,
    WheelDesign,
)

if TYPE_CHECKING:
    from rover_terrain_env.vehicle.mesh import wheel_mesh
    from rover_terrain_env.vehicle.rover import ChassisState, Rover

_LAZY = {
    "Rover": "rover_terrain_env.vehicle.rover",
    "ChassisState": "rover_terrain_env.vehicle.rover",
    "wheel_mesh": "rover_terrain_env.vehicle.mesh",
}

__all__ = [
    "DESIGN_KEYS",
    "MARKER_PLACEMENTS",
    "STUDY_BOUNDS",
    "STUDY_LANDMARKS",
    "WHEEL_ORDER",
    "ChassisState",
    "Rover",
    "RoverParams",
    "WheelDesign",
    "WheelInertia",
    "wheel_markers",
    "wheel_mesh",
    "wheel_velocity_points",
]


def __getattr__(name: str) -> Any:
    """Import MuJoCo / trimesh users only when asked for."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
