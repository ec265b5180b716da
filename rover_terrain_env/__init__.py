"""rover-crm simulator: CRM (SPH) granular terrain in Taichi, a MuJoCo rover, and ``RoverCRM-v0``.

Importing this package is cheap: it registers ``RoverCRM-v0`` with Gymnasium, and Taichi is
initialised only when a terrain is built.
"""

import gymnasium

from rover_terrain_env._version import __version__

__all__ = ["__version__", "evaluate", "set_vector_designs"]

ENV_ID = "RoverCRM-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="rover_terrain_env.env:RoverCRMEnv",
        # Time limits are in simulated seconds (``max_episode_time``), set by the env itself.
        max_episode_steps=None,
    )


def __getattr__(name: str) -> object:
    """Import ``evaluate`` / ``set_vector_designs`` (and the simulator) on first access."""
    if name == "evaluate":
        from rover_terrain_env.episode import evaluate

        return evaluate
    if name == "set_vector_designs":
        from rover_terrain_env.env import set_vector_designs

        return set_vector_designs
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
