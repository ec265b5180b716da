"""What sets the low-slip deficit of the wheel-drawbar case: one change at a time, against data.

The wheel-drawbar case (docs/validation.md §5) finds the simulated smooth wheel pulling
0.06-0.16 of its load less than Pavlov and Johnson's at slips up to 0.5. This runs the same
drive (``validation.cases.wheel_drawbar.simulate``) at the slips in ``SLIPS`` with one terrain
setting, sand field, carriage speed or drive length changed per variant, journals each run
(one JSON line, skipped on a rerun), and writes the table of DP/W per variant and slip next to
the experiments. With ``--press`` it presses the wheel into each variant's bed instead
(``validation.cases.wheel_drawbar.simulate_press``), for the variants that change the soil,
the numerics or the bed's settle, into the same journal.

Usage::

    python scripts/wheel_ablation.py --out out/wheel_ablation [--spacing 0.02] [--only NAME,...]
    python scripts/wheel_ablation.py --out out/wheel_ablation --press
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from validation.cases import wheel_drawbar, wheel_tests
from validation.journal import append_record, latest_records

#: the slips run per variant: the two with the largest deficit and the top of the range
SLIPS = (0.0, 0.231, 0.9)


def dilatant(name: str, soil: dict[str, float]) -> Variant:
    """A variant with the dilatancy law's sand fields ``soil``, which needs the density as a
    state (docs/terrain.md §5.6)."""
    return Variant(name, {"density_reset": False}, soil)


def hardening_soil(ratio: float, dilatancy: float) -> dict[str, float]:
    """Sand fields of a bed ``ratio`` = rho_c / rho looser than its critical state whose
    friction at the start, mu + tan(psi_0), is the sand's tan 29 deg: compacting, it grows
    stronger than the default sand (docs/terrain.md §5.6)."""
    mu = math.tan(math.radians(wheel_tests.SAND_FRICTION_DEG)) + dilatancy * (1.0 - 1.0 / ratio)
    return {"mu_s": mu, "mu_2": mu, "dilatancy": dilatancy, "critical_density_ratio": ratio}


@dataclass(frozen=True)
class Variant:
    """One change against the case's default: terrain settings, sand fields, the carriage
    speed [m/s], the drive's length (in units of the case's 10 cm), or how the bed settles
    (``bed_settle``, one of ``validation.cases.settling.BED_SETTLES``; None: the case's, a
    drive's bin falling into its weight under the resting wheel and a press's bed settled
    with light damping), or where the wheel's markers sit (``marker_placement``,
    docs/vehicle.md §2.3)."""

    name: str
    settings: dict[str, Any] = field(default_factory=dict)
    soil: dict[str, float] = field(default_factory=dict)
    travel_speed: float = wheel_drawbar.TRAVEL_SPEED
    drive_scale: float = 1.0
    bed_settle: str | None = None
    marker_placement: str = "on_surface"


VARIANTS = (
    Variant("default"),
    Variant("kernel-sum free surface", {"free_surface": "kernel_sum"}),
    Variant("no free-surface test", {"free_surface": "none"}),
    Variant("artificial viscosity 0.02", {"viscosity_alpha": 0.02}),
    Variant("E = 10 MPa", {}, {"E": 1.0e7}),
    # the model's only volume change is elastic: does a more compressible soil resist less?
    # (Poisson's ratio moves the bulk modulus K at almost the same shear modulus G: x1.18 at
    # nu = 0.1, x0.9 at 0.45)
    Variant("E = 0.3 MPa", {}, {"E": 3.0e5}),
    Variant("nu = 0.1 (K halved)", {}, {"nu": 0.1}),
    Variant("nu = 0.45 (K x4)", {}, {"nu": 0.45}),
    # the sand's friction angle is an angle of repose; a peak angle of a sand is larger
    Variant("friction angle 35 deg", {}, {"mu_s": 0.7002, "mu_2": 0.7002}),
    # the case drives five times faster than the experiments (1 cm/s) to stay affordable
    Variant("carriage 2.5 cm/s", travel_speed=0.025),
    Variant("carriage 1 cm/s (experiments')", travel_speed=0.01),
    # is the DP of the case's 10 cm drive steady? The same window after 30 cm
    Variant("drive 30 cm", drive_scale=3.0),
    Variant("drive 30 cm at 1 cm/s", travel_speed=0.01, drive_scale=3.0),
    # a compacted region can carry more mass per volume only if the density is a state
    Variant("density as a state", {"density_reset": False}),
    # plastic volume change: a bed looser than its critical state compacts where it yields
    # and its friction is mu + tan(psi) (docs/terrain.md §5.6); no data fix rho_c or K for
    # this sand, so the variants span plausible states of its bed
    dilatant(
        "compaction (rho_c/rho = 1.05; K = 2)", {"dilatancy": 2.0, "critical_density_ratio": 1.05}
    ),
    dilatant(
        "compaction (rho_c/rho = 1.1; K = 2)", {"dilatancy": 2.0, "critical_density_ratio": 1.1}
    ),
    dilatant(
        "compaction (rho_c/rho = 1.1; K = 5)", {"dilatancy": 5.0, "critical_density_ratio": 1.1}
    ),
    # the other side: a bed denser than its critical state is stronger and dilates as it yields
    dilatant(
        "dilation (rho_c/rho = 0.95; K = 2)", {"dilatancy": 2.0, "critical_density_ratio": 0.95}
    ),
    # the same looseness, but a bed that starts as strong as the sand and hardens as it
    # compacts: the loose variants above also start weaker (mu + tan(psi_0) = 0.46 and 0.37)
    dilatant(
        "compaction hardening (rho_c/rho = 1.05; K = 2; start at tan 29 deg)",
        hardening_soil(1.05, 2.0),
    ),
    dilatant(
        "compaction hardening (rho_c/rho = 1.1; K = 2; start at tan 29 deg)",
        hardening_soil(1.1, 2.0),
    ),
    # the authors' own wheel-soil model needed a cohesion of 1 kPa to fit these runs
    Variant("cohesion 1 kPa (the authors' fitted value)", {}, {"cohesion": 1000.0}),
    # a bed that falls into its weight rings down, hangs on its walls and keeps a high
    # lateral stress (validation.md §3.3): one that creeps into it, in uniaxial strain
    Variant("bed settled quasi-statically", bed_settle="quasi_static"),
    # the wheel of its design size: markers d0/2 inside its surfaces, sheared with the
    # surface's speed (docs/traction.md §6)
    Variant(
        "inset markers with the surface's velocity",
        {"body_velocity": "surface"},
        marker_placement="inset",
    ),
)


def run_key(variant: Variant, slip: float | None, spacing: float) -> str:
    """The journal key of one (variant, slip) drive at ``spacing`` [m], or with ``slip``
    None of the variant's press."""
    what = "press" if slip is None else f"s={slip:g}"
    return f"{variant.name}/{what}/d0={spacing:g}"


def pressable(variant: Variant) -> bool:
    """Whether a press tells the variant from the default: it changes the soil, the
    numerics, the bed's settle or the markers, not only the carriage speed or the drive's
    length."""
    changes = variant.settings or variant.soil or variant.bed_settle
    return bool(changes) or variant.marker_placement != "on_surface" or variant.name == "default"


def table(rows: dict[str, dict[str, Any]], spacing: float) -> str:
    """Markdown table: DP/W per variant (rows) and slip (columns), experiments first."""
    points = {p.slip: p for p in wheel_tests.measured_points("smooth")}
    head = "| variant | " + " | ".join(f"s = {s:g}" for s in SLIPS) + " |"
    lines = [head, "|---|" + "---|" * len(SLIPS)]
    lines.append(
        "| experiment (band) | "
        + " | ".join(
            f"{points[s].ratio_mean:+.3f} ({points[s].band[0]:+.3f}, {points[s].band[1]:+.3f})"
            for s in SLIPS
        )
        + " |"
    )
    for variant in VARIANTS:
        cells = []
        for slip in SLIPS:
            row = rows.get(run_key(variant, slip, spacing))
            if row is None:
                cells.append("—")
            elif row["status"] != "ok":
                cells.append(row["status"])
            else:
                cells.append(f"{row['ratio']:+.3f} ({1e3 * row['sinkage_m']:.1f} mm)")
        lines.append(f"| {variant.name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    """Run the missing (variant, slip) drives, then write ``table.md``."""
    from tqdm import tqdm

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/wheel_ablation", help="output folder")
    parser.add_argument("--spacing", type=float, default=0.02, help="particle spacing [m]")
    parser.add_argument("--only", default="", help="comma-separated variant names to run")
    parser.add_argument("--press", action="store_true", help="press the variants, not drive")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    journal = out / "journal.jsonl"
    wanted = {name.strip() for name in args.only.split(",") if name.strip()}
    points = {p.slip: p for p in wheel_tests.measured_points("smooth")}
    done = latest_records(journal)
    slips = [None] if args.press else SLIPS
    todo = [
        (variant, slip)
        for variant in VARIANTS
        for slip in slips
        if (not wanted or variant.name in wanted)
        and (slip is not None or pressable(variant))
        and run_key(variant, slip, args.spacing) not in done
    ]
    for variant, slip in tqdm(todo, desc="runs"):
        key = run_key(variant, slip, args.spacing)
        if slip is None:
            record = wheel_drawbar.simulate_press(
                args.spacing,
                settings=variant.settings,
                soil=variant.soil,
                bed_settle=variant.bed_settle or "light_damping",
                marker_placement=variant.marker_placement,
            )
        else:
            record = wheel_drawbar.simulate(
                points[slip],
                args.spacing,
                slip_at_effective_rim=False,  # the rig's datum, the same for every variant
                settings=variant.settings,
                soil=variant.soil,
                travel_speed=variant.travel_speed,
                drive_scale=variant.drive_scale,
                bed_settle=variant.bed_settle,
                marker_placement=variant.marker_placement,
            )
        done[key] = {"key": key, "variant": variant.name, **record}
        append_record(journal, done[key])
    (out / "table.md").write_text(table(done, args.spacing))


if __name__ == "__main__":
    main()
