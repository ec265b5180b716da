"""Shared fixtures for the terrain tests.

The expensive part (settling a bed from zero stress) runs once per session; tests build their
own terrain with :func:`terrain_setups.make_bed` (no recompilation: kernels take ndarrays) and
restore the settled state.
"""

from __future__ import annotations

import pytest
from terrain_setups import SETTLE_TIME, make_bed


@pytest.fixture(scope="session")
def settled_bed():
    """(snapshot, terrain) of the default bed settled for SETTLE_TIME from zero stress."""
    terrain = make_bed()
    terrain.settle(SETTLE_TIME)
    return terrain.snapshot(), terrain
