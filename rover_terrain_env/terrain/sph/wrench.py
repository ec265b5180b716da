"""Deterministic reduction of the body-marker forces to one wrench per body (no float atomics).

Stage 2 of an RK2 step leaves a_k in ``work.acc`` for every body marker k; the soil pushes on
the body with F_k = m a_k (docs/terrain.md §8.4). Per body b, with origin p_b (world frame):

    F_b = sum_k F_k,    T_b = sum_k (x_k - p_b) x F_k    over the markers k of b.

Markers are stored body after body, so each body owns a contiguous range of marker indices.
The ranges are cut into chunks of at most :data:`CHUNK` markers; one thread sums a chunk
serially, then one thread per body sums its chunks in order. The summation order depends only
on the marker numbering, never on thread scheduling or on the cell order of the working set,
so the wrench is bit-reproducible, and the work is parallel on CPUs and GPUs alike.
"""

from collections.abc import Sequence

import numpy as np
import taichi as ti

from rover_terrain_env.terrain import parameter_array as par
from rover_terrain_env.terrain.particles.arrays import B1, BODY, F1, I1, V3
from rover_terrain_env.terrain.particles.host_arrays import host_array
from rover_terrain_env.terrain.runtime import small_loops_serial

CHUNK = 128  # markers per serial partial sum [-]


@ti.kernel
def index_markers(typ: B1, src: I1, n: ti.i32, marker_offset: ti.i32, slot: I1):
    """slot[k] = working index of marker k (every marker is in the working set)."""
    ti.loop_config(serialize=ti.static(small_loops_serial()))
    for s in range(n):
        if typ[s] == BODY:
            slot[src[s] - marker_offset] = s


@ti.kernel
def reduce_wrench(
    x: V3,
    acc: V3,
    slot: I1,
    chunk_start: I1,
    chunk_body: I1,
    num_chunks: ti.i32,
    body_chunk_start: I1,
    body_state: ti.types.ndarray(dtype=ti.f32, ndim=2),
    prm: F1,
    part_force: V3,
    part_torque: V3,
    wrench: ti.types.ndarray(dtype=ti.math.vec3, ndim=2),
):
    """Chunk partial sums, then per-body sums of the chunks (two tasks, run in order)."""
    m = prm[par.MASS]
    ti.loop_config(serialize=ti.static(small_loops_serial()))
    for c in range(num_chunks):
        b = chunk_body[c]
        origin = ti.math.vec3(body_state[b, 0], body_state[b, 1], body_state[b, 2])
        f_sum = ti.math.vec3(0.0)
        t_sum = ti.math.vec3(0.0)
        for k in range(chunk_start[c], chunk_start[c + 1]):
            s = slot[k]
            f = m * acc[s]
            f_sum += f
            t_sum += (x[s] - origin).cross(f)
        part_force[c] = f_sum
        part_torque[c] = t_sum
    ti.loop_config(serialize=ti.static(small_loops_serial()))
    for b in range(wrench.shape[0]):
        f_sum = ti.math.vec3(0.0)
        t_sum = ti.math.vec3(0.0)
        for c in range(body_chunk_start[b], body_chunk_start[b + 1]):
            f_sum += part_force[c]
            t_sum += part_torque[c]
        wrench[b, 0] = f_sum
        wrench[b, 1] = t_sum


def _int_array(values: np.ndarray) -> ti.Ndarray:
    array = ti.ndarray(dtype=ti.i32, shape=max(len(values), 1))
    if len(values):
        padded = np.zeros(array.shape[0], np.int32)
        padded[: len(values)] = values
        array.from_numpy(padded)
    return array


class WrenchReducer:
    """Chunk tables, marker slots and the per-body wrench array.

    Args:
        marker_counts: markers of each body, in body order (each >= 1).
    """

    def __init__(self, marker_counts: Sequence[int]) -> None:
        counts = np.asarray(marker_counts, dtype=np.int64)
        first = np.concatenate([[0], np.cumsum(counts)])
        starts, bodies, per_body = [], [], [0]
        for b in range(len(counts)):
            cuts = np.arange(first[b], first[b + 1], CHUNK)
            starts.extend(cuts.tolist())
            bodies.extend([b] * len(cuts))
            per_body.append(per_body[-1] + len(cuts))
        starts.append(int(first[-1]))
        self.num_chunks = len(bodies)
        self.chunk_start = _int_array(np.asarray(starts))
        self.chunk_body = _int_array(np.asarray(bodies))
        self.body_chunk_start = _int_array(np.asarray(per_body))
        self.slot = ti.ndarray(dtype=ti.i32, shape=max(int(first[-1]), 1))
        self.part_force = ti.ndarray(dtype=ti.math.vec3, shape=max(self.num_chunks, 1))
        self.part_torque = ti.ndarray(dtype=ti.math.vec3, shape=max(self.num_chunks, 1))
        nb = max(len(counts), 1)
        # nb x 2: force [N] and torque about the body origin [N m], world frame (one array,
        # so the host reads both with one transfer)
        self.wrench = host_array(ti.math.vec3, (nb, 2))

    def reindex(self, typ: ti.Ndarray, src: ti.Ndarray, n_work: int, marker_offset: int) -> None:
        """Record where each marker sits in the working set (after every rebuild)."""
        if self.num_chunks:
            index_markers(typ, src, n_work, marker_offset, self.slot)

    def reduce(self, x: ti.Ndarray, acc: ti.Ndarray, body_state: ti.Ndarray, prm) -> None:
        """Fill ``wrench`` from the marker accelerations of the last stage."""
        if self.num_chunks:
            reduce_wrench(
                x,
                acc,
                self.slot,
                self.chunk_start,
                self.chunk_body,
                self.num_chunks,
                self.body_chunk_start,
                body_state,
                prm,
                self.part_force,
                self.part_torque,
                self.wrench,
            )

    def nbytes(self) -> int:
        """Bytes of the reduction arrays."""
        partial_sums = 2 * self.part_force.shape[0]  # force and torque per chunk
        return 4 * self.slot.shape[0] + 12 * (partial_sums + 2 * self.wrench.shape[0])
