"""Which modelling choices set the traction of a wheel: a one-factor-at-a-time ablation.

The single-wheel rig (docs/scenarios.md §7) drives the default wheel up a slope with its
carriage free in x and z; the steady slip 1 - v / (omega r_o) measures traction (the less
slip, the more traction). Each variant changes one choice against a base: the formula set and
its switches (docs/terrain.md §13.3), the active box (docs/terrain.md §11) and the particle spacing.
Results are journaled (one JSON line per finished run, skipped on a rerun), then tabulated and
plotted; docs/traction.md discusses them.

Usage::

    python scripts/traction_ablation.py --out out/traction [--slope 10] [--only NAME,...]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: the settings rover results were made with before the named sets: paper-era rates and
#: free-surface test, the corrected boundary sign, each marker's rigid acceleration
EARLIER = {
    "bulk_rate": "paper",
    "tension_cutoff": "paper",
    "free_surface": "kernel_sum",
    "bce_stress_sign": "adami",
    "bce_acceleration": "rigid",
}
#: the switches a variant may change (recorded with every run)
SWITCHES = tuple(EARLIER)


@dataclass(frozen=True)
class Variant:
    """One rig run: a name, the spacing [m], settings overrides and rig overrides."""

    name: str
    spacing: float
    settings: dict[str, Any] = field(default_factory=dict)
    rig: dict[str, Any] = field(default_factory=dict)


VARIANTS = (
    Variant("earlier defaults", 0.02, EARLIER),
    Variant("earlier, body acceleration", 0.02, {**EARLIER, "bce_acceleration": "body"}),
    Variant("chrono formulas, rigid acceleration", 0.02, {"bce_acceleration": "rigid"}),
    Variant("default (chrono, body acceleration)", 0.02),
    Variant("default, bulk rate K tr D / 3", 0.02, {"bulk_rate": "paper"}),
    Variant("default, paper tension cutoff", 0.02, {"tension_cutoff": "paper"}),
    Variant("default, kernel-sum free surface", 0.02, {"free_surface": "kernel_sum"}),
    Variant("default, no free-surface test", 0.02, {"free_surface": "none"}),
    Variant("default, paper boundary sign", 0.02, {"bce_stress_sign": "paper"}),
    Variant("default, all soil active", 0.02, {}, {"active_domain_m": 0.0}),
    Variant(
        "paper_code formulas, rigid acceleration",
        0.02,
        {"formulas": "paper_code", "bce_acceleration": "rigid"},
    ),
    Variant("default, 3 cm", 0.03),
    Variant("default, 1.5 cm", 0.015),
    Variant("earlier defaults, 1.5 cm", 0.015, EARLIER),
)


def run_variant(variant: Variant, slope_deg: float) -> dict[str, Any]:
    """Run one variant on the rig; its steady means and settings as a JSON-able dict."""
    from rover_terrain_env.episode.rig import run_single_wheel
    from rover_terrain_env.terrain import SPHSettings

    settings = SPHSettings(**variant.settings)
    started = time.perf_counter()
    result = run_single_wheel(
        spacing=variant.spacing,
        arch="cpu",
        overrides={"slope_deg": slope_deg, **variant.rig},
        sph_settings=settings,
    )
    out = result.to_dict()
    return {
        "name": variant.name,
        "spacing": variant.spacing,
        "slope_deg": slope_deg,
        "formula_set": settings.formula_set,
        "settings": {k: getattr(settings, k) for k in SWITCHES},
        "rig": variant.rig,
        "status": out["status"],
        "slip": out["slip"],
        "sinkage_m": out["sinkage_m"],
        "torque_nm": out["torque_nm"],
        "wall_s": time.perf_counter() - started,
        "version": out["version"],
    }


def journaled(path: Path) -> dict[str, dict[str, Any]]:
    """Finished runs of the journal at ``path``, by name."""
    if not path.exists():
        return {}
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {row["name"]: row for row in rows}


def report(rows: list[dict[str, Any]], out: Path) -> None:
    """Write ``table.md`` and ``slip.png`` of the journaled runs into ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines = ["| variant | d0 [m] | formula set | status | slip | sinkage [mm] | torque [N m] |"]
    lines.append("|---|---|---|---|---|---|---|")
    for row in rows:
        slip = "—" if row["slip"] is None else f"{row['slip']:.3f}"
        sink = "—" if row["sinkage_m"] is None else f"{1e3 * row['sinkage_m']:.1f}"
        torque = "—" if row["torque_nm"] is None else f"{row['torque_nm']:.3f}"
        lines.append(
            f"| {row['name']} | {row['spacing']:g} | {row['formula_set']} | {row['status']} "
            f"| {slip} | {sink} | {torque} |"
        )
    (out / "table.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(7.5, 0.45 * len(rows) + 1.2), layout="constrained")
    names = [row["name"] for row in rows]
    slips = [row["slip"] if row["slip"] is not None else float("nan") for row in rows]
    ax.barh(names, slips, color="tab:orange")
    ax.invert_yaxis()
    ax.set_xlim(0.0, 1.0)
    ax.set_xlabel(f"steady slip on a {rows[0]['slope_deg']:g} deg slope (lower = more traction)")
    ax.set_title("Single-wheel rig, default wheel: one change at a time")
    fig.savefig(out / "slip.png", dpi=120)
    plt.close(fig)


def main() -> None:
    """Run the missing variants, then write the table and the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/traction", help="output folder")
    parser.add_argument("--slope", type=float, default=10.0, help="slope [deg] (default 10)")
    parser.add_argument("--only", default="", help="comma-separated variant names to run")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    journal = out / "journal.jsonl"
    wanted = {name.strip() for name in args.only.split(",") if name.strip()}
    from tqdm import tqdm

    done = journaled(journal)
    todo = [v for v in VARIANTS if v.name not in done and (not wanted or v.name in wanted)]
    for variant in tqdm(todo, desc="variants"):
        row = run_variant(variant, args.slope)
        with journal.open("a") as handle:
            handle.write(json.dumps(row) + "\n")
        done[variant.name] = row
    report([done[v.name] for v in VARIANTS if v.name in done], out)


if __name__ == "__main__":
    main()
