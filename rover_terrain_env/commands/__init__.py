"""Subcommands of ``rover-crm`` that belong to the simulator (see :mod:`rover_terrain_env.cli`)."""
