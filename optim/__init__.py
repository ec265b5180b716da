"""Bayesian co-design of rover wheels and steering on top of :mod:`rover_terrain_env`.

Nothing here imports Taichi; evaluations go through ``rover_terrain_env.evaluate``.
"""
