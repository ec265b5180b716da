"""Smoothing kernels: normalisation, gradient, support (docs/terrain.md §2.2)."""

from __future__ import annotations

import numpy as np
import pytest

from rover_terrain_env.terrain.runtime import ensure_taichi
from rover_terrain_env.terrain.sph.smoothing import evaluate_kernel, lattice_offsets, particle_mass

KERNELS = ("wendland", "cubic")


@pytest.fixture(scope="module", autouse=True)
def _taichi():
    ensure_taichi("cpu")


@pytest.mark.parametrize("kernel", KERNELS)
def test_kernel_integrates_to_one(kernel):
    """sum_lattice W(r) dx^3 approximates the integral of W, which is 1.

    With dx = h/8 the midpoint-type lattice sum of a C2 kernel has an error O((dx/h)^2 * c)
    where c involves the kernel curvature; for these piecewise polynomials it is well below
    1e-3 (float32 evaluation adds ~1e-6), so 2e-3 is a safe bound that still catches a wrong
    normalisation constant (the 3-D constants differ from the 1-D/2-D ones by >= 10 %).
    """
    h = 0.01
    dx = h / 8
    w, _ = evaluate_kernel(kernel, lattice_offsets(dx, half_width=17), h)
    assert w.sum() * dx**3 == pytest.approx(1.0, abs=2e-3)


@pytest.mark.parametrize("kernel", KERNELS)
def test_gradient_matches_finite_difference(kernel):
    """grad W equals the central difference of W along each axis.

    Step 1e-3 h in float32: truncation O(1e-6 |W'''| h^2) is negligible, rounding is about
    eps_f32 * W / step ~ 1e-7 * W / (1e-3 h) -> relative 1e-4 of |grad W| ~ W/h; 1 % of the
    largest gradient bounds both with room (the cubic spline's second derivative jumps at
    q = 1, which costs at most O(step) there).
    """
    h = 0.012
    rng = np.random.default_rng(0)
    points = rng.uniform(-1.9 * h, 1.9 * h, size=(200, 3))
    points = points[np.linalg.norm(points, axis=1) > 0.05 * h]
    step = 1e-3 * h
    _, grad = evaluate_kernel(kernel, points, h)
    for axis in range(3):
        shift = np.zeros(3)
        shift[axis] = step
        w_plus, _ = evaluate_kernel(kernel, points + shift, h)
        w_minus, _ = evaluate_kernel(kernel, points - shift, h)
        numeric = (w_plus - w_minus) / (2 * step)
        scale = np.abs(grad).max()
        np.testing.assert_allclose(grad[:, axis], numeric, atol=0.01 * scale)


@pytest.mark.parametrize("kernel", KERNELS)
def test_compact_support_and_symmetry(kernel):
    """W vanishes beyond 2h, W(0) > 0, and grad W is odd: grad W(-r) = -grad W(r) exactly."""
    h = 0.02
    rng = np.random.default_rng(1)
    dirs = rng.normal(size=(50, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    outside, grad_out = evaluate_kernel(kernel, dirs * 2.0001 * h, h)
    assert np.all(outside == 0.0) and np.all(grad_out == 0.0)
    inside = dirs * rng.uniform(0.1, 1.9, size=(50, 1)) * h
    _, g_plus = evaluate_kernel(kernel, inside, h)
    _, g_minus = evaluate_kernel(kernel, -inside, h)
    np.testing.assert_array_equal(g_plus, -g_minus)
    # the gradient points towards the centre (W decreases outward)
    assert np.all(np.einsum("ij,ij->i", g_plus, inside) < 0.0)
    w0, _ = evaluate_kernel(kernel, np.zeros((1, 3)), h)
    assert w0[0] > 0.0


@pytest.mark.parametrize("kernel", KERNELS)
def test_particle_mass_is_close_to_rho_d0_cubed(kernel):
    """m = rho / sum_lattice W at h = 1.2 d0 is within 2 % of rho d0^3 (docs/terrain.md §2.3
    computes 0.999 for the cubic spline; the Wendland lattice sum at this h is ~1.7 % high)."""
    d0 = 0.02
    m = particle_mass(kernel, d0, 1.2 * d0, 1700.0)
    assert m == pytest.approx(1700.0 * d0**3, rel=0.02)
