"""Adami-type extrapolation of velocity (no slip) and stress onto BCE markers
(docs/terrain.md §8.3).

Run at the start of every RK2 stage. For a marker w with soil neighbours f,
W_wf = W(|r_w - r_f|):

    v_w = 2 v_w,prescribed - sum_f v_f W_wf / sum_f W_wf
    sigma_w = [sum_f sigma_f W_wf + sign (g - a_w) . sum_f rho_f (r_w - r_f) W_wf * I_diag]
              / sum_f W_wf

with sign = -1 (Adami-consistent, default) or +1 (paper-era). The prescribed velocity and
acceleration are the rigid-body motion of a body marker's velocity point (the marker itself
unless ``settings.body_velocity`` is "surface", docs/terrain.md §8.2) and zero at a wall. With
``settings.wall_slip = "free_slip"`` (walls) or ``settings.body_slip = "free_slip"`` (bodies)
a marker mirrors only the normal part of the mean soil velocity relative to its own,
v_w = v_set + v_r - 2 (v_r . n) n with v_r = v_m - v_set, n along
sum_f rho_f (r_w - r_f) W_wf (docs/terrain.md §8.3). A marker without
soil neighbours gets zero velocity and stress. The results go into the markers' pair
records (:mod:`rover_terrain_env.terrain.particles.records`), which the stage kernel reads next.
"""

import functools
from collections.abc import Callable

import taichi as ti

from rover_terrain_env.terrain import parameter_array as par
from rover_terrain_env.terrain.neighbors.grid import visited_end
from rover_terrain_env.terrain.particles.arrays import (
    B1,
    BODY,
    ESCAPED,
    F1,
    I1,
    SOIL,
    V3,
    WALL,
    vec6,
)
from rover_terrain_env.terrain.particles.records import (
    R16,
    density,
    make_record,
    position,
    stress,
    velocity,
)
from rover_terrain_env.terrain.sph.smoothing import kernel_value


@functools.cache
def extrapolate_bce(kind: int) -> Callable[..., None]:
    """The kernel that writes the BCE velocity and stress of every wall and body marker into its
    pair record (module docstring), compiled for the smoothing ``kind``; with ``tight2`` > 0
    [m^2] it first tightens the marker's list to that radius (stage 1 of a step between
    rebuilds, :func:`~rover_terrain_env.terrain.neighbors.grid.tighten_list`). ``kind`` is a
    constant
    of the kernel so that a compute graph can launch it."""

    @ti.kernel
    def bce_kernel(
        rec: R16,
        typ: B1,
        src: I1,
        n: ti.i32,
        nbr_start: I1,
        nbr_stop: I1,
        nbr_end: I1,
        nbr: I1,
        moved: F1,
        reach: ti.f32,
        tight2: ti.f32,
        marker_vel: V3,
        marker_acc: V3,
        marker_offset: ti.i32,
        prm: F1,
    ):
        h = prm[par.H]
        support2 = (2.0 * h) ** 2
        gravity = ti.math.vec3(prm[par.GX], prm[par.GY], prm[par.GZ])
        for i in range(n):
            t = ti.cast(typ[i], ti.i32)
            if t != SOIL and t != ESCAPED:
                xi = position(rec[i])
                begin = nbr_start[i]
                end = visited_end(
                    i, xi, rec, nbr, nbr_start, nbr_stop, nbr_end, moved, reach, tight2
                )
                w_sum = 0.0
                v_sum = ti.math.vec3(0.0)
                s_sum = vec6(0.0)
                r_sum = ti.math.vec3(0.0)
                for p in range(begin, end):
                    rj = rec[nbr[p]]
                    rij = xi - position(rj)
                    r2 = rij.dot(rij)
                    if r2 < support2:
                        w = kernel_value(ti.sqrt(r2), h, kind)
                        w_sum += w
                        v_sum += w * velocity(rj)
                        s_sum += w * stress(rj)
                        r_sum += (w * density(rj)) * rij
                v_set = ti.math.vec3(0.0)
                a_set = ti.math.vec3(0.0)
                if t == BODY:
                    k = src[i] - marker_offset
                    v_set = marker_vel[k]
                    a_set = marker_acc[k]
                v_bce = ti.math.vec3(0.0)
                s_bce = vec6(0.0)
                if w_sum > 0.0:
                    hydro = prm[par.BCE_SIGN] * (gravity - a_set).dot(r_sum)
                    v_mean = v_sum / w_sum
                    v_bce = 2.0 * v_set - v_mean
                    free_slip = (t == WALL and prm[par.FREE_SLIP] > 0.5) or (
                        t == BODY and prm[par.BODY_FREE_SLIP] > 0.5
                    )
                    if free_slip and r_sum.norm() > 0.0:
                        normal = r_sum.normalized()
                        v_rel = v_mean - v_set
                        v_bce = v_set + v_rel - 2.0 * v_rel.dot(normal) * normal
                    s_bce = (s_sum + hydro * vec6(1.0, 1.0, 1.0, 0.0, 0.0, 0.0)) / w_sum
                rec[i] = make_record(xi, v_bce, s_bce, prm[par.RHO0], t)

    return bce_kernel
