"""The two phases of an RK2 stage on the working set: a force pass and an explicit update.

A force pass extrapolates velocity and stress onto the BCE markers (Adami) and then evaluates
the SPH right-hand side; the update advances the active soil from the saved start-of-step
state (see :func:`rover_terrain_env.terrain.integrate.rk2_stage`).
"""

from __future__ import annotations

import taichi as ti

from rover_terrain_env.terrain.bce import extrapolate_bce
from rover_terrain_env.terrain.forces import compute_rhs
from rover_terrain_env.terrain.integrate import rk2_stage
from rover_terrain_env.terrain.state import MarkerArrays, WorkingArrays


def force_pass(
    work: WorkingArrays,
    n_work: int,
    markers: MarkerArrays,
    marker_offset: int,
    prm: ti.Ndarray,
    body_state: ti.Ndarray,
    wrench: tuple[ti.Ndarray, ti.Ndarray] | None,
    dt_min: ti.Ndarray,
    codes: tuple,
) -> None:
    """BCE extrapolation and derivatives of ``n_work`` working particles.

    Args:
        work, n_work: working arrays and how many entries are in use.
        markers, marker_offset: body-marker arrays and the storage index of the first marker.
        prm: packed parameters; body_state: ``nb x 19`` body rows.
        wrench: (force, torque) per-body accumulators to zero and fill, or None to skip
            (the stage-1 pass, which also restarts the step-size reduction).
        dt_min: 1-entry reduction of the variable-step candidate.
        codes: compile-time switches (kernel, bilateral, shifting, free surface, uniform).
    """
    w = work
    extrapolate_bce(
        w.x, w.v, w.sig, w.rho, w.typ, w.src, n_work, w.nbr_start, w.nbr,
        markers.vel, markers.acc, marker_offset, prm, codes[0],
    )  # fmt: skip
    compute_rhs(
        w.x, w.v, w.sig, w.rho, w.typ, w.act, w.src, n_work, w.nbr_start, w.nbr,
        w.acc, w.dsig, w.drho, w.vs, w.fs,
        markers.body, marker_offset, body_state, *_wrench_args(wrench), 1 if wrench is None else 0,
        dt_min, prm, *codes,
    )  # fmt: skip


def _wrench_args(wrench: tuple[ti.Ndarray, ti.Ndarray] | None) -> tuple:
    if wrench is None:
        return (_dummy_vec3(), _dummy_vec3(), 0)
    return (wrench[0], wrench[1], 1)


_DUMMY: list[ti.Ndarray] = []


def _dummy_vec3() -> ti.Ndarray:
    if not _DUMMY:
        _DUMMY.append(ti.ndarray(dtype=ti.math.vec3, shape=1))
    return _DUMMY[0]


def update(
    work: WorkingArrays, n_work: int, dt: float, first: bool, reset_density: bool, prm
) -> None:
    """Advance the active soil by ``dt`` [s] from the start-of-step state (RK2 stage)."""
    w = work
    rk2_stage(
        w.x, w.v, w.sig, w.rho, w.x0, w.v0, w.sig0, w.rho0, w.acc, w.dsig, w.drho, w.vs,
        w.fs, w.typ, w.act, n_work, dt, 1 if first else 0, 1 if reset_density else 0, prm,
    )  # fmt: skip
