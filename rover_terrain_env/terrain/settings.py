"""Numerical settings of the SPH solver and the named formula sets.

Every default names its source. "paper" refers to the settings of the co-design paper's public
code (docs/terrain.md §13.1) and the paper-era Chrono::CRM formulas (docs/terrain.md §13);
"HEAD" to current Project Chrono. Where the two differ the choice is an option here, and the
formula switches come in two named sets (:data:`FORMULA_SETS`, docs/terrain.md §13.3):
``"paper_code"``, the formulas the paper's runs used, and ``"chrono"``, current Project
Chrono's, the default.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from rover_terrain_env.validation import (
    check_choice,
    check_int_range,
    check_known_keys,
    check_range,
)

KERNELS = ("wendland", "cubic")
VISCOSITY = ("bilateral", "unilateral")
SHIFTING = ("ppst_xsph", "xsph", "ppst", "none")
FREE_SURFACE = ("kernel_sum", "divergence", "none")
FORMULA_ERAS = ("paper", "head")
BCE_SIGNS = ("adami", "paper")
BCE_ACCELERATIONS = ("body", "rigid")
WALL_SLIPS = ("no_slip", "free_slip")
BODY_VELOCITIES = ("markers", "surface")

#: the switches that differ between the paper-era and current Chrono::CRM formulas, per set
FORMULA_SETS: dict[str, dict[str, str]] = {
    "paper_code": {
        "bulk_rate": "paper",
        "tension_cutoff": "paper",
        "free_surface": "kernel_sum",
        "bce_stress_sign": "paper",
    },
    "chrono": {
        "bulk_rate": "head",
        "tension_cutoff": "head",
        "free_surface": "divergence",
        "bce_stress_sign": "adami",
    },
}
DEFAULT_FORMULAS = "chrono"


@dataclass(frozen=True, kw_only=True)
class SPHSettings:
    """How the CRM equations are discretised and integrated.

    Attributes:
        formulas: the formula set the four formula switches below start from (a key of
            :data:`FORMULA_SETS`); a switch given explicitly overrides its set's value, and
            :attr:`formula_set` then reports ``"custom"``.
        kernel: "wendland" (Wendland C2, the paper's choice) or "cubic" (cubic spline, the
            Chrono library default); support radius 2h for both (docs/terrain.md §2.2).
        h_factor: smoothing length over spacing, h = h_factor * d0 [-]; 1.2 (paper and Chrono
            default, docs/terrain.md §2.2). Range [1.0, 1.5]: 3 BCE layers need
            h_factor <= 1.5 (docs/terrain.md §4.1).
        viscosity: "bilateral" (recommended for CRM, the paper's) or "unilateral" Monaghan
            artificial viscosity (docs/terrain.md §4.3).
        viscosity_alpha: alpha of the artificial viscosity [-]; 0.2 (paper code).
        shifting: particle shifting added to the position update only (docs/terrain.md §6);
            "ppst_xsph" is the paper's.
        xsph_eps: XSPH epsilon [-]; 0.5 (paper code).
        ppst_push, ppst_pull: PPST push / pull coefficients [-]; 3.0 / 1.0 (paper code).
        free_surface: free-surface test; flagged particles carry zero stress (docs/terrain.md §7).
            "kernel_sum" (paper-era: sum_j W_ij V0 below ``kernel_sum_threshold``),
            "divergence" (HEAD: div r below ``divergence_threshold``) or "none"; None: the
            formula set's.
        kernel_sum_threshold: paper-era free-surface limit [-]; 0.8 (paper code).
        divergence_threshold: HEAD free-surface limit [-]; 2.0 (Chrono default).
        bulk_rate: volumetric part of the Jaumann stress rate: "paper" K tr(D)/3 (paper-era
            code, used for the paper's results) or "head" K tr(D) (hypoelastic exact); the
            effective moduli of each: ``Soil.effective_moduli``. None: the formula set's.
        tension_cutoff: "paper": if p_trial < -c/mu_s the stress is zeroed; "head": p_trial is
            clamped at 0 and tau_max = mu p + c kept (docs/terrain.md §5.4). None: the set's.
        bce_stress_sign: sign of the hydrostatic term of the Adami stress extrapolation:
            "adami" (the sign consistent with Adami et al. 2012 and Chrono >= 10.0: the
            paper-era "+" is a sign slip that makes wall pressure *lower* than the soil's)
            or "paper" (the paper-era "+", kept for reproduction). None: the set's.
        bce_acceleration: the marker acceleration a_w in the Adami hydrostatic term
            (docs/terrain.md §8.3): "body" (default) takes the body's translational acceleration
            only; "rigid" each marker's full rigid-body acceleration a_b + al x r +
            w x (w x r), as Chrono does. Not part of a formula set: with "rigid" the
            centripetal term of a spinning wheel turns the contact pressure into suction
            that cohesionless soil cannot exert (it does not co-rotate with the rim).
        wall_slip: velocity of fixed walls in the Adami extrapolation: "no_slip" (default,
            the mean soil velocity mirrored) or "free_slip" (only its normal part mirrored,
            the normal estimated from the soil's weighted positions; docs/terrain.md §8.3).
        body_slip: the same choice for body markers (wheels, plates), applied to the soil's
            velocity relative to the marker's rigid motion: "no_slip" (default, as Chrono and
            the paper's code) shears the soil against the surface with its full internal
            friction; "free_slip" leaves the surface frictionless (docs/terrain.md §8.3).
        body_velocity: where a body marker's prescribed rigid velocity is taken: "markers"
            (default, as Chrono and the paper's code) at the marker itself, "surface" at the
            velocity point its body gave (``CRMTerrain.add_body``; a wheel's rim markers give
            the point of the surface the soil meets, d0/2 beyond the outer layer, so that a
            spinning rim shears the soil with the surface speed of the radius it presses
            with; docs/terrain.md §8.2). Not part of a formula set.
        density_reset: reset the density to rho after every stress update (both RK2
            stages), as Chrono does for mu(I) (docs/terrain.md §4.1): the density stays
            uniform and the pair sums use constants. False integrates the continuity
            equation and uses rho_i, rho_j and V_j = m / rho_j in the sums (HEAD "density as
            a state").
        cfl_factor: fixed step dt = cfl_factor * h / c [-], c the fastest elastic signal
            (the larger of c_s and the P-wave speed of the effective moduli,
            ``Soil.wave_speed``); 0.4 (Chrono's demos use 0.28-0.5, docs/terrain.md §9.2).
        time_step: fixed dt [s] overriding the CFL rule; None uses the rule.
        variable_time_step: recompute dt after every step from the CFL rule of Chrono HEAD,
            dt = variable_cfl * min_i min(h / (c + max_j |h mu_ij|), sqrt(h / |a_i|)),
            capped at the fixed dt (docs/terrain.md §9.3).
        variable_cfl: the factor of the variable rule [-]; 0.3 (Chrono HEAD).
        rebuild_interval: neighbour lists are rebuilt at least every k steps [-]; 1 (Chrono
            default; the paper code used 10). Lists built with a skin are also rebuilt early
            when a pair that can interact is missing from them: once two particles may
            together have moved more than the skin (soil from the measured displacements,
            body markers from the body poses), the particles that moved more than half of
            it are checked pair by pair (:mod:`~rover_terrain_env.terrain.neighbors.list_reuse`), so
            the lists never miss a pair; the active boxes follow the bodies at each rebuild.
        neighbor_skin: extra search radius used when rebuild_interval > 1, as a fraction of h;
            0.15. For the rover (wheels at ~1 m/s and 10 rad/s, 2 cm) 0.3 with k = 10 was
            fastest: lists live ~7 steps; a wider skin costs more in the pair loops than it
            saves in rebuilds (candidates grow like (1 + skin/2)^3).
        active_margin: extended active box = active box inflated by this many h on every side
            [-]; 4 (2 * support radius / h, docs/terrain.md §11).
        active_body_margin: each active box reaches at least this many support radii (2h)
            beyond its body's farthest marker [-], in [1.5, 10]; 2. Every soil particle a
            marker can pair with is then active, so it receives the reaction of the force it
            exerts on the body (docs/terrain.md §11).
        speed_limit_factor: a soil particle faster than this times c_s counts as divergence.
        domain_margin: soil farther than this outside the initial bounding box of all
            particles has left the domain [m]; 0.5.
        max_escaped_fraction: more than this fraction of soil particles outside the domain
            raises TerrainDivergenceError [-]; 0.01.
        check_interval: run the divergence check every this many steps [-]; 1. With a
            neighbour skin (rebuild_interval > 1 and neighbor_skin > 0) it runs every step
            (it measures the displacements).
    """

    formulas: str = DEFAULT_FORMULAS
    kernel: str = "wendland"
    h_factor: float = 1.2
    viscosity: str = "bilateral"
    viscosity_alpha: float = 0.2
    shifting: str = "ppst_xsph"
    xsph_eps: float = 0.5
    ppst_push: float = 3.0
    ppst_pull: float = 1.0
    free_surface: str | None = None
    kernel_sum_threshold: float = 0.8
    divergence_threshold: float = 2.0
    bulk_rate: str | None = None
    tension_cutoff: str | None = None
    bce_stress_sign: str | None = None
    bce_acceleration: str = "body"
    wall_slip: str = "no_slip"
    body_slip: str = "no_slip"
    body_velocity: str = "markers"
    density_reset: bool = True
    cfl_factor: float = 0.4
    time_step: float | None = None
    variable_time_step: bool = False
    variable_cfl: float = 0.3
    rebuild_interval: int = 1
    neighbor_skin: float = 0.15
    active_margin: float = 4.0
    active_body_margin: float = 2.0
    speed_limit_factor: float = 1.0
    domain_margin: float = 0.5
    max_escaped_fraction: float = 0.01
    check_interval: int = 1

    def __post_init__(self) -> None:
        check_choice("settings.formulas", self.formulas, FORMULA_SETS)
        for switch, value in FORMULA_SETS[self.formulas].items():
            if getattr(self, switch) is None:
                object.__setattr__(self, switch, value)
        check_choice("settings.kernel", self.kernel, KERNELS)
        check_range("settings.h_factor", self.h_factor, 1.0, 1.5)
        check_choice("settings.viscosity", self.viscosity, VISCOSITY)
        check_range("settings.viscosity_alpha", self.viscosity_alpha, 0.0, 10.0)
        check_choice("settings.shifting", self.shifting, SHIFTING)
        check_range("settings.xsph_eps", self.xsph_eps, 0.0, 1.0)
        check_range("settings.ppst_push", self.ppst_push, 0.0, 100.0)
        check_range("settings.ppst_pull", self.ppst_pull, 0.0, 100.0)
        check_choice("settings.free_surface", self.free_surface, FREE_SURFACE)
        check_range("settings.kernel_sum_threshold", self.kernel_sum_threshold, 0.0, 1.0)
        check_range("settings.divergence_threshold", self.divergence_threshold, 0.0, 3.0)
        check_choice("settings.bulk_rate", self.bulk_rate, FORMULA_ERAS)
        check_choice("settings.tension_cutoff", self.tension_cutoff, FORMULA_ERAS)
        check_choice("settings.bce_stress_sign", self.bce_stress_sign, BCE_SIGNS)
        check_choice("settings.bce_acceleration", self.bce_acceleration, BCE_ACCELERATIONS)
        check_choice("settings.wall_slip", self.wall_slip, WALL_SLIPS)
        check_choice("settings.body_slip", self.body_slip, WALL_SLIPS)
        check_choice("settings.body_velocity", self.body_velocity, BODY_VELOCITIES)
        check_range("settings.cfl_factor", self.cfl_factor, 0.0, 1.0, lo_open=True)
        if self.time_step is not None:
            check_range("settings.time_step", self.time_step, 0.0, 1.0, lo_open=True, unit="s")
        check_range("settings.variable_cfl", self.variable_cfl, 0.0, 1.0, lo_open=True)
        check_int_range("settings.rebuild_interval", self.rebuild_interval, 1, 100)
        check_range("settings.neighbor_skin", self.neighbor_skin, 0.0, 1.0)
        check_range("settings.active_margin", self.active_margin, 2.0, 10.0)
        check_range("settings.active_body_margin", self.active_body_margin, 1.5, 10.0)
        check_range(
            "settings.speed_limit_factor", self.speed_limit_factor, 0.0, 100.0, lo_open=True
        )
        check_range("settings.domain_margin", self.domain_margin, 0.0, 100.0, unit="m")
        check_range("settings.max_escaped_fraction", self.max_escaped_fraction, 0.0, 1.0)
        check_int_range("settings.check_interval", self.check_interval, 1, 10000)

    @property
    def formula_set(self) -> str:
        """The name of the formula set the four formula switches match, else "custom"."""
        switches = {name: getattr(self, name) for name in FORMULA_SETS[self.formulas]}
        for name, values in FORMULA_SETS.items():
            if switches == values:
                return name
        return "custom"

    @property
    def skin(self) -> float:
        """Neighbour-list skin as a fraction of h: 0 when lists are rebuilt every step."""
        return self.neighbor_skin if self.rebuild_interval > 1 else 0.0

    def to_dict(self) -> dict[str, object]:
        """The settings as a plain dict (JSON-able)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, object]) -> SPHSettings:
        """Build from a dict; unknown keys raise ParameterError."""
        check_known_keys("settings", values, [f.name for f in dataclasses.fields(cls)])
        return cls(**values)
