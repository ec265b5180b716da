"""One RK2 stage on the working set, as the solver runs it twice per step.

A stage packs the pair records, extrapolates velocity and stress onto the BCE markers (Adami),
then evaluates the SPH right-hand side of every active soil particle and advances it from the
saved start-of-step state in the same pass
(:func:`rover_terrain_env.terrain.integrate.rk2_stage`); stage 2 can check the new state for
divergence in that pass and reduces the marker forces to one wrench per body.
"""

from __future__ import annotations

import taichi as ti

from rover_terrain_env.terrain.bce import extrapolate_bce
from rover_terrain_env.terrain.host_arrays import HostArray
from rover_terrain_env.terrain.integrate import rk2_stage
from rover_terrain_env.terrain.monitor import DivergenceMonitor
from rover_terrain_env.terrain.records import pack_records
from rover_terrain_env.terrain.state import MarkerArrays, WorkingArrays
from rover_terrain_env.terrain.wrench import WrenchReducer


def stage(
    work: WorkingArrays,
    n_work: int,
    markers: MarkerArrays,
    marker_offset: int,
    prm: ti.Ndarray,
    body_state: HostArray,
    dt_min: ti.Ndarray,
    codes: tuple,
    moved: ti.Ndarray,
    monitor: DivergenceMonitor,
    wrench: WrenchReducer | None,
    reach: float,
    tight2: float,
    dt: float,
    reset_density: bool,
    check: bool,
) -> None:
    """One RK2 stage of ``n_work`` working particles: records, BCE, derivatives and update.

    Args:
        work, n_work: working arrays and how many entries are in use.
        markers, marker_offset: body-marker arrays and the storage index of the first marker.
        prm: packed parameters; body_state: ``nb x 19`` body rows.
        dt_min: 1-entry reduction of the variable-step candidate (restarted by stage 1).
        codes: compile-time switches (kernel, bilateral, shifting, free surface, uniform,
            variable step).
        moved, reach: the pair loops use the tightened lists while ``moved[0]`` (soil
            displacement since the tightening [m], written by stage 1) is at most ``reach``
            [m], else whole lists; tight2: stage 1 between rebuilds first tightens every list
            to this squared radius [m^2] (0: lists as they are).
        monitor: the divergence counters (restarted by stage 1).
        wrench: None for stage 1 (half step from y_n, saving y_n); for stage 2 (full step with
            the midpoint derivatives) the per-body reduction of the marker forces to fill.
        dt: the step of this stage [s]; reset_density: keep every density at rho0.
        check: stage 2 fills the monitor's counters from the state it produced.
    """
    w = work
    first = 1 if wrench is None else 0
    pack_records(w.x, w.v, w.sig, w.rho, w.typ, w.act, n_work, w.rec)
    extrapolate_bce(
        w.rec, w.typ, w.src, n_work, w.nbr_start, w.nbr_stop, w.nbr_end, w.nbr, moved, reach,
        tight2, markers.vel, markers.acc, marker_offset, prm, codes[0],
    )  # fmt: skip
    rk2_stage(
        w.rec, w.act, n_work, w.nbr_start, w.nbr_stop, w.nbr_end, w.nbr, moved, reach, tight2,
        w.x, w.v, w.sig, w.rho, w.x0, w.v0, w.sig0, w.rho0, w.acc,
        dt, first, 1 if reset_density else 0, dt_min, w.typ, w.src, w.xr, *monitor.box,
        monitor.counts, 1 if check else 0, prm, *codes,
    )  # fmt: skip
    if wrench is not None:
        wrench.reduce(w.x, w.acc, body_state, prm)
