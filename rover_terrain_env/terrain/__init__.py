"""CRM granular terrain solved with SPH in Taichi (Chrono::CRM formulation, crm.md).

Public API: :class:`CRMTerrain`, :class:`Soil`, :class:`SPHSettings`, :class:`TerrainState`,
:class:`TerrainDivergenceError`. Importing this package initialises nothing; Taichi starts when
the first terrain is built.
"""

from rover_terrain_env.terrain.errors import TerrainDivergenceError
from rover_terrain_env.terrain.settings import SPHSettings
from rover_terrain_env.terrain.snapshot import TerrainState
from rover_terrain_env.terrain.soil import Soil
from rover_terrain_env.terrain.solver import CRMTerrain

__all__ = ["CRMTerrain", "SPHSettings", "Soil", "TerrainDivergenceError", "TerrainState"]
