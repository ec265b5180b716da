"""Both RK2 stages of a step, launched as one Taichi compute graph.

A stage packs the pair records, extrapolates velocity and stress onto the BCE markers (Adami),
then evaluates the SPH right-hand side of every active soil particle and advances it from the
saved start-of-step state in the same pass
(:func:`rover_terrain_env.terrain.stepping.integrate.rk2_stage`). Stage 1 steps dt/2 from y_n (and
tightens the lists between rebuilds); stage 2 steps dt with the midpoint derivatives, can
check the new state for divergence in that pass and leaves the marker accelerations for the
wrench.

The six kernels run as one compute graph (``ti.graph``): one launch from Python, whose
arguments are set in C++ (launched one by one, the Python launch path of their ~120 arguments
costs more than the work of the smaller kernels: docs/terrain.md §14.3). The graph is compiled
once per set of compile-time switches; each run is handed its arrays.
"""

from __future__ import annotations

import functools

import taichi as ti

from rover_terrain_env.terrain.neighbors.grid import UNLIMITED_REACH
from rover_terrain_env.terrain.particles.arrays import MarkerArrays, WorkingArrays, vec6
from rover_terrain_env.terrain.particles.records import RECORD, pack_records
from rover_terrain_env.terrain.sph.boundary import extrapolate_bce
from rover_terrain_env.terrain.stepping.integrate import rk2_stage

_ARRAY_TYPES = {
    "rec": RECORD,
    "typ": ti.i8,
    "act": ti.i8,
    "src": ti.i32,
    "nbr_start": ti.i32,
    "nbr_stop": ti.i32,
    "nbr_end": ti.i32,
    "nbr": ti.i32,
    "x": ti.math.vec3,
    "v": ti.math.vec3,
    "sig": vec6,
    "rho": ti.f32,
    "x0": ti.math.vec3,
    "v0": ti.math.vec3,
    "sig0": vec6,
    "rho0": ti.f32,
    "acc": ti.math.vec3,
    "xr": ti.math.vec3,
    "marker_vel": ti.math.vec3,
    "marker_acc": ti.math.vec3,
    "prm": ti.f32,
    "dt_min": ti.f32,
    "moved": ti.f32,
    "counts": ti.i32,
}
_WORKING = (
    "rec",
    "typ",
    "act",
    "src",
    "nbr_start",
    "nbr_stop",
    "nbr_end",
    "nbr",
    "x",
    "v",
    "sig",
    "rho",
    "x0",
    "v0",
    "sig0",
    "rho0",
    "acc",
    "xr",
)
_SCALAR_TYPES = {"n": ti.i32, "marker_offset": ti.i32}
_STAGE_SCALARS = {"reach": ti.f32, "tight2": ti.f32, "dt": ti.f32, "check": ti.i32}


@functools.cache
def step_graph(codes: tuple) -> StepGraph:
    """The step graph of the switches ``codes``, compiled once per process and shared by
    every terrain that uses them."""
    return StepGraph(codes)


class StepGraph:
    """The compute graph of one RK2 step for the switches ``codes`` (kernel, bilateral,
    shifting, free surface, uniform, variable step)."""

    def __init__(self, codes: tuple) -> None:
        a = {name: _array(name, dtype) for name, dtype in _ARRAY_TYPES.items()}
        a |= {name: _scalar(name, dtype) for name, dtype in _SCALAR_TYPES.items()}
        builder = ti.graph.GraphBuilder()
        for first in (1, 0):
            s = {name: _scalar(f"{name}_{2 - first}", t) for name, t in _STAGE_SCALARS.items()}
            builder.dispatch(
                pack_records,
                a["x"],
                a["v"],
                a["sig"],
                a["rho"],
                a["typ"],
                a["act"],
                a["n"],
                a["rec"],
            )
            builder.dispatch(
                extrapolate_bce(codes[0]),
                a["rec"],
                a["typ"],
                a["src"],
                a["n"],
                a["nbr_start"],
                a["nbr_stop"],
                a["nbr_end"],
                a["nbr"],
                a["moved"],
                s["reach"],
                s["tight2"],
                a["marker_vel"],
                a["marker_acc"],
                a["marker_offset"],
                a["prm"],
            )
            builder.dispatch(
                rk2_stage(first, codes),
                a["rec"],
                a["act"],
                a["n"],
                a["nbr_start"],
                a["nbr_stop"],
                a["nbr_end"],
                a["nbr"],
                a["moved"],
                s["reach"],
                s["tight2"],
                a["x"],
                a["v"],
                a["sig"],
                a["rho"],
                a["x0"],
                a["v0"],
                a["sig0"],
                a["rho0"],
                a["acc"],
                s["dt"],
                a["dt_min"],
                a["typ"],
                a["src"],
                a["xr"],
                a["counts"],
                s["check"],
                a["prm"],
            )
        self._graph = builder.compile()

    def run(
        self,
        work: WorkingArrays,
        n_work: int,
        markers: MarkerArrays,
        marker_offset: int,
        prm: ti.Ndarray,
        dt_min: ti.Ndarray,
        moved: ti.Ndarray,
        counts: ti.Ndarray,
        tight2: float,
        reach: float,
        dt: float,
        check: bool,
    ) -> None:
        """One RK2 step of the first ``n_work`` working particles (the graph, shared by
        every terrain, keeps none of these arrays).

        Args:
            work: working arrays; markers, marker_offset: body-marker arrays and the storage
                index of the first marker.
            prm: packed parameters; dt_min: 1-entry reduction of the variable-step candidate;
            moved: 1-entry soil displacement of stage 1 [m]; counts: divergence counters.
            tight2: stage 1 first tightens every list to this squared radius [m^2] (0: lists
                as they are).
            reach: stage 2 uses the tightened lists while the soil moved at most this far in
                stage 1 [m], else whole lists (stage 1 reads the fronts it builds).
            dt: the step [s]; check: stage 2 fills the divergence counters.
        """
        args = {name: getattr(work, name) for name in _WORKING}
        args |= {"marker_vel": markers.vel, "marker_acc": markers.acc, "prm": prm}
        args |= {"dt_min": dt_min, "moved": moved, "counts": counts}
        args |= {"n": n_work, "marker_offset": marker_offset}
        args |= {"reach_1": UNLIMITED_REACH, "tight2_1": tight2, "dt_1": 0.5 * dt, "check_1": 0}
        args |= {"reach_2": reach, "tight2_2": 0.0, "dt_2": dt, "check_2": 1 if check else 0}
        self._graph.run(args)


def _array(name: str, dtype) -> ti.graph.Arg:
    return ti.graph.Arg(ti.graph.ArgKind.NDARRAY, name, dtype, ndim=1)


def _scalar(name: str, dtype) -> ti.graph.Arg:
    return ti.graph.Arg(ti.graph.ArgKind.SCALAR, name, dtype)
