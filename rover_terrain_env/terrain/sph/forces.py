"""The SPH right-hand side of the CRM equations: one pass over the neighbour lists.

For every active soil particle i (sums over its neighbours j within 2h, BCE included):

* momentum (docs/terrain.md §4.2): a_i = sum_j m (sigma_i/rho_i^2 + sigma_j/rho_j^2) . grad_i W_ij
  + artificial viscosity (docs/terrain.md §4.3):
  sum_j m alpha h c_s 2/(rho_i+rho_j) mu_ij grad_i W_ij with
  mu_ij = v_ij . r_ij / (r^2 + 0.01 h^2) (bilateral: always; unilateral: only if approaching)
  + gravity;
* continuity (docs/terrain.md §4.1): drho_i/dt = sum_j m v_ij . grad_i W_ij;
* velocity gradient (docs/terrain.md §4.4):
  L_i = sum_j V_j (v_j - v_i) (x) grad_i W_ij, V_j = m/rho_j, and from it the Jaumann stress
  rate (rheology.jaumann_rate);
* free-surface indicator (docs/terrain.md §7): kernel sum V_i W(0) + sum_j V_j W_ij (formula
  set "paper_code") or div r = -sum_j V_j r_ij . grad_i W_ij ("chrono");
* shifting velocity (docs/terrain.md §6), soil neighbours only:
  XSPH eps sum_j m (v_j - v_i) W_ij / rho_ij and/or PPST.

For a rigid-body BCE marker k the same momentum and viscosity sums over its soil neighbours
give a_k, and F_k = m a_k is the force of the soil on the body (docs/terrain.md §8.4);
:mod:`rover_terrain_env.terrain.sph.wrench` reduces them to a force and a torque per body in a
fixed order. With a variable time step (compile-time ``variable_dt``) each soil particle also
lowers the step candidate min_i min(h/(c + max_j |h mu_ij|), sqrt(h/|a_i|)) (docs/terrain.md
§9.3; c the fastest elastic signal) into ``dt_min``. These are Taichi functions:
:func:`rover_terrain_env.terrain.stepping.integrate.rk2_stage`
evaluates them and advances each particle in the same pass.
"""

import taichi as ti

from rover_terrain_env.terrain import parameter_array as par
from rover_terrain_env.terrain.particles.arrays import SOIL, lower_to, vec6
from rover_terrain_env.terrain.particles.records import density, position, stress, velocity
from rover_terrain_env.terrain.particles.records import kind as kind_of
from rover_terrain_env.terrain.sph.rheology import jaumann_rate, stress_dot
from rover_terrain_env.terrain.sph.smoothing import kernel_pair, kernel_value

#: shifting codes (compile-time)
SHIFT_CODES = {"none": 0, "xsph": 1, "ppst": 2, "ppst_xsph": 3}
#: free-surface codes (compile-time)
FREE_SURFACE_CODES = {"none": 0, "kernel_sum": 1, "divergence": 2}

_MIN_DIST = 0.01  # pairs closer than 0.01 h are separated to 0.01 h along x (docs/terrain.md §2.2)
_VISC_EPS = 0.01  # mu_ij regulariser, times h^2 (docs/terrain.md §4.3)
_PPST_RANGE = 1.25  # PPST acts within 1.25 fictitious spacings (docs/terrain.md §6)
_PPST_FLOOR = -0.1  # lower clamp of the PPST overlap [-]
_PPST_LIMIT = 0.05  # PPST shift speed at most 5 % of the particle speed [-]


@ti.func
def ppst_term(
    rij: ti.math.vec3, r: ti.f32, spacing: ti.f32, push: ti.f32, pull: ti.f32
) -> ti.math.vec3:
    """PPST shift direction of one pair (docs/terrain.md §6); spacing [m], push / pull [-]."""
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


@ti.func
def pair_kinematics(
    rij: ti.math.vec3,
    r2: ti.f32,
    vij: ti.math.vec3,
    h: ti.f32,
    kind: ti.template(),
    bilateral: ti.template(),
):
    """(r_ij, r, W, grad_i W, mu_ij) of a pair within the support, for r_ij = x_i - x_j [m]
    and v_ij = v_i - v_j [m/s]; pairs closer than 0.01 h are separated to 0.01 h along x
    (docs/terrain.md §2.2); mu_ij = v_ij . r_ij / (r^2 + 0.01 h^2) [1/s] (docs/terrain.md §4.3)."""
    r = ti.sqrt(r2)
    min_dist = _MIN_DIST * h
    if r < min_dist:
        rij = ti.math.vec3(min_dist, 0.0, 0.0)
        r = min_dist
    w, g = kernel_pair(r, h, kind)
    mu_ij = vij.dot(rij) / (r * r + _VISC_EPS * h * h)
    if ti.static(not bilateral):  # noqa: SIM102 (compile-time branch)
        if mu_ij > 0.0:
            mu_ij = 0.0
    return rij, r, w, g * rij, mu_ij


@ti.func
def neighbour_sums(
    xi: ti.math.vec3,
    vi: ti.math.vec3,
    rhoi: ti.f32,
    si: vec6,
    rec: ti.template(),
    nbr: ti.template(),
    begin: ti.i32,
    end: ti.i32,
    prm: ti.template(),
    kind: ti.template(),
    bilateral: ti.template(),
    shifting: ti.template(),
    free_surface: ti.template(),
    uniform: ti.template(),
    variable_dt: ti.template(),
    soil: ti.template(),
):
    """The pair sums of particle i over its list ``nbr[begin:end]`` (see module).

    Returns (a, grad_sum, stress_sum, visc_sum, L, rate, ksum, divr, xsph, ppst, mu_max).
    With ``uniform`` the momentum is left as the three sums of grad W, sigma_j . grad W and
    mu_ij grad W (see :func:`momentum`) and L, ksum, divr, xsph lack the factor V_i; without
    it ``a`` holds the momentum sums. ``soil`` (compile-time) False: a body marker, which
    needs the momentum only; ``mu_max`` (max |mu_ij|) only with ``variable_dt``.
    """
    h = prm[par.H]
    m = prm[par.MASS]
    visc = m * prm[par.ALPHA] * h * prm[par.CS]
    support2 = (2.0 * h) ** 2
    ppst_spacing = prm[par.PPST_SPACING]
    ppst_push = prm[par.PPST_PUSH]
    ppst_pull = prm[par.PPST_PULL]
    a = ti.math.vec3(0.0)
    grad_sum = ti.math.vec3(0.0)
    stress_sum = ti.math.vec3(0.0)
    visc_sum = ti.math.vec3(0.0)
    L = ti.math.mat3(0.0)
    rate = 0.0
    ksum = 0.0
    divr = 0.0
    xsph = ti.math.vec3(0.0)
    ppst = ti.math.vec3(0.0)
    mu_max = 0.0
    for p in range(begin, end):
        rj = rec[nbr[p]]
        rij = xi - position(rj)
        r2 = rij.dot(rij)
        if r2 < support2:
            vij = vi - velocity(rj)
            rij, r, w, gw, mu_ij = pair_kinematics(rij, r2, vij, h, kind, bilateral)
            vol = 1.0  # V_j, factored out with uniform density
            mean_inv = 1.0
            if ti.static(uniform):
                grad_sum += gw
                stress_sum += stress_dot(stress(rj), gw)
                visc_sum += mu_ij * gw
            else:
                inv2, mean_inv_j, vol_j = pair_density_terms(rhoi, density(rj), m)
                vol, mean_inv = vol_j, mean_inv_j
                a += m * stress_dot(si + stress(rj) * inv2, gw)
                a += (visc * mean_inv * mu_ij) * gw
            if ti.static(soil):
                if ti.static(variable_dt):
                    mu_max = ti.max(mu_max, ti.abs(mu_ij))
                L -= vol * vij.outer_product(gw)
                if ti.static(not uniform):  # uniform: rate = -tr(L) (see soil_rhs)
                    rate += vij.dot(gw)
                if ti.static(free_surface == 1):
                    ksum += vol * w
                if ti.static(free_surface == 2):
                    divr -= vol * rij.dot(gw)
                if ti.static(shifting != 0):  # noqa: SIM102 (compile-time branch)
                    if kind_of(rj) == SOIL:
                        if ti.static(shifting == 1 or shifting == 3):
                            xsph -= (m * w * mean_inv if ti.static(not uniform) else w) * vij
                        if ti.static(shifting >= 2):
                            ppst += ppst_term(rij, r, ppst_spacing, ppst_push, ppst_pull)
    return a, grad_sum, stress_sum, visc_sum, L, rate, ksum, divr, xsph, ppst, mu_max


@ti.func
def momentum(
    a: ti.math.vec3,
    grad_sum: ti.math.vec3,
    stress_sum: ti.math.vec3,
    visc_sum: ti.math.vec3,
    sig_i: vec6,
    rhoi: ti.f32,
    prm: ti.template(),
    uniform: ti.template(),
) -> ti.math.vec3:
    """Stress-divergence plus viscosity acceleration [m/s^2] from :func:`neighbour_sums`:
    with uniform density rho_j = rho_i makes every pair factor a constant of particle i."""
    out = a
    if ti.static(uniform):
        m = prm[par.MASS]
        visc = m * prm[par.ALPHA] * prm[par.H] * prm[par.CS]
        out = (m / (rhoi * rhoi)) * (stress_dot(sig_i, grad_sum) + stress_sum)
        out += (visc / rhoi) * visc_sum
    return out


@ti.func
def soil_rhs(
    ri: ti.template(),
    rec: ti.template(),
    nbr: ti.template(),
    begin: ti.i32,
    end: ti.i32,
    dt_min: ti.template(),
    prm: ti.template(),
    kind: ti.template(),
    bilateral: ti.template(),
    shifting: ti.template(),
    free_surface: ti.template(),
    uniform: ti.template(),
    variable_dt: ti.template(),
):
    """Time derivatives of the active soil particle with pair record ``ri`` over its list
    ``nbr[begin:end]`` (see module).

    Returns (dv/dt [m/s^2], d sigma/dt [Pa/s] (Jaumann rate, 6 components), d rho/dt
    [kg/m^3/s], shifting velocity [m/s], free-surface flag 0/1). ``uniform``
    (compile-time): all densities equal rho0 (density reset), so the pair factors 1/rho^2,
    2/(rho_i + rho_j) and V_j are constants taken out of the sums. With ``variable_dt`` the
    particle's step candidate is lowered into ``dt_min[0]``.
    """
    h = prm[par.H]
    m = prm[par.MASS]
    xi = position(ri)
    vi = velocity(ri)
    rhoi = density(ri)
    sig_i = stress(ri)
    si = sig_i / (rhoi * rhoi)
    a, g_sum, s_sum, v_sum, L, rate, ksum, divr, xsph, ppst, mu_max = neighbour_sums(
        xi,
        vi,
        rhoi,
        si,
        rec,
        nbr,
        begin,
        end,
        prm,
        kind,
        bilateral,
        shifting,
        free_surface,
        uniform,
        variable_dt,
        True,
    )
    gravity = ti.math.vec3(prm[par.GX], prm[par.GY], prm[par.GZ])
    a = momentum(a, g_sum, s_sum, v_sum, sig_i, rhoi, prm, uniform) + gravity
    vol_i = m / rhoi
    if ti.static(uniform):
        # L, ksum, divr and xsph lack V_i; the continuity sum is -tr(L) / V_i
        rate = -L.trace()
        L *= vol_i
        ksum *= vol_i
        divr *= vol_i
        xsph *= vol_i
    ksum += kernel_value(0.0, h, kind) * vol_i
    shift = prm[par.XSPH_EPS] * xsph
    if ti.static(shifting >= 2):
        speed = vi.norm()
        push = speed * ppst
        limit = _PPST_LIMIT * speed
        if push.norm() > limit:
            push *= limit / (push.norm() + 1e-12)
        shift += push
    flag = 0
    if ti.static(free_surface == 1):
        flag = ti.cast(ksum < prm[par.FS_THRESHOLD], ti.i32)
    if ti.static(free_surface == 2):
        flag = ti.cast(divr < prm[par.FS_THRESHOLD], ti.i32)
    if ti.static(variable_dt):
        dt_cfl = h / (prm[par.WAVE_SPEED] + h * mu_max)
        dt_acc = ti.sqrt(h / ti.max(a.norm(), 1e-12))
        lower_to(dt_min, 0, ti.min(dt_cfl, dt_acc))
    return a, jaumann_rate(sig_i, L, prm), m * rate, shift, flag


@ti.func
def marker_acceleration(
    ri: ti.template(),
    rec: ti.template(),
    nbr: ti.template(),
    begin: ti.i32,
    end: ti.i32,
    prm: ti.template(),
    kind: ti.template(),
    bilateral: ti.template(),
    uniform: ti.template(),
) -> ti.math.vec3:
    """a_k [m/s^2] of the body marker with pair record ``ri`` from its soil list (momentum
    and viscosity, no gravity): F_k = m a_k is the force of the soil on the body. The soil-only
    sums (shifting, free surface, step size) are compiled out."""
    xi = position(ri)
    rhoi = density(ri)
    sig_i = stress(ri)
    sums = neighbour_sums(
        xi,
        velocity(ri),
        rhoi,
        sig_i / (rhoi * rhoi),
        rec,
        nbr,
        begin,
        end,
        prm,
        kind,
        bilateral,
        0,
        0,
        uniform,
        False,
        False,
    )
    return momentum(sums[0], sums[1], sums[2], sums[3], sig_i, rhoi, prm, uniform)
