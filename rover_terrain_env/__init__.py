"""rover-crm simulator: CRM (SPH) granular terrain in Taichi, a MuJoCo rover, and ``RoverCRM-v0``.

Importing this package is cheap: Taichi is initialised only when a terrain is built.
"""

from rover_terrain_env._version import __version__

__all__ = ["__version__"]
