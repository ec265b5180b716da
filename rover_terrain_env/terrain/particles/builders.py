"""Geometry of soil and boundary particles on the global spacing lattice (host side, numpy).

All particles sit on one lattice of pitch d0 with nodes at ((i + 1/2) d0, (j + 1/2) d0,
(k + 1/2) d0), so boxes added separately line up. A soil box [lo, hi] takes the nodes inside
it; with lo and hi on multiples of d0 the particle volumes tile the box exactly and the soil
surface is at hi_z. Boundary (BCE) walls take ``layers`` node layers just outside a region,
so the first wall layer sits one d0 from the outermost soil layer (docs/terrain.md §8.1).
"""

from __future__ import annotations

import itertools

import numpy as np

from rover_terrain_env.terrain.particles.arrays import BODY, SOIL, WALL
from rover_terrain_env.validation import ParameterError, check_range

#: layers of boundary markers (Chrono default; needs h/d0 <= 1.5, docs/terrain.md §8.1)
BCE_LAYERS = 3
_TOL = 1e-6  # relative tolerance on lattice membership [-]


def _box_args(lo, hi, name: str) -> tuple[np.ndarray, np.ndarray]:
    lo = np.asarray(lo, dtype=np.float64).reshape(3)
    hi = np.asarray(hi, dtype=np.float64).reshape(3)
    for axis in range(3):
        check_range(f"{name}.lo[{axis}]", lo[axis], -1e6, 1e6, unit="m")
        check_range(f"{name}.hi[{axis}]", hi[axis], lo[axis], 1e6, lo_open=True, unit="m")
    return lo, hi


def lattice_indices(lo: np.ndarray, hi: np.ndarray, spacing: float) -> np.ndarray:
    """Integer lattice indices ``k x 3`` of the nodes inside [lo, hi] (node (i+1/2) d0)."""
    first = np.ceil(lo / spacing - 0.5 - _TOL).astype(np.int64)
    last = np.floor(hi / spacing - 0.5 + _TOL).astype(np.int64)
    if np.any(last < first):
        return np.zeros((0, 3), dtype=np.int64)
    axes = [np.arange(first[a], last[a] + 1) for a in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    return grid.reshape(-1, 3)


def to_positions(indices: np.ndarray, spacing: float) -> np.ndarray:
    """World positions [m] of lattice indices."""
    return (indices.astype(np.float64) + 0.5) * spacing


def soil_box(lo, hi, spacing: float) -> np.ndarray:
    """Lattice indices of a box of soil [lo, hi] [m]; raises if it holds no particle."""
    lo, hi = _box_args(lo, hi, "soil_box")
    idx = lattice_indices(lo, hi, spacing)
    if len(idx) == 0:
        raise ParameterError(
            f"soil box lo={lo.tolist()} hi={hi.tolist()} holds no lattice node at spacing "
            f"{spacing:g} m; allowed: every side >= spacing"
        )
    return idx


def container(lo, hi, spacing: float, layers: int = BCE_LAYERS) -> np.ndarray:
    """Lattice indices of a bin around [lo, hi]: floor and 4 side walls, open top.

    The side walls rise from the floor's bottom layer to hi_z.
    """
    lo, hi = _box_args(lo, hi, "container")
    pad = layers * spacing
    outer = lattice_indices(
        lo - np.array([pad, pad, pad]), np.array([*(hi[:2] + pad), hi[2]]), spacing
    )
    inner_first = np.ceil(lo / spacing - 0.5 - _TOL).astype(np.int64)
    inner_last = np.floor(hi / spacing - 0.5 + _TOL).astype(np.int64)
    inside = np.all((outer >= inner_first) & (outer <= inner_last), axis=1)
    return outer[~inside]


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Horizontal distance [m] of ``k x 2`` points to a polyline ``p x 2``."""
    best = np.full(len(points), np.inf)
    for a, b in itertools.pairwise(line):
        ab = b - a
        length2 = max(float(ab @ ab), 1e-18)
        t = np.clip(((points - a) @ ab) / length2, 0.0, 1.0)
        nearest = a + t[:, None] * ab
        best = np.minimum(best, np.linalg.norm(points - nearest, axis=1))
    return best


def corridor(
    centerline_xy,
    width: float,
    depth: float,
    spacing: float,
    z_bottom: float = 0.0,
    layers: int = BCE_LAYERS,
) -> tuple[np.ndarray, np.ndarray]:
    """Soil within width/2 of a polyline, depth deep, plus side walls and a floor.

    Args:
        centerline_xy: ``p x 2`` polyline vertices [m] (p >= 2); close it by repeating the
            first vertex.
        width: corridor width [m]; depth: soil depth [m]; z_bottom: floor height [m].

    Returns:
        (soil indices, wall indices), both ``k x 3`` lattice indices.
    """
    line = np.asarray(centerline_xy, dtype=np.float64)
    if line.ndim != 2 or line.shape[1] != 2 or len(line) < 2:
        raise ParameterError(
            f"centerline_xy has shape {line.shape}; allowed: (p, 2) with p >= 2 vertices"
        )
    check_range("corridor.width", width, 2 * spacing, 1e4, unit="m")
    check_range("corridor.depth", depth, spacing, 1e3, unit="m")
    half = 0.5 * width
    pad = layers * spacing
    lo = np.array([*(line.min(axis=0) - half - pad), z_bottom - pad])
    hi = np.array([*(line.max(axis=0) + half + pad), z_bottom + depth])
    idx = lattice_indices(lo, hi, spacing)
    pos = to_positions(idx, spacing)
    dist = _distance_to_polyline(pos[:, :2], line)
    in_soil = (dist <= half) & (pos[:, 2] > z_bottom)
    in_wall = (dist <= half + pad) & ~in_soil
    return idx[in_soil], idx[in_wall]


def unique_rows(indices: np.ndarray) -> np.ndarray:
    """Distinct lattice indices, in first-seen order."""
    if len(indices) == 0:
        return indices
    _, first = np.unique(indices, axis=0, return_index=True)
    return indices[np.sort(first)]


def remove_rows(indices: np.ndarray, blocked: np.ndarray) -> np.ndarray:
    """``indices`` without the rows that also appear in ``blocked``."""
    if len(indices) == 0 or len(blocked) == 0:
        return indices
    both = np.concatenate([blocked, indices])
    _, first, inverse = np.unique(both, axis=0, return_index=True, return_inverse=True)
    keep = first[inverse.reshape(-1)[len(blocked) :]] >= len(blocked)
    return indices[keep]


def assemble(
    old: dict[str, np.ndarray] | None,
    new_soil: np.ndarray,
    walls: np.ndarray,
    bodies: list[np.ndarray],
    velocity_points: list[np.ndarray],
    rho: float,
) -> dict[str, np.ndarray]:
    """Host arrays of all particles in storage order ``[old soil | new soil | walls | markers]``.

    Args:
        old: state of the soil simulated so far (x, v, sig, rho, typ arrays) or None.
        new_soil: ``k x 3`` positions [m] of soil to add (at rest, zero stress, density rho).
        walls: ``w x 3`` wall marker positions [m]; bodies: per body its ``m_b x 3`` markers in
            the body frame [m] (their world positions are set from the body pose later);
        velocity_points: per body the ``m_b x 3`` body-frame points [m] whose rigid motion its
            markers prescribe (``CRMTerrain.add_body``).
        rho: reference density [kg/m^3].

    Returns:
        float32 x, v (``n x 3``), sig (``n x 6``), rho (``n``), int8 typ (``n``), and for the
        markers float32 local and kin (``m x 3``) and int32 body (``m``).
    """
    n_old = 0 if old is None else len(old["x"])
    n_soil = n_old + len(new_soil)
    n_markers = sum(len(m) for m in bodies)
    n = n_soil + len(walls) + n_markers
    out = {
        "x": np.zeros((n, 3), np.float32),
        "v": np.zeros((n, 3), np.float32),
        "sig": np.zeros((n, 6), np.float32),
        "rho": np.full(n, rho, np.float32),
        "typ": np.full(n, BODY, np.int8),
    }
    out["typ"][:n_soil] = SOIL
    out["typ"][n_soil : n_soil + len(walls)] = WALL
    if old is not None:
        for name in ("x", "v", "sig", "rho", "typ"):
            out[name][:n_old] = old[name]
    out["x"][n_old:n_soil] = new_soil
    out["x"][n_soil : n_soil + len(walls)] = walls
    for name, blocks in (("local", bodies), ("kin", velocity_points)):
        out[name] = (
            np.concatenate(blocks).astype(np.float32) if blocks else np.zeros((0, 3), np.float32)
        )
    out["body"] = np.concatenate(
        [np.full(len(m), b, np.int32) for b, m in enumerate(bodies)] or [np.zeros(0, np.int32)]
    )
    return out


def check_markers(
    markers: np.ndarray, name: str = "markers", count: int | None = None
) -> np.ndarray:
    """Body-frame points ``name`` as a float64 ``m x 3`` array (m >= 1, finite, and m =
    ``count`` when given), else ParameterError."""
    array = np.asarray(markers, dtype=np.float64)
    rows = "m >= 1" if count is None else f"m = {count}"
    if (
        array.ndim != 2
        or array.shape[1] != 3
        or len(array) == 0
        or (count is not None and len(array) != count)
    ):
        raise ParameterError(f"{name} have shape {array.shape}; allowed: (m, 3), {rows}")
    if not np.all(np.isfinite(array)):
        raise ParameterError(f"{name} must be finite")
    return array
