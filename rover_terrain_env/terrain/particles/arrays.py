"""Particle arrays of the terrain, as Taichi ndarrays that grow but never recompile kernels.

Two sets of per-particle arrays are kept:

* :class:`StorageArrays` holds every particle in insertion order ``[soil | walls | markers]``;
  it is the canonical state (what ``positions()`` returns, what snapshots copy).
* :class:`WorkingArrays` holds the extended-active particles, sorted by grid cell for memory
  locality, plus the RK2 stage copies, the time derivatives and the CSR neighbour list. Only
  these are searched and integrated; results are scattered back to storage on demand.

Rigid-body markers additionally have :class:`MarkerArrays` (body-frame offset, prescribed
velocity and acceleration). Stress is the symmetric Cauchy stress, tension positive, stored as
6-vectors ``(xx, yy, zz, xy, xz, yz)`` [Pa]. All floats are float32.
"""

import taichi as ti

#: particle type codes
SOIL = 0
WALL = 1
BODY = 2
ESCAPED = 3

vec6 = ti.types.vector(6, ti.f32)

GROWTH = 1.25  # capacity growth factor for reallocations [-]
PAIR_GROWTH = 1.02  # the same for the neighbour-list array (the lists hold their own room)


def _vec(n: int, dim: int) -> ti.Ndarray:
    return ti.ndarray(dtype=ti.types.vector(dim, ti.f32), shape=max(n, 1))


def _scalar(n: int, dtype) -> ti.Ndarray:
    return ti.ndarray(dtype=dtype, shape=max(n, 1))


def nbytes(arrays: dict[str, ti.Ndarray]) -> int:
    """Total bytes held by a dict of ndarrays."""
    return sum(arr._get_element_size() * arr._get_nelement() for arr in arrays.values())


class StorageArrays:
    """Canonical state of ``n`` particles (insertion order).

    x: ``n x 3`` positions [m]; v: ``n x 3`` velocities [m/s]; sig: ``n x 6`` stress [Pa];
    rho: ``n`` density [kg/m^3]; typ: ``n`` type code; act: ``n`` active flag (1/0);
    key, rank: ``n`` cell key and in-cell rank of the last sort (scratch); count: ``n``
    neighbour-list length at the last rebuild (-1: none), which sizes the next one.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.x = _vec(n, 3)
        self.v = _vec(n, 3)
        self.sig = _vec(n, 6)
        self.rho = _scalar(n, ti.f32)
        self.typ = _scalar(n, ti.i8)
        self.act = _scalar(n, ti.i8)
        self.key = _scalar(n, ti.i32)
        self.rank = _scalar(n, ti.i32)
        self.count = _scalar(n, ti.i32)
        self.count.fill(-1)

    def arrays(self) -> dict[str, ti.Ndarray]:
        names = ("x", "v", "sig", "rho", "typ", "act", "key", "rank", "count")
        return {k: getattr(self, k) for k in names}


class MarkerArrays:
    """Rigid-body markers, ``m`` of them, stored after soil and walls.

    local: ``m x 3`` offsets in the body frame [m]; kin: ``m x 3`` body-frame points [m] whose
    rigid motion each marker prescribes (its velocity point: the marker itself unless
    ``settings.body_velocity`` is "surface" and the body gave points); body: ``m`` body id;
    vel, acc: ``m x 3`` prescribed rigid velocity [m/s] and acceleration [m/s^2] in the world
    frame.
    """

    def __init__(self, m: int) -> None:
        self.m = m
        self.local = _vec(m, 3)
        self.kin = _vec(m, 3)
        self.body = _scalar(m, ti.i32)
        self.vel = _vec(m, 3)
        self.acc = _vec(m, 3)

    def arrays(self) -> dict[str, ti.Ndarray]:
        return {k: getattr(self, k) for k in ("local", "kin", "body", "vel", "acc")}


class WorkingArrays:
    """Sorted extended-active particles with room for ``capacity`` of them.

    Same meaning as storage for x, v, sig, rho, typ, act; x0, v0, sig0, rho0 are the state at
    the start of the RK2 step; acc [m/s^2] the acceleration of each body marker by the soil
    (the soil's own derivatives never leave the stage kernel); src the storage index; rec the
    packed pair records (:mod:`rover_terrain_env.terrain.particles.records`); xr the
    position at the last neighbour rebuild [m]; list i is ``nbr[nbr_start[i]:nbr_stop[i]]``
    (``nbr_start`` has ``capacity + 1`` entries; room may be left up to ``nbr_start[i + 1]``);
    nbr_end the end of the part of each list the pair loops use (the pairs within the step
    radius come first, see ``grid.tighten_list``).
    """

    def __init__(self, capacity: int, pair_capacity: int) -> None:
        self.capacity = capacity
        n = capacity
        self.x, self.v, self.x0, self.v0 = (_vec(n, 3) for _ in range(4))
        self.sig, self.sig0 = _vec(n, 6), _vec(n, 6)
        self.rho, self.rho0 = _scalar(n, ti.f32), _scalar(n, ti.f32)
        self.acc, self.xr = _vec(n, 3), _vec(n, 3)
        self.typ, self.act = _scalar(n, ti.i8), _scalar(n, ti.i8)
        self.src = _scalar(n, ti.i32)
        self.rec = _vec(n, 16)
        self.nbr_start = _scalar(n + 1, ti.i32)
        self.nbr_stop = _scalar(n, ti.i32)
        self.nbr_end = _scalar(n, ti.i32)
        self.pair_capacity = pair_capacity
        self.nbr = _scalar(pair_capacity, ti.i32)

    def grow_pairs(self, pairs: int) -> None:
        """Make room for at least ``pairs`` neighbour entries."""
        if pairs > self.pair_capacity:
            self.pair_capacity = int(pairs * PAIR_GROWTH) + 1
            self.nbr = _scalar(self.pair_capacity, ti.i32)

    def arrays(self) -> dict[str, ti.Ndarray]:
        names = (
            "x",
            "v",
            "x0",
            "v0",
            "sig",
            "sig0",
            "rho",
            "rho0",
            "acc",
            "xr",
            "typ",
            "act",
            "src",
            "rec",
            "nbr_start",
            "nbr_stop",
            "nbr_end",
            "nbr",
        )
        return {k: getattr(self, k) for k in names}


@ti.func
def raise_to(target: ti.template(), index: ti.i32, value: ti.f32):
    """target[index] = max(target[index], value), with an atomic only when the value may
    raise it: the plain read keeps the cache line shared, so a reduction over many particles
    into one entry does not serialise the threads (same result as a bare atomic_max)."""
    if value > target[index]:
        ti.atomic_max(target[index], value)


@ti.func
def lower_to(target: ti.template(), index: ti.i32, value: ti.f32):
    """target[index] = min(target[index], value); see :func:`raise_to`."""
    if value < target[index]:
        ti.atomic_min(target[index], value)


# Kernel argument annotations for the arrays above.
V3 = ti.types.ndarray(dtype=ti.math.vec3, ndim=1)
V6 = ti.types.ndarray(dtype=vec6, ndim=1)
F1 = ti.types.ndarray(dtype=ti.f32, ndim=1)
I1 = ti.types.ndarray(dtype=ti.i32, ndim=1)
B1 = ti.types.ndarray(dtype=ti.i8, ndim=1)
