"""Pair records: the state a neighbour contributes to a pair term, packed in one cache line.

The pair loops read, for every neighbour j, its position, velocity, stress, density and type.
Kept in separate arrays these are four or five scattered loads per pair; packed into one
64-byte record per working particle they are one cache line (with the tiled sort order of
:mod:`rover_terrain_env.terrain.neighbors.grid`; the measured gain is in docs/terrain.md §14.3).
Records are a copy: the RK2 stage
advances the separate working arrays, and :func:`pack_records` refreshes the copy before
each stage.

Layout of a record (float32): position [m] 0:3, velocity [m/s] 3:6, stress (xx, yy, zz, xy,
xz, yz) [Pa] 6:12, density [kg/m^3] 12, type code 13 (as a float), 14:16 unused.
"""

import taichi as ti

from rover_terrain_env.terrain.particles.arrays import B1, BODY, ESCAPED, F1, SOIL, V3, V6, vec6

RECORD = ti.types.vector(16, ti.f32)
R16 = ti.types.ndarray(dtype=RECORD, ndim=1)


@ti.func
def position(r: RECORD) -> ti.math.vec3:
    return ti.math.vec3(r[0], r[1], r[2])


@ti.func
def velocity(r: RECORD) -> ti.math.vec3:
    return ti.math.vec3(r[3], r[4], r[5])


@ti.func
def stress(r: RECORD) -> vec6:
    return vec6(r[6], r[7], r[8], r[9], r[10], r[11])


@ti.func
def density(r: RECORD) -> ti.f32:
    return r[12]


@ti.func
def kind(r: RECORD) -> ti.i32:
    return ti.cast(r[13], ti.i32)


@ti.func
def make_record(x: ti.math.vec3, v: ti.math.vec3, s: vec6, rho: ti.f32, t: ti.i32) -> RECORD:
    return RECORD(
        x[0], x[1], x[2], v[0], v[1], v[2], s[0], s[1], s[2], s[3], s[4], s[5], rho, t, 0.0, 0.0
    )


@ti.kernel
def pack_records(x: V3, v: V3, sig: V6, rho: F1, typ: B1, act: B1, n: ti.i32, rec: R16):
    """rec[i] = the record of working particle i, for the i < n whose state can have changed
    since the records were gathered: active soil, escaped soil and body markers (which move).

    Walls and frozen soil keep the record of the gather (the BCE pass rewrites the walls'
    velocity and stress in place), which halves the writes of a rover step.
    """
    for i in range(n):
        t = ti.cast(typ[i], ti.i32)
        if t == BODY or t == ESCAPED or (t == SOIL and act[i] == 1):  # noqa: SIM109 (Taichi)
            rec[i] = make_record(x[i], v[i], sig[i], rho[i], t)
