"""The SPH right-hand side of the CRM equations: one pass over the neighbour lists.

For every active soil particle i (sums over its neighbours j within 2h, BCE included):

* momentum (crm.md §2.2): a_i = sum_j m (sigma_i/rho_i^2 + sigma_j/rho_j^2) . grad_i W_ij
  + artificial viscosity (§2.3): sum_j m alpha h c_s 2/(rho_i+rho_j) mu_ij grad_i W_ij with
  mu_ij = v_ij . r_ij / (r^2 + 0.01 h^2) (bilateral: always; unilateral: only if approaching)
  + gravity;
* continuity (§2.1): drho_i/dt = sum_j m v_ij . grad_i W_ij;
* velocity gradient (§2.5): L_i = sum_j V_j (v_j - v_i) (x) grad_i W_ij, V_j = m/rho_j, and
  from it the Jaumann stress rate (rheology.jaumann_rate);
* free-surface indicator (§2.8): kernel sum V_i W(0) + sum_j V_j W_ij (paper-era) or
  div r = -sum_j V_j r_ij . grad_i W_ij (HEAD);
* shifting velocity (§2.9), soil neighbours only: XSPH eps sum_j m (v_j - v_i) W_ij / rho_ij
  and/or PPST.

For a rigid-body BCE marker k the same momentum and viscosity sums over its soil neighbours
give a_k, and F_k = m a_k is the force of the soil on the body (§4.3). Markers are evaluated
only when ``wrench`` is 1 (the stage whose forces are reported);
:mod:`rover_terrain_env.terrain.wrench` then reduces them to a force and a torque per body in
a fixed order. ``reset_dt`` = 1 restarts the step-size
reduction. The kernel also reduces the variable-step candidate
min_i min(h/(c_s + max_j |h mu_ij|), sqrt(h/|a_i|)) (§3.2).
"""

import taichi as ti

from rover_terrain_env.terrain import params as par
from rover_terrain_env.terrain.grid import list_end
from rover_terrain_env.terrain.kernels import kernel_pair, kernel_value
from rover_terrain_env.terrain.rheology import jaumann_rate, stress_dot
from rover_terrain_env.terrain.state import B1, BODY, F1, I1, SOIL, V3, V6, lower_to

#: shifting codes (compile-time)
SHIFT_CODES = {"none": 0, "xsph": 1, "ppst": 2, "ppst_xsph": 3}
#: free-surface codes (compile-time)
FREE_SURFACE_CODES = {"none": 0, "kernel_sum": 1, "divergence": 2}

_MIN_DIST = 0.01  # pairs closer than 0.01 h are separated to 0.01 h along x (crm.md §1.3)
_VISC_EPS = 0.01  # mu_ij regulariser, times h^2 (crm.md §2.3)
_PPST_RANGE = 1.25  # PPST acts within 1.25 fictitious spacings (crm.md §2.9)
_PPST_FLOOR = -0.1  # lower clamp of the PPST overlap [-]
_PPST_LIMIT = 0.05  # PPST shift speed at most 5 % of the particle speed [-]


@ti.func
def ppst_term(
    rij: ti.math.vec3, r: ti.f32, spacing: ti.f32, push: ti.f32, pull: ti.f32
) -> ti.math.vec3:
    """PPST shift direction of one pair (crm.md §2.9); spacing [m], push / pull [-]."""
    out = ti.math.vec3(0.0)
    if r < _PPST_RANGE * spacing:
        overlap = 1.0 - r * (1.0 / spacing)  # (spacing - r) / spacing; 1/spacing is hoisted
        beta = push if overlap > 0.0 else pull
        out = (beta * ti.max(overlap, _PPST_FLOOR) / r) * rij
    return out


@ti.func
def pair_density_terms(rhoi: ti.f32, rhoj: ti.f32, m: ti.f32):
    """(1/rho_j^2, 2/(rho_i + rho_j), V_j = m/rho_j) for a pair with variable density."""
    return 1.0 / (rhoj * rhoj), 2.0 / (rhoi + rhoj), m / rhoj


@ti.kernel
def compute_rhs(
    x: V3,
    v: V3,
    sig: V6,
    rho: F1,
    typ: B1,
    act: B1,
    n: ti.i32,
    nbr_start: I1,
    nbr_end: I1,
    nbr: I1,
    moved: F1,
    reach: ti.f32,
    acc: V3,
    dsig: V6,
    drho: F1,
    vs: V3,
    fs: B1,
    wrench: ti.i32,
    reset_dt: ti.i32,
    dt_min: F1,
    prm: F1,
    kind: ti.template(),
    bilateral: ti.template(),
    shifting: ti.template(),
    free_surface: ti.template(),
    uniform: ti.template(),
):
    """Derivatives of every active soil particle and the wrench on every body (see module).

    ``uniform`` (compile-time): all densities equal rho0 (density reset), so the pair
    factors 1/rho^2, 2/(rho_i + rho_j) and V_j are constants taken out of the sums.
    """
    h = prm[par.H]
    m = prm[par.MASS]
    cs = prm[par.CS]
    visc = m * prm[par.ALPHA] * h * cs
    support2 = (2.0 * h) ** 2
    min_dist = _MIN_DIST * h
    gravity = ti.math.vec3(prm[par.GX], prm[par.GY], prm[par.GZ])
    w_self = kernel_value(0.0, h, kind)
    # read once: the compiler cannot hoist loads of prm past the stores of the loop
    ppst_spacing = prm[par.PPST_SPACING]
    ppst_push = prm[par.PPST_PUSH]
    ppst_pull = prm[par.PPST_PULL]
    if reset_dt == 1:
        dt_min[0] = 1.0e30
    for i in range(n):
        t = ti.cast(typ[i], ti.i32)
        if (t == SOIL and act[i] == 1) or (t == BODY and wrench == 1):
            xi = x[i]
            vi = v[i]
            rhoi = rho[i]
            si = sig[i] / (rhoi * rhoi)
            a = ti.math.vec3(0.0)
            L = ti.math.mat3(0.0)
            grad_sum = ti.math.vec3(0.0)  # uniform density: sums factored out of the loop
            stress_sum = ti.math.vec3(0.0)
            visc_sum = ti.math.vec3(0.0)
            rate = 0.0
            ksum = 0.0
            divr = 0.0
            xsph = ti.math.vec3(0.0)
            ppst = ti.math.vec3(0.0)
            mu_max = 0.0
            for p in range(nbr_start[i], list_end(i, nbr_start, nbr_end, moved, reach)):
                j = nbr[p]
                rij = xi - x[j]
                r2 = rij.dot(rij)
                if r2 < support2:
                    r = ti.sqrt(r2)
                    if r < min_dist:
                        rij = ti.math.vec3(min_dist, 0.0, 0.0)
                        r = min_dist
                    w, g = kernel_pair(r, h, kind)
                    gw = g * rij
                    vij = vi - v[j]
                    mu_ij = vij.dot(rij) / (r * r + _VISC_EPS * h * h)
                    if ti.static(not bilateral):  # noqa: SIM102 (compile-time branch)
                        if mu_ij > 0.0:
                            mu_ij = 0.0
                    vol = 0.0
                    mean_inv = 0.0
                    if ti.static(uniform):
                        grad_sum += gw
                        stress_sum += stress_dot(sig[j], gw)
                        visc_sum += mu_ij * gw
                    else:
                        inv2, mean_inv_j, vol_j = pair_density_terms(rhoi, rho[j], m)
                        vol = vol_j
                        mean_inv = mean_inv_j
                        a += m * stress_dot(si + sig[j] * inv2, gw) + (visc * mean_inv * mu_ij) * gw
                    if t == SOIL:
                        rate += vij.dot(gw)
                        if ti.static(uniform):
                            L -= vij.outer_product(gw)
                        else:
                            L -= vol * vij.outer_product(gw)
                        mu_max = ti.max(mu_max, ti.abs(h * mu_ij))
                        if ti.static(free_surface == 1):
                            ksum += w if ti.static(uniform) else vol * w
                        if ti.static(free_surface == 2):
                            divr -= rij.dot(gw) if ti.static(uniform) else vol * rij.dot(gw)
                        if ti.static(shifting != 0):  # noqa: SIM102 (compile-time branch)
                            if typ[j] == SOIL:
                                if ti.static(shifting == 1 or shifting == 3):
                                    xsph -= (
                                        w * vij if ti.static(uniform) else m * w * mean_inv * vij
                                    )
                                if ti.static(shifting >= 2):
                                    ppst += ppst_term(rij, r, ppst_spacing, ppst_push, ppst_pull)
            vol_i = m / rhoi
            if ti.static(uniform):
                # rho_j = rho_i: every pair factor is a constant of particle i
                a = (m / (rhoi * rhoi)) * (stress_dot(sig[i], grad_sum) + stress_sum)
                a += (visc / rhoi) * visc_sum
                L *= vol_i
                ksum *= vol_i
                divr *= vol_i
                xsph *= vol_i
            ksum += w_self * vol_i
            rate *= m
            if t == SOIL:
                a += gravity
                dsig[i] = jaumann_rate(sig[i], L, prm)
                drho[i] = rate
                shift = prm[par.XSPH_EPS] * xsph
                if ti.static(shifting >= 2):
                    speed = vi.norm()
                    push = speed * ppst
                    limit = _PPST_LIMIT * speed
                    if push.norm() > limit:
                        push *= limit / (push.norm() + 1e-12)
                    shift += push
                vs[i] = shift
                flag = 0
                if ti.static(free_surface == 1):
                    flag = ti.cast(ksum < prm[par.FS_THRESHOLD], ti.i32)
                if ti.static(free_surface == 2):
                    flag = ti.cast(divr < prm[par.FS_THRESHOLD], ti.i32)
                fs[i] = ti.cast(flag, ti.i8)
                dt_cfl = h / (cs + mu_max)
                dt_acc = ti.sqrt(h / ti.max(a.norm(), 1e-12))
                lower_to(dt_min, 0, ti.min(dt_cfl, dt_acc))
            acc[i] = a
