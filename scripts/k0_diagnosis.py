"""Why the settled bed's K0 exceeds its own law: one change at a time, with the bed's strain.

Settled with a light damping (20 /s, a twentieth of critical for the bed's fundamental mode),
the confined bed of the K0 case (docs/validation.md §3) rings down past its weight, and its
sigma_h / sigma_v lies well above the elastic nu / (1 - nu) that uniaxial strain gives. This
settles the same bed (``validation.cases.at_rest.settled_stress``, formula set ``"chrono"``)
with one change per variant and records, besides K0 and the carried weight, the middle
region's mean normal strains over the settle and the K0 that the elastic law gives for them
(``validation.cases.at_rest.elastic_k0``). If the bed were in uniaxial strain, that figure
would be nu / (1 - nu); a lateral squeeze raises it. Where it matches the measured K0, the
excess is the bed's kinematics, not its stress update.

Each run is one JSON line of ``<out>/k0_diagnostics.jsonl`` (skipped on a rerun), and
``<out>/k0_diagnostics_d<mm>mm.md`` tabulates them.

Usage::

    python scripts/k0_diagnosis.py --out validation/results --spacing 0.02
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rover_terrain_env.terrain import Soil, SPHSettings
from validation.cases import at_rest
from validation.journal import append_record, latest_records

#: settle dampings [1/s]. The bed's fundamental vertical mode, a quarter P wave over its
#: depth, has omega = pi c_p / (2 depth), about 220 rad/s for the default soil: 20 /s damps it
#: to 0.05 of critical (it rings down and overshoots its weight), 200 /s to about 0.45,
#: 1000 /s to about 2.3 (overdamped, it creeps into its weight); the case takes twice critical
RINGING = 20.0
DAMPINGS = (200.0, 1000.0)


@dataclass(frozen=True)
class Variant:
    """One change against the case: terrain settings, or the settle's damping [1/s] (None:
    the case's, ``validation.cases.settling.quasi_static_damping``)."""

    name: str
    settings: dict[str, Any] = field(default_factory=dict)
    damping: float | None = RINGING


VARIANTS = (
    Variant("the case: no-slip walls, twice critical damping", damping=None),
    Variant("no-slip walls, damping 20 /s"),
    # the rover's beds fall into their weight undamped during its hold
    Variant("no-slip walls, no damping", damping=0.0),
    # the side walls hang part of the weight by friction, and may lock lateral stress in
    Variant("free-slip walls, damping 20 /s", {"wall_slip": "free_slip"}),
    # the bed starts at zero stress and falls into its own weight: does the overshoot of the
    # ring-down leave lateral stress behind?
    *(
        Variant(f"free-slip walls, damping {damping:g} /s", {"wall_slip": "free_slip"}, damping)
        for damping in DAMPINGS
    ),
    # the shifting moves particles off their streamlines: does it squeeze the bed sideways?
    Variant("no-slip walls, damping 20 /s, no shifting", {"shifting": "none"}),
    Variant(
        "free-slip walls, damping 20 /s, no shifting",
        {"wall_slip": "free_slip", "shifting": "none"},
    ),
)


def run_variant(variant: Variant, spacing: float) -> dict[str, Any]:
    """Settle the bed with ``variant``'s change; the journal record (mean stresses [Pa],
    strains [-], K0 measured, of the strain and of the law, carried weight ratio)."""
    started = time.perf_counter()
    soil = Soil()
    settings = SPHSettings(formulas="chrono", **variant.settings)
    state = at_rest.settled_stress(soil, settings, spacing, damping=variant.damping)
    law, elastic, _ = at_rest.model_k0(soil, settings.bulk_rate)
    return {
        "variant": variant.name,
        "spacing": spacing,
        "settings_overrides": variant.settings,
        **{k: v for k, v in state.items() if not k.startswith("profile")},
        "k0": 0.5 * (state["sigma_xx"] + state["sigma_yy"]) / state["sigma_zz"],
        "k0_law": law,
        "k0_elastic": elastic,
        "sigma_zz_over_lithostatic": -state["sigma_zz"]
        / (soil.rho * at_rest.GRAVITY * state["depth"]),
        "wall_s": time.perf_counter() - started,
    }


def run_key(variant: Variant, spacing: float) -> str:
    """The journal key of ``variant`` at ``spacing`` [m]."""
    return f"{variant.name}/d0={spacing:g}"


def table(rows: dict[str, dict[str, Any]], spacing: float) -> str:
    """Markdown table of the variants run at ``spacing`` [m]."""
    lines = [
        "| variant | damping [1/s] | sigma_zz / rho g z | K0 | K0 of the strain | law "
        "| e_xx, e_yy [1e-4] | e_zz [1e-4] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for variant in VARIANTS:
        row = rows.get(run_key(variant, spacing))
        if row is None:
            continue
        lines.append(
            f"| {variant.name} | {row['damping']:.0f} | {row['sigma_zz_over_lithostatic']:.3f} "
            f"| {row['k0']:.3f} "
            f"| {row['k0_of_strain']:.3f} | {row['k0_law']:.3f} "
            f"| {1e4 * row['strain_xx']:.2f}, {1e4 * row['strain_yy']:.2f} "
            f"| {1e4 * row['strain_zz']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    """Run the missing variants, then write the table."""
    from tqdm import tqdm

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/k0_diagnosis", help="output folder")
    parser.add_argument("--spacing", type=float, default=0.02, help="particle spacing [m]")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    journal = out / "k0_diagnostics.jsonl"
    done = latest_records(journal)
    todo = [v for v in VARIANTS if run_key(v, args.spacing) not in done]
    for variant in tqdm(todo, desc="variants"):
        key = run_key(variant, args.spacing)
        done[key] = {"key": key, **run_variant(variant, args.spacing)}
        append_record(journal, done[key])
    text = table(done, args.spacing)
    (out / f"k0_diagnostics_d{1000 * args.spacing:g}mm.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
