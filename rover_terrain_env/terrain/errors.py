"""Exceptions raised by the terrain solver."""

from __future__ import annotations


class TerrainDivergenceError(RuntimeError):
    """The SPH state blew up: non-finite values, runaway speeds or soil leaving the domain.

    The message names what diverged (quantity, bound, count) and where (particle index and
    world position [m]); ``time`` is the simulated time [s] of the failed step.
    """

    def __init__(self, message: str, time: float) -> None:
        super().__init__(f"{message} (t = {time:.6g} s)")
        self.time = time
