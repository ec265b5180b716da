"""Uniform cell grid: activity flags, counting sort by cell, reordering, CSR neighbour lists.

One rebuild (docs/terrain.md §10, done here with a counting sort instead of a radix sort):

1. flag every stored particle active / extended-active (active-domain boxes) and give each
   extended-active particle its cell's sort key (:func:`cell_index`: x-tiles of ``TILE``
   cells, z-y-x inside a tile); count particles per cell with atomics.
   Walls join the extended set only within the list radius of a box: farther ones can be
   the neighbour of no active soil particle (frozen soil has no list);
2. exclusive scan of the counts -> ``cell_start`` (the other particles get the sentinel key
   past the last cell and are not gathered);
3. scatter particle indices into their slots, then sort each cell's slots by storage index so
   the order (and so every floating-point sum) is deterministic;
4. gather the state of the extended-active particles into the working arrays (and their
   pair records) in that order (memory locality for the pair loops);
5. build CSR neighbour lists within ``2h + skin``: reserve room for each list from its
   particle's list length at the last rebuild (plus 1/16 and 4; body markers at least the
   room of a full neighbourhood), scan, and fill; if a list outgrew its room, the fill's
   exact lengths become the room, scan and fill again. The first build counts exactly
   before its only fill. List i is
   ``nbr[nbr_start[i]:nbr_stop[i]]`` (room may be left up to ``nbr_start[i + 1]``).
   BCE markers list only soil neighbours; frozen (extended but inactive) soil lists none.

Between rebuilds, stage 1 of a step moves the pairs that can come within 2h during the step
to the front of each list (:func:`tighten_list`), so the pair loops skip most of the skin.
Whether the lists may be reused at all is decided against this grid too
(:mod:`~rover_terrain_env.terrain.neighbors.list_reuse`).

Cells are cubes of half the list radius, searched +-2 cells around a particle's own cell.
Particles outside the grid are clamped into the border cells, which keeps the search exact:
a neighbour within the radius of a clamped particle is always in the clamped 5 x 5 x 5 block
(the row pruning measures from the particle clamped into the grid). The tiled order serves
the pair records' locality (docs/terrain.md §14.3).
"""

import taichi as ti

from rover_terrain_env.terrain.particles.arrays import B1, BODY, ESCAPED, F1, I1, SOIL, V3, V6, WALL
from rover_terrain_env.terrain.particles.records import R16, kind, make_record, position
from rover_terrain_env.terrain.runtime import small_loops_serial

CELL_REACH = 2  # cells per list radius: cells are radius / 2, searched +-2 cells
TILE = 16  # cells per x-tile of the sort order [-]; the grid's x size is a multiple of it


@ti.func
def cell_coords(p: ti.math.vec3, lo: ti.math.vec3, cell: ti.f32, dims: ti.math.ivec3):
    c = ti.cast(ti.floor((p - lo) / cell), ti.i32)
    return ti.max(ti.min(c, dims - 1), 0)


@ti.func
def cell_index(c: ti.math.ivec3, dims: ti.math.ivec3) -> ti.i32:
    """Sort key of a cell: x-tiles of ``TILE`` cells, in each tile z, then y, then x.

    Within a tile an x-row of cells is one contiguous key range. Tiling keeps the particles
    of a neighbourhood close in memory: with a plain x-fastest order, neighbours one y-row
    apart are ``nx`` cells apart and the pair loops' working set outgrows the cache.
    """
    return (((c[0] // TILE) * dims[2] + c[2]) * dims[1] + c[1]) * TILE + c[0] % TILE


@ti.func
def inside(p: ti.math.vec3, lo: ti.math.vec3, hi: ti.math.vec3) -> ti.i32:
    return ti.cast((p >= lo).all() and (p <= hi).all(), ti.i32)


@ti.kernel
def flag_and_count(
    x: V3,
    v: V3,
    typ: B1,
    act: B1,
    key: I1,
    rank: I1,
    n: ti.i32,
    lo: ti.math.vec3,
    cell: ti.f32,
    dims: ti.math.ivec3,
    box_lo: V3,
    box_hi: V3,
    nbox: ti.i32,
    use_boxes: ti.i32,
    margin: ti.f32,
    wall_margin: ti.f32,
    reach_lo: ti.math.vec3,
    reach_hi: ti.math.vec3,
    counts: I1,
):
    """Activity flags and per-cell counts (step 1 of the module docstring).

    ``reach_lo``, ``reach_hi``: a box holding every active box inflated by ``margin``
    (``wall_margin`` <= ``margin``); the per-box tests run only inside it, which spares most
    of a long rover patch the loop over boxes.
    """
    sentinel = dims[0] * dims[1] * dims[2]
    for c in range(sentinel + 2):  # zero the counts first (separate task, same launch)
        counts[c] = 0
    for i in range(n):
        t = ti.cast(typ[i], ti.i32)
        is_ext = 1
        is_act = 1
        if t == ESCAPED:
            is_ext = 0
            is_act = 0
        elif use_boxes == 1 and t != BODY:
            is_ext = 0
            is_act = 0
            p = x[i]
            if inside(p, reach_lo, reach_hi) == 1:
                reach = wall_margin if t == WALL else margin
                for b in range(nbox):
                    is_act = ti.max(is_act, inside(p, box_lo[b], box_hi[b]))
                    is_ext = ti.max(is_ext, inside(p, box_lo[b] - reach, box_hi[b] + reach))
        if t == SOIL and is_act == 0:
            v[i] = ti.math.vec3(
                0.0
            )  # Chrono zeroes the velocity of inactive soil (docs/terrain.md §11)
        act[i] = ti.cast(is_act, ti.i8)
        k = sentinel
        if is_ext == 1:  # the others are never gathered: no count (one hot bin otherwise)
            k = cell_index(cell_coords(x[i], lo, cell, dims), dims)
            rank[i] = ti.atomic_add(counts[k], 1)
        key[i] = k


@ti.kernel
def scatter_slots(key: I1, rank: I1, n: ti.i32, cell_start: I1, sentinel: ti.i32, src: I1):
    for i in range(n):
        k = key[i]
        if k < sentinel:
            src[cell_start[k] + rank[i]] = i


@ti.kernel
def sort_cells(src: I1, cell_start: I1, ncells: ti.i32):
    for c in range(ncells):
        lo = cell_start[c]
        hi = cell_start[c + 1]
        for a in range(lo + 1, hi):
            item = src[a]
            b = a - 1
            while b >= lo and src[b] > item:
                src[b + 1] = src[b]
                b -= 1
            src[b + 1] = item


@ti.kernel
def gather(
    src: I1,
    n: ti.i32,
    x: V3,
    v: V3,
    sig: V6,
    rho: F1,
    typ: B1,
    act: B1,
    wx: V3,
    wv: V3,
    wsig: V6,
    wrho: F1,
    wtyp: B1,
    wact: B1,
    wxr: V3,
    wrec: R16,
):
    for s in range(n):
        i = src[s]
        wx[s] = x[i]
        wxr[s] = x[i]
        wv[s] = v[i]
        wsig[s] = sig[i]
        wrho[s] = rho[i]
        wtyp[s] = typ[i]
        wact[s] = act[i]
        wrec[s] = make_record(x[i], v[i], sig[i], rho[i], ti.cast(typ[i], ti.i32))


@ti.kernel
def scatter_back(
    src: I1,
    n: ti.i32,
    wx: V3,
    wv: V3,
    wsig: V6,
    wrho: F1,
    wtyp: B1,
    x: V3,
    v: V3,
    sig: V6,
    rho: F1,
    typ: B1,
):
    for s in range(n):
        t = ti.cast(wtyp[s], ti.i32)
        if t == SOIL or t == ESCAPED:  # noqa: SIM109 (Taichi has no `in`)
            i = src[s]
            x[i] = wx[s]
            v[i] = wv[s]
            sig[i] = wsig[s]
            rho[i] = wrho[s]
            typ[i] = wtyp[s]


@ti.func
def gap(p: ti.f32, start: ti.f32, cell: ti.f32) -> ti.f32:
    """Distance along one axis from the coordinate p to the cell [start, start + cell]."""
    return ti.max(0.0, ti.max(start - p, p - start - cell))


@ti.func
def row_segment(
    first: ti.i32, last: ti.i32, cy: ti.i32, cz: ti.i32, dims: ti.math.ivec3, cell_start: I1
) -> ti.math.ivec3:
    """The cells ``first`` .. stop of the x-row (cy, cz), stop = ``last`` or the end of
    first's x-tile if that comes sooner: (begin, end, stop), their particles being the
    sorted slots begin .. end - 1 (one contiguous range, see :func:`cell_index`)."""
    stop = ti.min(last, first - first % TILE + TILE - 1)
    begin = cell_start[cell_index(ti.math.ivec3(first, cy, cz), dims)]
    end = cell_start[cell_index(ti.math.ivec3(stop, cy, cz), dims) + 1]
    return ti.math.ivec3(begin, end, stop)


@ti.func
def needs_list(t: ti.i32, a: ti.i32) -> ti.i32:
    return ti.cast((t == SOIL and a == 1) or t == WALL or t == BODY, ti.i32)  # noqa: SIM109


@ti.func
def pair_allowed(ti_: ti.i32, tj: ti.i32) -> ti.i32:
    return ti.cast(tj != ESCAPED, ti.i32) if ti_ == SOIL else ti.cast(tj == SOIL, ti.i32)


@ti.func
def visit_neighbors(
    i: ti.i32,
    rec: R16,
    lo: ti.math.vec3,
    cell: ti.f32,
    dims: ti.math.ivec3,
    cell_start: I1,
    radius2: ti.f32,
    nbr_start: I1,
    nbr: I1,
    write: ti.template(),
) -> ti.i32:
    """Count (or write, as far as the reserved room ``nbr_start[i + 1]`` allows) the
    neighbours of i within the list radius; returns how many there are.

    Cells are half the radius, so the candidates lie in the 5 x 5 x 5 block around i's cell;
    each x-row of that block is one contiguous range of sorted particles per x-tile it
    crosses (at most two), and rows whose y-z distance from i exceeds the radius are skipped.
    Positions and types come from the pair records (one cache line per candidate).
    """
    xi = position(rec[i])
    t = kind(rec[i])
    c = cell_coords(xi, lo, cell, dims)
    # clamping into the grid is 1-Lipschitz, so cell distances from the clamped point never
    # exceed the true distance to a (clamped) neighbour
    xc = ti.min(ti.max(xi, lo), lo + dims * cell)
    lo_c = ti.max(c - CELL_REACH, 0)
    hi_c = ti.min(c + CELL_REACH, dims - 1)
    count = 0
    base = 0
    limit = 0
    if ti.static(write):
        base = nbr_start[i]
        limit = nbr_start[i + 1]
    for cz in range(lo_c[2], hi_c[2] + 1):
        dz = gap(xc[2], lo[2] + cz * cell, cell)
        for cy in range(lo_c[1], hi_c[1] + 1):
            dy = gap(xc[1], lo[1] + cy * cell, cell)
            if dy * dy + dz * dz < radius2:
                # the row's cells lo_c[0]..hi_c[0]: one contiguous range per x-tile (<= 2)
                first = lo_c[0]
                for _ in range(2):
                    if first <= hi_c[0]:
                        seg = row_segment(first, hi_c[0], cy, cz, dims, cell_start)
                        for j in range(seg[0], seg[1]):
                            if j != i and pair_allowed(t, kind(rec[j])) == 1:
                                d = xi - position(rec[j])
                                if d.dot(d) < radius2:
                                    if ti.static(write):  # noqa: SIM102 (compile-time)
                                        if base + count < limit:  # reserved room only
                                            nbr[base + count] = j
                                    count += 1
                        first = seg[2] + 1
    return count


@ti.kernel
def count_neighbors(
    rec: R16,
    act: B1,
    n: ti.i32,
    lo: ti.math.vec3,
    cell: ti.f32,
    dims: ti.math.ivec3,
    cell_start: I1,
    radius2: ti.f32,
    nbr_start: I1,
    nbr: I1,
):
    for i in range(n):
        count = 0
        if needs_list(kind(rec[i]), ti.cast(act[i], ti.i32)) == 1:
            count = visit_neighbors(
                i, rec, lo, cell, dims, cell_start, radius2, nbr_start, nbr, False
            )
        nbr_start[i] = count
    nbr_start[n] = 0


@ti.kernel
def reserve_lists(
    rec: R16,
    act: B1,
    src: I1,
    n: ti.i32,
    last_count: I1,
    default_room: ti.i32,
    nbr_start: I1,
):
    """Room for each list before the scan: the particle's list length at the last rebuild
    plus 1/16 and 4 entries, or ``default_room`` if it had none (``last_count`` < 0).

    A body marker gets at least ``default_room``: a wheel turns markers with no soil around
    them at one rebuild into the soil by the next (the cause of nearly every overflow in a
    rover episode), and markers are few.
    """
    ti.loop_config(serialize=ti.static(small_loops_serial()))
    for i in range(n):
        room = 0
        t = kind(rec[i])
        if needs_list(t, ti.cast(act[i], ti.i32)) == 1:
            last = last_count[src[i]]
            room = default_room if last < 0 else last + last // 16 + 4
            if t == BODY:
                room = ti.max(room, default_room)
        nbr_start[i] = room
    nbr_start[n] = 0


@ti.kernel
def fill_neighbors(
    rec: R16,
    act: B1,
    n: ti.i32,
    lo: ti.math.vec3,
    cell: ti.f32,
    dims: ti.math.ivec3,
    cell_start: I1,
    radius2: ti.f32,
    nbr_start: I1,
    nbr: I1,
    nbr_stop: I1,
    nbr_end: I1,
    overflow: I1,
):
    """Write every list into its room: nbr_stop = nbr_end = start + length, the length
    counted in full even past the room; ``overflow[0]`` counts the lists longer than their
    room (then the caller makes those lengths the room and refills)."""
    overflow[0] = 0
    for i in range(n):
        count = 0
        if needs_list(kind(rec[i]), ti.cast(act[i], ti.i32)) == 1:
            count = visit_neighbors(
                i, rec, lo, cell, dims, cell_start, radius2, nbr_start, nbr, True
            )
        if nbr_start[i] + count > nbr_start[i + 1]:
            ti.atomic_add(overflow[0], 1)
        nbr_stop[i] = nbr_start[i] + count
        nbr_end[i] = nbr_stop[i]


@ti.kernel
def room_from_lengths(n: ti.i32, nbr_start: I1, nbr_stop: I1):
    """After a fill that overflowed: each list's exact length (the fill counts past its room,
    ``nbr_stop - nbr_start``) becomes its room in ``nbr_start``, ready for the scan."""
    ti.loop_config(serialize=ti.static(small_loops_serial()))
    for i in range(n):
        nbr_start[i] = nbr_stop[i] - nbr_start[i]
    nbr_start[n] = 0


@ti.kernel
def record_counts(
    rec: R16, act: B1, src: I1, n: ti.i32, nbr_start: I1, nbr_stop: I1, last_count: I1
):
    """Remember each list's length by storage index for the next :func:`reserve_lists`
    (-1 for particles without a list: frozen soil may be active next time)."""
    ti.loop_config(serialize=ti.static(small_loops_serial()))
    for i in range(n):
        length = -1
        if needs_list(kind(rec[i]), ti.cast(act[i], ti.i32)) == 1:
            length = nbr_stop[i] - nbr_start[i]
        last_count[src[i]] = length


#: a ``reach`` of :func:`list_end` that never switches to the whole lists [m]
UNLIMITED_REACH = 1.0e30


@ti.func
def list_end(i: ti.i32, nbr_stop: I1, nbr_end: I1, moved: F1, reach: ti.f32) -> ti.i32:
    """End of the part of i's list a pair loop visits: the tightened front while the soil has
    moved at most ``reach`` [m] since :func:`tighten_list` (``moved[0]``), else all of it."""
    end = nbr_end[i]
    if moved[0] > reach:
        end = nbr_stop[i]
    return end


@ti.func
def tighten_list(
    i: ti.i32,
    xi: ti.math.vec3,
    rec: ti.template(),
    nbr: ti.template(),
    begin: ti.i32,
    stop: ti.i32,
    radius2: ti.f32,
    nbr_end: ti.template(),
) -> ti.i32:
    """Reorder the list ``nbr[begin:stop]`` of particle i (at ``xi`` [m]) in place so the
    neighbours closer than sqrt(radius2) [m] come first, in their previous relative order, set
    ``nbr_end[i]`` to the end of that part and return it. Positions come from the pair
    records; a pass calls it for its own particle just before summing over the front, so the
    records are in cache and the contributing pairs are summed in the order of the full list.
    """
    front = begin
    for p in range(begin, stop):
        j = nbr[p]
        d = xi - position(rec[j])
        if d.dot(d) < radius2:
            nbr[p] = nbr[front]
            nbr[front] = j
            front += 1
    nbr_end[i] = front
    return front


@ti.func
def visited_end(
    i: ti.i32,
    xi: ti.math.vec3,
    rec: ti.template(),
    nbr: ti.template(),
    nbr_start: ti.template(),
    nbr_stop: ti.template(),
    nbr_end: ti.template(),
    moved: ti.template(),
    reach: ti.f32,
    tight2: ti.f32,
) -> ti.i32:
    """End of the part of i's list (at ``xi`` [m]) that a pass sums over from
    ``nbr_start[i]``: with ``tight2`` > 0 [m^2] (stage 1 between rebuilds) the list is first
    tightened to that squared radius (:func:`tighten_list`) and its new front is used, else
    :func:`list_end` decides."""
    end = 0
    if tight2 > 0.0:
        end = tighten_list(i, xi, rec, nbr, nbr_start[i], nbr_stop[i], tight2, nbr_end)
    else:
        end = list_end(i, nbr_stop, nbr_end, moved, reach)
    return end
