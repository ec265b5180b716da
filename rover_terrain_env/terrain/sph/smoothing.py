"""SPH smoothing kernels W(r, h) and gradients as Taichi functions (docs/terrain.md §2.2).

Both kernels have support radius 2h and are normalised in 3-D. ``kind`` is a compile-time
constant: :data:`WENDLAND` or :data:`CUBIC`. Gradients are taken with respect to the first
particle, grad_i W(r_i - r_j), and vanish at r -> 0.
"""

import math

import numpy as np
import taichi as ti

#: kernel codes used as compile-time switches
WENDLAND = 0
CUBIC = 1
KERNEL_CODES = {"wendland": WENDLAND, "cubic": CUBIC}

#: support radius over smoothing length, both kernels (docs/terrain.md §2.2)
SUPPORT_OVER_H = 2.0

_WENDLAND_NORM = 21.0 / (256.0 * math.pi)  # 3-D Wendland C2 with support 2h
_CUBIC_NORM = 1.0 / (4.0 * math.pi)  # 3-D cubic spline (M4), support 2h


@ti.func
def kernel_value(r: ti.f32, h: ti.f32, kind: ti.template()) -> ti.f32:
    """W(r, h) [1/m^3] for the distance r [m]."""
    q = r / h
    w = 0.0
    if ti.static(kind == WENDLAND):
        if q < 2.0:
            a = 2.0 - q
            w = _WENDLAND_NORM / (h * h * h) * a * a * a * a * (2.0 * q + 1.0)
    else:
        if q < 1.0:
            w = _CUBIC_NORM / (h * h * h) * ((2.0 - q) ** 3 - 4.0 * (1.0 - q) ** 3)
        elif q < 2.0:
            w = _CUBIC_NORM / (h * h * h) * (2.0 - q) ** 3
    return w


@ti.func
def kernel_gradient(rij: ti.math.vec3, r: ti.f32, h: ti.f32, kind: ti.template()) -> ti.math.vec3:
    """grad_i W(r_i - r_j) [1/m^4] for rij = r_i - r_j and r = |rij| [m]."""
    q = r / h
    factor = 0.0
    if ti.static(kind == WENDLAND):
        if q < 2.0:
            a = 2.0 - q
            factor = -10.0 * _WENDLAND_NORM / (h**5) * a * a * a
    else:
        if q < 1.0e-8:
            factor = 0.0
        elif q < 1.0:
            factor = 3.0 * _CUBIC_NORM / (h**5) * (3.0 * q - 4.0)
        elif q < 2.0:
            factor = 3.0 * _CUBIC_NORM / (h**5) * (4.0 - q - 4.0 / q)
    return factor * rij


@ti.kernel
def _evaluate(
    rij: ti.types.ndarray(dtype=ti.math.vec3, ndim=1),
    h: ti.f32,
    kind: ti.template(),
    w: ti.types.ndarray(dtype=ti.f32, ndim=1),
    grad: ti.types.ndarray(dtype=ti.math.vec3, ndim=1),
):
    for i in range(rij.shape[0]):
        r = rij[i].norm()
        w[i] = kernel_value(r, h, kind)
        grad[i] = kernel_gradient(rij[i], r, h, kind)


def evaluate_kernel(kernel: str, offsets: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate W and grad W on the Taichi side for offsets r_i - r_j.

    Args:
        kernel: "wendland" or "cubic".
        offsets: ``n x 3`` offsets r_i - r_j [m].
        h: smoothing length [m].

    Returns:
        ``(W (n,), gradW (n, 3))`` in float64, [1/m^3] and [1/m^4].
    """
    offsets = np.ascontiguousarray(offsets, dtype=np.float32).reshape(-1, 3)
    n = offsets.shape[0]
    rij = ti.ndarray(dtype=ti.math.vec3, shape=n)
    rij.from_numpy(offsets)
    w = ti.ndarray(dtype=ti.f32, shape=n)
    grad = ti.ndarray(dtype=ti.math.vec3, shape=n)
    _evaluate(rij, float(h), KERNEL_CODES[kernel], w, grad)
    return w.to_numpy().astype(np.float64), grad.to_numpy().astype(np.float64)


def lattice_offsets(spacing: float, half_width: int = 10) -> np.ndarray:
    """Offsets of a cubic lattice of pitch ``spacing`` [m], ``(2k+1)^3 x 3`` (k = half_width)."""
    ticks = np.arange(-half_width, half_width + 1, dtype=np.float64) * spacing
    grid = np.stack(np.meshgrid(ticks, ticks, ticks, indexing="ij"), axis=-1)
    return grid.reshape(-1, 3)


def particle_mass(kernel: str, spacing: float, h: float, rho: float) -> float:
    """Marker mass m = rho / sum_lattice W [kg] on a 21^3 lattice, as Chrono does.

    See docs/terrain.md §2.3.
    """
    w, _ = evaluate_kernel(kernel, lattice_offsets(spacing), h)
    return float(rho / w.sum())


@ti.func
def kernel_pair(r: ti.f32, h: ti.f32, kind: ti.template()):
    """(W(r), g(r)) with grad_i W = g(r) * r_ij: value and gradient factor from one set of
    powers (the pair loops need both) [1/m^3], [1/m^5]."""
    inv_h = 1.0 / h  # loop-invariant: hoisted out of the pair loops by the compiler
    q = r * inv_h
    w = 0.0
    g = 0.0
    if ti.static(kind == WENDLAND):
        if q < 2.0:
            a = 2.0 - q
            a3 = a * a * a
            scale = _WENDLAND_NORM * inv_h * inv_h * inv_h
            w = scale * a3 * a * (2.0 * q + 1.0)
            g = -10.0 * scale * inv_h * inv_h * a3
    else:
        w = kernel_value(r, h, kind)
        g = kernel_gradient(ti.math.vec3(1.0, 0.0, 0.0), r, h, kind)[0]
    return w, g
