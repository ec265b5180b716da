"""Time integration kernels: rigid-body markers, RK2 stages (with the divergence check).

Body state rows (``nb x 19`` float32, world frame): position [m] 0:3, quaternion (w, x, y, z)
3:7, linear velocity [m/s] 7:10, angular velocity [rad/s] 10:13, linear acceleration [m/s^2]
13:16, angular acceleration [rad/s^2] 16:19.
"""

import functools
from collections.abc import Callable

import taichi as ti

from rover_terrain_env.terrain import parameter_array as par
from rover_terrain_env.terrain.neighbors.grid import list_end, visited_end
from rover_terrain_env.terrain.particles.arrays import (
    B1,
    BODY,
    ESCAPED,
    F1,
    I1,
    SOIL,
    V3,
    V6,
    raise_to,
)
from rover_terrain_env.terrain.particles.records import R16, position
from rover_terrain_env.terrain.particles.records import kind as kind_of
from rover_terrain_env.terrain.runtime import small_loops_serial
from rover_terrain_env.terrain.sph.forces import marker_acceleration, soil_rhs
from rover_terrain_env.terrain.sph.rheology import return_map

BODY_STATE_WIDTH = 19

BodyState = ti.types.ndarray(dtype=ti.f32, ndim=2)


@ti.func
def body_vec(state: ti.template(), b: ti.i32, col: ti.template()) -> ti.math.vec3:
    return ti.math.vec3(state[b, col], state[b, col + 1], state[b, col + 2])


@ti.func
def rotation(state: ti.template(), b: ti.i32) -> ti.math.mat3:
    q = ti.math.vec4(state[b, 3], state[b, 4], state[b, 5], state[b, 6]).normalized()
    w, qx, qy, qz = q[0], q[1], q[2], q[3]
    return ti.math.mat3(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)],
            [2 * (qx * qy + w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - w * qx)],
            [2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )


@ti.kernel
def place_markers(
    local: V3,
    kin: V3,
    body: I1,
    m: ti.i32,
    state: BodyState,
    offset: ti.i32,
    x: V3,
    vel: V3,
    acc: V3,
    rotational: ti.i32,
):
    """Rigid marker motion: x = p + R r at the marker's body-frame offset r, and at its
    velocity point k (``kin``) v = v_b + w x R k and the acceleration that enters the
    boundary's hydrostatic term: a = a_b + al x R k + w x (w x R k) with ``rotational`` = 1
    (the rigid acceleration), a = a_b with 0 (the body's translation only; docs/terrain.md
    §8.2)."""
    ti.loop_config(serialize=ti.static(small_loops_serial()))
    for k in range(m):
        b = body[k]
        turn = rotation(state, b)
        arm = turn @ kin[k]
        omega = body_vec(state, b, 10)
        x[offset + k] = body_vec(state, b, 0) + turn @ local[k]
        vel[k] = body_vec(state, b, 7) + omega.cross(arm)
        acc[k] = body_vec(state, b, 13)
        if rotational == 1:
            acc[k] += body_vec(state, b, 16).cross(arm) + omega.cross(omega.cross(arm))


@ti.kernel
def refresh_markers(typ: B1, src: I1, n: ti.i32, stored_x: V3, wx: V3):
    """Copy the current marker positions into the working set (between rebuilds)."""
    ti.loop_config(serialize=ti.static(small_loops_serial()))
    for s in range(n):
        if typ[s] == BODY:
            wx[s] = stored_x[src[s]]


@ti.func
def advance_soil(
    i: ti.i32,
    a: ti.math.vec3,
    dsig: ti.template(),
    drho: ti.f32,
    shift: ti.math.vec3,
    free_surface: ti.i32,
    dt: ti.f32,
    first: ti.i32,
    reset_density: ti.i32,
    x: ti.template(),
    v: ti.template(),
    sig: ti.template(),
    rho: ti.template(),
    x0: ti.template(),
    v0: ti.template(),
    sig0: ti.template(),
    rho0: ti.template(),
    prm: ti.template(),
    moved: ti.template(),
):
    """y_i = y0_i + dt f_i for soil particle i, with f its derivatives (:func:`soil_rhs`):
    the position with the current velocity plus the shift, the stress by the mu(I) return
    map. Stage 1 (first = 1) first saves y_i into y0_i and raises ``moved[0]`` to the
    particle's displacement [m]."""
    if first == 1:
        x0[i] = x[i]
        v0[i] = v[i]
        sig0[i] = sig[i]
        rho0[i] = rho[i]
    x[i] = x0[i] + dt * (v[i] + shift)
    if first == 1:
        raise_to(moved, 0, (x[i] - x0[i]).norm())
    v[i] = v0[i] + dt * a
    if reset_density == 1:
        rho[i] = prm[par.RHO0]
    else:
        rho[i] = rho0[i] + dt * drho
    sig[i] = return_map(sig0[i] + dt * dsig, sig0[i], rho[i], dt, free_surface, prm)


@functools.cache
def rk2_stage(first: int, codes: tuple) -> Callable[..., None]:
    """The kernel of one explicit RK2 sub-step of the working set from the saved state y0,
    y = y0 + dt f, compiled for stage ``first`` (1: stage 1, 0: stage 2) and the switches
    ``codes`` = (kernel, bilateral, shifting, free surface, uniform, variable step); uniform
    density is the density reset, so it also keeps every density at rho0. The switches are
    constants of the kernel rather than template arguments so that a compute graph
    (:mod:`rover_terrain_env.terrain.stepping.step_graph`) can launch it.

    Every active soil particle evaluates its derivatives f from the pair records
    (:func:`~rover_terrain_env.terrain.sph.forces.soil_rhs`) and advances at once
    (:func:`advance_soil`): all neighbour state is read from the records, a copy packed
    before the pass, so no particle sees another's update. Stage 1 saves y_n into y0, steps
    dt/2, records in ``moved[0]`` the largest soil displacement of the half step [m] (the
    stage-2 pair loops check it against the tightened lists; stage 1 runs with an unlimited
    ``reach``), restarts the step-size reduction ``dt_min`` and the divergence ``counts``;
    with ``tight2`` > 0 [m^2] it first tightens each particle's list to that radius
    (:func:`~rover_terrain_env.terrain.neighbors.grid.tighten_list`). Stage 2 steps the full dt from
    y_n with the midpoint derivatives and leaves on every body marker its acceleration a_k in
    ``acc`` for the wrench. With ``check`` = 1, stage 2 also runs the divergence check on
    every soil particle it advanced (:func:`check_particle`; ``typ``, ``src``, ``xr`` and
    ``counts`` serve it), which spares a separate pass.
    """
    kind, bilateral, shifting, free_surface, uniform, variable_dt = codes
    reset_density = 1 if uniform else 0

    @ti.kernel
    def stage_kernel(
        rec: R16,
        act: B1,
        n: ti.i32,
        nbr_start: I1,
        nbr_stop: I1,
        nbr_end: I1,
        nbr: I1,
        moved: F1,
        reach: ti.f32,
        tight2: ti.f32,
        x: V3,
        v: V3,
        sig: V6,
        rho: F1,
        x0: V3,
        v0: V3,
        sig0: V6,
        rho0: F1,
        acc: V3,
        dt: ti.f32,
        dt_min: F1,
        typ: B1,
        src: I1,
        xr: V3,
        counts: I1,
        check: ti.i32,
        prm: F1,
    ):
        if ti.static(first == 1):
            moved[0] = 0.0
            dt_min[0] = 1.0e30
            for k in ti.static(range(NUM_COUNTS)):  # the bits of 0.0 are 0
                counts[k] = 0
        limit = prm[par.SPEED_LIMIT]
        lo = ti.math.vec3(prm[par.DOMAIN_LO], prm[par.DOMAIN_LO + 1], prm[par.DOMAIN_LO + 2])
        hi = ti.math.vec3(prm[par.DOMAIN_HI], prm[par.DOMAIN_HI + 1], prm[par.DOMAIN_HI + 2])
        for i in range(n):
            ri = rec[i]
            t = kind_of(ri)
            begin = nbr_start[i]
            if t == SOIL and act[i] == 1:
                end = visited_end(
                    i, position(ri), rec, nbr, nbr_start, nbr_stop, nbr_end, moved, reach, tight2
                )
                a, dsig, drho, shift, surface = soil_rhs(
                    ri,
                    rec,
                    nbr,
                    begin,
                    end,
                    dt_min,
                    prm,
                    kind,
                    bilateral,
                    shifting,
                    free_surface,
                    uniform,
                    variable_dt,
                )
                advance_soil(
                    i,
                    a,
                    dsig,
                    drho,
                    shift,
                    surface,
                    dt,
                    first,
                    reset_density,
                    x,
                    v,
                    sig,
                    rho,
                    x0,
                    v0,
                    sig0,
                    rho0,
                    prm,
                    moved,
                )
                if ti.static(first == 0):  # noqa: SIM102 (compile-time branch)
                    if check == 1:
                        step_speed = (x[i] - x0[i]).norm() / dt
                        check_particle(i, x, v, step_speed, typ, src, xr, lo, hi, limit, counts)
            elif ti.static(first == 0):  # noqa: SIM102 (compile-time branch)
                if t == BODY:
                    end = list_end(i, nbr_stop, nbr_end, moved, reach)
                    acc[i] = marker_acceleration(
                        ri, rec, nbr, begin, end, prm, kind, bilateral, uniform
                    )

    return stage_kernel


@ti.func
def raise_bits_to(target: ti.template(), index: ti.i32, value: ti.f32):
    """target[index] = max(target[index], value) for a finite value >= 0 kept in an int32 array
    as its float32 bit pattern: non-negative IEEE-754 floats order like their bits read as
    integers, so an integer maximum is the float maximum."""
    bits = ti.bit_cast(value, ti.i32)
    if bits > target[index]:
        ti.atomic_max(target[index], bits)


@ti.func
def is_finite(value: ti.f32) -> ti.i32:
    exponent = ti.bit_cast(value, ti.i32) & 0x7F800000
    return ti.cast(exponent != 0x7F800000, ti.i32)


#: entries of the divergence counters (see :func:`check_particle`)
NUM_COUNTS = 8


@ti.kernel
def copy_counts(counts: I1, out: ti.types.ndarray(dtype=ti.i32, ndim=1)):
    """out[:] = counts[:] (:data:`NUM_COUNTS` entries; ``out`` a numpy array) in one serial
    task, cheaper than the parallel copy of ``to_numpy``."""
    ti.loop_config(serialize=True)
    for k in range(NUM_COUNTS):
        out[k] = counts[k]


@ti.func
def check_particle(
    i: ti.i32,
    x: ti.template(),
    v: ti.template(),
    step_speed: ti.f32,
    typ: ti.template(),
    src: ti.template(),
    xr: ti.template(),
    domain_lo: ti.math.vec3,
    domain_hi: ti.math.vec3,
    limit: ti.f32,
    counts: ti.template(),
):
    """Count active soil particle i if non-finite, faster than ``limit`` [m/s] or out of the
    domain box (then freeze it: type ESCAPED, velocity 0), and raise its motion speed and its
    displacement since the last neighbour rebuild (``xr``) into the maxima. The motion speed
    is the larger of |v| and ``step_speed``, the length of the step's position update over dt
    [m/s], which holds the shifting velocity too (the position moves with v + v_shift).

    counts (:data:`NUM_COUNTS` entries, zeroed by stage 1, read by :func:`copy_counts`):
    [non-finite, too fast, escaped, a storage index of each, max motion speed [m/s], max
    displacement [m]], the last two as float32 bit patterns (:func:`raise_bits_to`; body
    markers follow their prescribed motion, the terrain bounds their displacement from the
    poses).
    """
    xi = x[i]
    vi = v[i]
    finite = 1
    for d in ti.static(range(3)):
        finite = finite & is_finite(xi[d]) & is_finite(vi[d])
    if finite == 0:
        ti.atomic_add(counts[0], 1)
        counts[3] = src[i]
    else:
        speed = vi.norm()
        raise_bits_to(counts, 6, ti.max(speed, step_speed))
        raise_bits_to(counts, 7, (xi - xr[i]).norm())
        if speed > limit:
            ti.atomic_add(counts[1], 1)
            counts[4] = src[i]
        if not ((xi >= domain_lo).all() and (xi <= domain_hi).all()):
            ti.atomic_add(counts[2], 1)
            counts[5] = src[i]
            typ[i] = ti.cast(ESCAPED, ti.i8)
            v[i] = ti.math.vec3(0.0)


@ti.kernel
def damp_velocities(v: V3, typ: B1, act: B1, n: ti.i32, factor: ti.f32):
    """Scale active soil velocities by ``factor`` (settling with velocity damping)."""
    for i in range(n):
        if typ[i] == SOIL and act[i] == 1:
            v[i] *= factor
