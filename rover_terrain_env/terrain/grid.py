"""Uniform cell grid: activity flags, counting sort by cell, reordering, CSR neighbour lists.

One rebuild (crm.md §1.4, done here with a counting sort instead of a radix sort):

1. flag every stored particle active / extended-active (active-domain boxes) and give each
   extended-active particle its linear cell key; count particles per cell with atomics.
   Walls join the extended set only within the list radius of a box: farther ones can be
   the neighbour of no active soil particle (frozen soil has no list);
2. exclusive scan of the counts -> ``cell_start`` (the other particles go to a final sentinel
   bin and are not gathered);
3. scatter particle indices into their slots, then sort each cell's slots by storage index so
   the order (and so every floating-point sum) is deterministic;
4. gather the state of the extended-active particles into the working arrays in that order
   (memory locality for the pair loops);
5. build CSR neighbour lists within ``2h + skin`` by a count pass, a scan and a fill pass.
   BCE markers list only soil neighbours; frozen (extended but inactive) soil lists none.

Between rebuilds, :func:`tighten_lists` moves the pairs that can come within 2h during the
next step to the front of each list, so the pair loops skip most of the skin.

Cells are cubes of half the list radius, searched +-2 cells around a particle's own cell.
Particles outside the grid are clamped into the border cells, which keeps the search exact:
a neighbour within the radius of a clamped particle is always in the clamped 5 x 5 x 5 block
(the row pruning measures from the particle clamped into the grid).
"""

import taichi as ti

from rover_terrain_env.terrain.state import B1, BODY, ESCAPED, F1, I1, SOIL, V3, V6, WALL

CELL_REACH = 2  # cells per list radius: cells are radius / 2, searched +-2 cells


@ti.func
def cell_coords(p: ti.math.vec3, lo: ti.math.vec3, cell: ti.f32, dims: ti.math.ivec3):
    c = ti.cast(ti.floor((p - lo) / cell), ti.i32)
    return ti.max(ti.min(c, dims - 1), 0)


@ti.func
def cell_index(c: ti.math.ivec3, dims: ti.math.ivec3) -> ti.i32:
    return (c[2] * dims[1] + c[1]) * dims[0] + c[0]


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
    counts: I1,
):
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
            reach = wall_margin if t == WALL else margin
            for b in range(nbox):
                is_act = ti.max(is_act, inside(p, box_lo[b], box_hi[b]))
                is_ext = ti.max(is_ext, inside(p, box_lo[b] - reach, box_hi[b] + reach))
        if t == SOIL and is_act == 0:
            v[i] = ti.math.vec3(0.0)  # Chrono zeroes the velocity of inactive soil (crm.md §6)
        act[i] = ti.cast(is_act, ti.i8)
        k = sentinel
        if is_ext == 1:
            k = cell_index(cell_coords(x[i], lo, cell, dims), dims)
        key[i] = k
        rank[i] = ti.atomic_add(counts[k], 1)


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
def needs_list(t: ti.i32, a: ti.i32) -> ti.i32:
    return ti.cast((t == SOIL and a == 1) or t == WALL or t == BODY, ti.i32)  # noqa: SIM109


@ti.func
def pair_allowed(ti_: ti.i32, tj: ti.i32) -> ti.i32:
    return ti.cast(tj != ESCAPED, ti.i32) if ti_ == SOIL else ti.cast(tj == SOIL, ti.i32)


@ti.func
def visit_neighbors(
    i: ti.i32,
    x: V3,
    typ: B1,
    lo: ti.math.vec3,
    cell: ti.f32,
    dims: ti.math.ivec3,
    cell_start: I1,
    radius2: ti.f32,
    nbr_start: I1,
    nbr: I1,
    write: ti.template(),
) -> ti.i32:
    """Count (or write) the neighbours of i within the list radius.

    Cells are half the radius, so the candidates lie in the 5 x 5 x 5 block around i's cell;
    each x-row of that block is one contiguous range of sorted particles, and rows whose
    y-z distance from i exceeds the radius are skipped.
    """
    xi = x[i]
    t = ti.cast(typ[i], ti.i32)
    c = cell_coords(xi, lo, cell, dims)
    # clamping into the grid is 1-Lipschitz, so row distances from the clamped point never
    # exceed the true distance to a (clamped) neighbour
    xc = ti.min(ti.max(xi, lo), lo + dims * cell)
    lo_c = ti.max(c - CELL_REACH, 0)
    hi_c = ti.min(c + CELL_REACH, dims - 1)
    count = 0
    base = 0
    if ti.static(write):
        base = nbr_start[i]
    for cz in range(lo_c[2], hi_c[2] + 1):
        dz = ti.max(0.0, ti.max(lo[2] + cz * cell - xc[2], xc[2] - lo[2] - (cz + 1) * cell))
        for cy in range(lo_c[1], hi_c[1] + 1):
            dy = ti.max(0.0, ti.max(lo[1] + cy * cell - xc[1], xc[1] - lo[1] - (cy + 1) * cell))
            if dy * dy + dz * dz < radius2:
                first = cell_start[cell_index(ti.math.ivec3(lo_c[0], cy, cz), dims)]
                last = cell_start[cell_index(ti.math.ivec3(hi_c[0], cy, cz), dims) + 1]
                for j in range(first, last):
                    if j != i and pair_allowed(t, ti.cast(typ[j], ti.i32)) == 1:
                        d = xi - x[j]
                        if d.dot(d) < radius2:
                            if ti.static(write):
                                nbr[base + count] = j
                            count += 1
    return count


@ti.kernel
def count_neighbors(
    x: V3,
    typ: B1,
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
        if needs_list(ti.cast(typ[i], ti.i32), ti.cast(act[i], ti.i32)) == 1:
            count = visit_neighbors(
                i, x, typ, lo, cell, dims, cell_start, radius2, nbr_start, nbr, False
            )
        nbr_start[i] = count
    nbr_start[n] = 0


@ti.kernel
def fill_neighbors(
    x: V3,
    typ: B1,
    act: B1,
    n: ti.i32,
    lo: ti.math.vec3,
    cell: ti.f32,
    dims: ti.math.ivec3,
    cell_start: I1,
    radius2: ti.f32,
    nbr_start: I1,
    nbr: I1,
    nbr_end: I1,
):
    for i in range(n):
        if needs_list(ti.cast(typ[i], ti.i32), ti.cast(act[i], ti.i32)) == 1:
            visit_neighbors(i, x, typ, lo, cell, dims, cell_start, radius2, nbr_start, nbr, True)
        nbr_end[i] = nbr_start[i + 1]


@ti.func
def list_end(i: ti.i32, nbr_start: I1, nbr_end: I1, moved: F1, reach: ti.f32) -> ti.i32:
    """End of the part of i's list a pair loop visits: the tightened front while the soil has
    moved at most ``reach`` [m] since :func:`tighten_lists` (``moved[0]``), else all of it."""
    end = nbr_end[i]
    if moved[0] > reach:
        end = nbr_start[i + 1]
    return end


@ti.kernel
def tighten_lists(x: V3, n: ti.i32, nbr_start: I1, nbr: I1, nbr_end: I1, radius2: ti.f32):
    """Reorder each list in place so the neighbours closer than sqrt(radius2) come first (in
    their previous relative order) and set nbr_end to the end of that part."""
    for i in range(n):
        xi = x[i]
        front = nbr_start[i]
        for p in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr[p]
            d = xi - x[j]
            if d.dot(d) < radius2:
                nbr[p] = nbr[front]
                nbr[front] = j
                front += 1
        nbr_end[i] = front
