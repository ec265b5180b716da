"""The two phases of an RK2 stage on the working set: a force pass and an explicit update.

A force pass packs the pair records, extrapolates velocity and stress onto the BCE markers
(Adami) and then evaluates the SPH right-hand side; the update advances the active soil from
the saved start-of-step state (see :func:`rover_terrain_env.terrain.integrate.rk2_stage`).
"""

from __future__ import annotations

import taichi as ti

from rover_terrain_env.terrain.bce import extrapolate_bce
from rover_terrain_env.terrain.forces import compute_rhs
from rover_terrain_env.terrain.integrate import rk2_stage
from rover_terrain_env.terrain.records import pack_records
from rover_terrain_env.terrain.state import MarkerArrays, WorkingArrays
from rover_terrain_env.terrain.wrench import WrenchReducer


def force_pass(
    work: WorkingArrays,
    n_work: int,
    markers: MarkerArrays,
    marker_offset: int,
    prm: ti.Ndarray,
    body_state: ti.Ndarray,
    wrench: WrenchReducer | None,
    dt_min: ti.Ndarray,
    codes: tuple,
    moved: ti.Ndarray,
    reach: float,
) -> None:
    """BCE extrapolation and derivatives of ``n_work`` working particles.

    Args:
        work, n_work: working arrays and how many entries are in use.
        markers, marker_offset: body-marker arrays and the storage index of the first marker.
        prm: packed parameters; body_state: ``nb x 19`` body rows.
        wrench: the per-body reduction to fill, or None to skip the markers (the stage-1
            pass, which also restarts the step-size reduction).
        dt_min: 1-entry reduction of the variable-step candidate.
        codes: compile-time switches (kernel, bilateral, shifting, free surface, uniform,
            variable step).
        moved, reach: the pair loops use the tightened lists while ``moved[0]`` (soil
            displacement since the tightening [m]) is at most ``reach`` [m], else whole lists.
    """
    w = work
    pack_records(w.x, w.v, w.sig, w.rho, w.typ, w.act, n_work, w.rec)
    extrapolate_bce(
        w.rec, w.typ, w.src, n_work, w.nbr_start, w.nbr_stop, w.nbr_end, w.nbr, moved, reach,
        markers.vel, markers.acc, marker_offset, prm, codes[0],
    )  # fmt: skip
    compute_rhs(
        w.rec, w.act, n_work, w.nbr_start, w.nbr_stop, w.nbr_end, w.nbr, moved, reach,
        w.acc, w.dsig, w.drho, w.vs, w.fs, 0 if wrench is None else 1,
        1 if wrench is None else 0, dt_min, prm, *codes,
    )  # fmt: skip
    if wrench is not None:
        wrench.reduce(w.x, w.acc, body_state, prm)


def update(
    work: WorkingArrays,
    n_work: int,
    dt: float,
    first: bool,
    reset_density: bool,
    prm: ti.Ndarray,
    moved: ti.Ndarray,
) -> None:
    """Advance the active soil by ``dt`` [s] from the start-of-step state (RK2 stage); the
    first stage writes its largest displacement [m] to ``moved[0]``."""
    w = work
    rk2_stage(
        w.x, w.v, w.sig, w.rho, w.x0, w.v0, w.sig0, w.rho0, w.acc, w.dsig, w.drho, w.vs,
        w.fs, w.typ, w.act, n_work, dt, 1 if first else 0, 1 if reset_density else 0, prm, moved,
    )  # fmt: skip
