"""Host side of the neighbour search: grid geometry, scratch arrays and the rebuild sequence.

See :mod:`rover_terrain_env.terrain.grid` for the kernels and the algorithm.
"""

import math

import numpy as np
import taichi as ti

from rover_terrain_env.terrain import grid
from rover_terrain_env.terrain.scan import Scanner
from rover_terrain_env.terrain.state import GROWTH, StorageArrays, WorkingArrays

GRID_PAD_CELLS = 2  # empty cells around the particles' bounding box [-]
GRID_TOP_PAD = 0.3  # extra grid height above the soil for bodies [m]
_REACH_PAD = 1e-4  # [m]: >> the float32 spacing of coordinates below 100 m (7.6e-6 m)
PAIRS_PER_PARTICLE = 16  # first guess of the mean list length [-]; grown to 1.02 x the need


class NeighborSearch:
    """Cell grid over a fixed region plus the sort and neighbour-list scratch.

    Args:
        bbox_lo, bbox_hi: bounding box of the soil and walls [m].
        radius: neighbour-list radius 2h + skin [m]; the cell side is half of it.
        spacing: particle spacing d0 [m] (sizes the room of lists with no history).
    """

    def __init__(
        self, bbox_lo: np.ndarray, bbox_hi: np.ndarray, radius: float, spacing: float
    ) -> None:
        self.radius = float(radius)
        self.cell = float(radius) / grid.CELL_REACH
        pad = GRID_PAD_CELLS * self.cell
        lo = np.asarray(bbox_lo, dtype=np.float64) - pad
        hi = np.asarray(bbox_hi, dtype=np.float64) + pad
        hi[2] += GRID_TOP_PAD
        dims = np.maximum(np.ceil((hi - lo) / self.cell).astype(np.int64), 1)
        dims[0] = -(-dims[0] // grid.TILE) * grid.TILE  # whole x-tiles (grid.cell_index)
        self.lo = ti.math.vec3(*lo.astype(np.float32))
        self.dims = ti.math.ivec3(*(int(d) for d in dims))
        self.num_cells = int(np.prod(dims))
        self.counts = ti.ndarray(dtype=ti.i32, shape=self.num_cells + 2)
        self.overflow = ti.ndarray(dtype=ti.i32, shape=1)
        self.sized = False  # lists built once: later rebuilds reserve room from their lengths
        self.default_room = default_room(self.radius / spacing)
        self.scanner = Scanner()
        self.box_lo = ti.ndarray(dtype=ti.math.vec3, shape=1)
        self.box_hi = ti.ndarray(dtype=ti.math.vec3, shape=1)
        self.lo_host = lo
        self.hi_host = lo + dims * self.cell

    def _set_boxes(self, boxes: np.ndarray) -> int:
        count = len(boxes)
        if count > self.box_lo.shape[0]:
            self.box_lo = ti.ndarray(dtype=ti.math.vec3, shape=count)
            self.box_hi = ti.ndarray(dtype=ti.math.vec3, shape=count)
        if count:
            padded_lo = np.zeros((self.box_lo.shape[0], 3), np.float32)
            padded_hi = np.zeros_like(padded_lo)
            padded_lo[:count] = boxes[:, 0]
            padded_hi[:count] = boxes[:, 1]
            self.box_lo.from_numpy(padded_lo)
            self.box_hi.from_numpy(padded_hi)
        return count

    def rebuild(
        self,
        store: StorageArrays,
        work: WorkingArrays,
        boxes: np.ndarray | None,
        margin: float,
    ) -> tuple[WorkingArrays, int]:
        """Flag, sort and gather the extended-active particles and build their lists.

        Args:
            store: canonical arrays (``store.n`` particles).
            work: working arrays; replaced by larger ones when they are too small.
            boxes: ``b x 2 x 3`` active boxes (lo, hi) [m], or None: every particle active.
            margin: inflation of the boxes for the extended set of soil [m] (walls: the
                list radius, or ``margin`` if that is smaller).

        Returns:
            (working arrays, number of working particles).
        """
        nbox = self._set_boxes(boxes) if boxes is not None else 0
        reach_lo, reach_hi = _reach_of(boxes, margin)
        grid.flag_and_count(
            store.x,
            store.v,
            store.typ,
            store.act,
            store.key,
            store.rank,
            store.n,
            self.lo,
            self.cell,
            self.dims,
            self.box_lo,
            self.box_hi,
            nbox,
            0 if boxes is None else 1,
            margin,
            min(margin, self.radius),
            reach_lo,
            reach_hi,
            self.counts,
        )
        self.scanner.exclusive(self.counts, self.num_cells + 2)
        n_work = int(self.counts[self.num_cells])
        if n_work > work.capacity:
            work = WorkingArrays(int(n_work * GROWTH) + 1, work.pair_capacity)
        grid.scatter_slots(store.key, store.rank, store.n, self.counts, self.num_cells, work.src)
        grid.sort_cells(work.src, self.counts, self.num_cells)
        grid.gather(
            work.src,
            n_work,
            store.x,
            store.v,
            store.sig,
            store.rho,
            store.typ,
            store.act,
            work.x,
            work.v,
            work.sig,
            work.rho,
            work.typ,
            work.act,
            work.xr,
            work.rec,
        )
        radius2 = self.radius**2
        args = (self.lo, self.cell, self.dims, self.counts, radius2, work.nbr_start)

        def fill() -> int:  # scan the room, grow the list array (a new one!) and fill it
            work.grow_pairs(self.scanner.exclusive(work.nbr_start, n_work + 1))
            outputs = (work.nbr, work.nbr_stop, work.nbr_end, self.overflow)
            grid.fill_neighbors(work.rec, work.act, n_work, *args, *outputs)
            return int(self.overflow[0])

        if not self.sized:  # no history: count exactly (room for every list would be large)
            grid.count_neighbors(work.rec, work.act, n_work, *args, work.nbr)
            fill()
            self.sized = True
        else:
            grid.reserve_lists(
                work.rec, work.act, work.src, n_work, store.count, self.default_room,
                work.nbr_start,
            )  # fmt: skip
            if fill():  # a list outgrew its room: the fill counted every list exactly
                grid.room_from_lengths(n_work, work.nbr_start, work.nbr_stop, work.nbr_end)
                fill()
        grid.record_counts(
            work.rec, work.act, work.src, n_work, work.nbr_start, work.nbr_stop, store.count
        )
        return work, n_work

    def nbytes(self) -> int:
        """Bytes of the grid scratch."""
        return 4 * (self.num_cells + 3)


def _reach_of(boxes: np.ndarray | None, margin: float) -> tuple[ti.math.vec3, ti.math.vec3]:
    """Corners of one box around all ``b x 2 x 3`` active boxes inflated by ``margin`` [m]
    (an empty box without boxes), padded by ``_REACH_PAD`` so that float32 rounding of the
    per-box tests never puts a particle outside it."""
    if boxes is None or not len(boxes):
        return ti.math.vec3(0.0), ti.math.vec3(-1.0)
    lo = boxes[:, 0].min(axis=0) - margin - _REACH_PAD
    hi = boxes[:, 1].max(axis=0) + margin + _REACH_PAD
    return ti.math.vec3(*lo.astype(np.float32)), ti.math.vec3(*hi.astype(np.float32))


def default_room(radius_over_spacing: float) -> int:
    """List room for a particle without a previous list: 1.5 x the neighbours within the
    radius on the cubic lattice of the spacing (soil at rest), plus 8."""
    k = math.ceil(radius_over_spacing)
    ticks = np.arange(-k, k + 1)
    grid_points = np.stack(np.meshgrid(ticks, ticks, ticks, indexing="ij"), axis=-1)
    inside = np.sum(grid_points.reshape(-1, 3) ** 2, axis=1) < radius_over_spacing**2
    return math.ceil(1.5 * (np.count_nonzero(inside) - 1)) + 8


def initial_pair_capacity(n: int) -> int:
    """A first neighbour-list size for ``n`` particles (grown on demand)."""
    return math.ceil(n * PAIRS_PER_PARTICLE)
