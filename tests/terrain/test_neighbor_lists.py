"""Neighbour lists against a brute-force search (the cell grid, tiling and list room), and the
activity flags of active domains against a numpy box test.

The lists are internal to the solver, so this test reads the working arrays directly. Exact
set equality is the only acceptable tolerance: a missing pair silently drops a force.
"""

import numpy as np
import pytest

from rover_terrain_env.terrain import CRMTerrain, SPHSettings
from rover_terrain_env.terrain.state import BODY, SOIL

SPACING = 0.04


def _terrain(seed: int) -> CRMTerrain:
    """A jittered bed in a container with one spherical body half buried."""
    terrain = CRMTerrain(spacing=SPACING, arch="cpu", settings=SPHSettings())
    terrain.add_soil_box((0.0, 0.0, 0.0), (0.8, 0.4, 0.16))
    terrain.add_container((0.0, 0.0, 0.0), (0.8, 0.4, 0.24))
    shell = np.random.default_rng(seed).normal(size=(300, 3))
    shell *= 0.1 / np.linalg.norm(shell, axis=1, keepdims=True)
    body = terrain.add_body(shell)
    terrain.set_body_state(body, (0.4, 0.2, 0.16), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0))
    terrain.step()
    return terrain


def _lists_by_storage(terrain: CRMTerrain) -> dict[int, set[int]]:
    work, n = terrain._work, terrain._n_work
    start, stop = work.nbr_start.to_numpy(), work.nbr_stop.to_numpy()
    nbr, src = work.nbr.to_numpy(), work.src.to_numpy()[:n]
    return {int(src[i]): {int(src[j]) for j in nbr[start[i] : stop[i]]} for i in range(n)}


def _brute_force(terrain: CRMTerrain) -> dict[int, set[int]]:
    work, n = terrain._work, terrain._n_work
    x = work.xr.to_numpy()[:n].astype(np.float64)  # positions the lists were built from
    typ, src = work.typ.to_numpy()[:n], work.src.to_numpy()[:n]
    radius2 = float(terrain._search.radius) ** 2
    expected = {}
    for i in range(n):
        near = np.nonzero(np.sum((x - x[i]) ** 2, axis=1) < radius2)[0]
        near = near[near != i]
        near = near[typ[near] == SOIL] if typ[i] != SOIL else near
        expected[int(src[i])] = {int(src[j]) for j in near}
    return expected


@pytest.mark.parametrize("room", [None, 1])
def test_lists_hold_exactly_the_pairs_within_the_radius(room):
    """Every particle (soil, wall, body marker) lists exactly its allowed neighbours within
    2h, whether the reserved room fits (a second rebuild sizes it from the first) or every
    list overflows (room 1 for lists without history: the exact count-and-refill path)."""
    terrain = _terrain(seed=3)
    terrain._sync_storage()
    x = terrain._store.x.to_numpy()
    jitter = np.random.default_rng(4).normal(0.0, 0.2 * SPACING, (terrain.num_soil, 3))
    x[: terrain.num_soil] += jitter
    terrain._store.x.from_numpy(x)
    terrain._working_valid = False  # regather the jittered positions
    if room is not None:
        terrain._search.default_room = room
        terrain._store.count.fill(-1)
    for _ in range(2):  # the second rebuild reserves room from the first one's lengths
        terrain._force_rebuild = True
        terrain.step()
        got, want = _lists_by_storage(terrain), _brute_force(terrain)
        assert got.keys() == want.keys()
        assert all(got[k] == want[k] for k in want)
    kinds = terrain._work.typ.to_numpy()[: terrain._n_work]
    assert np.any(kinds == BODY) and np.any(kinds == SOIL)


def test_active_domains_flag_exactly_the_particles_in_their_boxes():
    """Two bodies at opposite ends of a bed: the soil integrated is the soil inside either
    box, the working set holds the soil inside either box inflated by ``active_margin * h``,
    exactly as a numpy box test finds them (the kernel tests the boxes only inside one box
    around both, which here also holds soil in neither)."""
    terrain = CRMTerrain(spacing=SPACING, arch="cpu", settings=SPHSettings())
    terrain.add_soil_box((0.0, 0.0, 0.0), (1.2, 0.4, 0.16))
    terrain.add_container((0.0, 0.0, 0.0), (1.2, 0.4, 0.24))
    centres = np.array([[0.2, 0.2, 0.2], [1.0, 0.14, 0.2]])  # box faces off the lattice
    for centre in centres:
        body = terrain.add_body(np.array([[0.0, 0.0, 0.0]]))
        terrain.set_body_state(body, centre, (1, 0, 0, 0), (0, 0, 0), (0, 0, 0))
    size = np.array([0.26, 0.22, 0.3])
    terrain.set_active_domain(size)
    terrain.step()

    work, n = terrain._work, terrain._n_work
    src, typ = work.src.to_numpy()[:n], work.typ.to_numpy()[:n]
    soil = typ == SOIL
    working_soil = np.zeros(terrain.num_soil, bool)
    working_soil[src[soil]] = True
    # positions the flags were computed from: frozen soil has not moved, the rest is in xr
    x = terrain._store.x.to_numpy()[: terrain.num_soil].astype(np.float64)
    x[src[soil]] = work.xr.to_numpy()[:n][soil]

    def inside_any(pad: float) -> np.ndarray:
        half = 0.5 * size + pad
        return np.any([np.all(np.abs(x - c) <= half, axis=1) for c in centres], axis=0)

    active = terrain._store.act.to_numpy()[: terrain.num_soil] == 1
    margin = terrain.settings.active_margin * terrain.h
    assert 0 < active.sum() < 0.5 * terrain.num_soil
    np.testing.assert_array_equal(active, inside_any(0.0))
    np.testing.assert_array_equal(working_soil, inside_any(margin))
