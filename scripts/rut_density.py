"""The soil's density and pressure in and beside the rut at the end of one wheel-drawbar drive.

With the density as a state (``SPHSettings(density_reset=False)``) the density follows the
continuity equation, and with the dilatancy law (docs/terrain.md §5.6) it carries the
plastic volume change. This drives the smooth wheel of the wheel-drawbar case
(docs/validation.md §5) at 2 cm and one slip, then prints rho/rho0 (mean, 5th and 95th
percentiles) and the mean pressure of three regions, each split into the bed's top and
bottom halves (6 cm each): the rut the wheel has left (within 4 cm of its mid-plane, 2 to
8 cm along the bin from the wheel's start, which includes the pit it sank into at rest and
the stretch of its spin-up), the bed ahead (25 to 35 cm) and the bed beside (more than
10 cm from the mid-plane). With ``--out`` the figures are also written as JSON.
docs/traction.md §4 quotes its output (``validation/results/rut_density/``).

Usage::

    python scripts/rut_density.py --slip 0 --out validation/results/rut_density/state-s0.json
    python scripts/rut_density.py --slip 0 \
        --soil '{"dilatancy": 2, "critical_density_ratio": 1.1}' \
        --out validation/results/rut_density/compaction-1.1-K2-s0.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from rover_terrain_env.terrain import CRMTerrain
from validation.cases import wheel_drawbar, wheel_tests


def regions(x: np.ndarray, start_x: float) -> dict[str, np.ndarray]:
    """Masks of the three regions over particle positions ``x`` (n, 3) [m]."""
    along = x[:, 0] - start_x
    off = np.abs(x[:, 1] - 0.5 * (x[:, 1].min() + x[:, 1].max()))
    return {
        "rut": (off < 0.04) & (along > 0.02) & (along < 0.08),
        "ahead": (off < 0.04) & (along > 0.25) & (along < 0.35),
        "beside": off > 0.1,
    }


def main() -> None:
    """Run one drive and print the three regions' density and pressure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    slips = sorted(p.slip for p in wheel_tests.measured_points("smooth"))
    parser.add_argument("--slip", type=float, default=0.0, choices=slips, help="measured slip")
    parser.add_argument("--soil", default="{}", help="sand field overrides (JSON)")
    parser.add_argument("--spacing", type=float, default=0.02, help="particle spacing [m]")
    parser.add_argument("--out", type=Path, default=None, help="JSON file of the figures")
    args = parser.parse_args()
    soil = json.loads(args.soil)
    points = {p.slip: p for p in wheel_tests.measured_points("smooth")}
    fields: dict[str, np.ndarray] = {}

    def read(terrain: CRMTerrain, _time: float) -> None:  # the last sample's fields stay
        fields["x"] = terrain.positions()
        fields["rho"] = terrain.densities() / terrain.soil.rho
        fields["p"] = -np.trace(terrain.stress(), axis1=1, axis2=2) / 3.0

    record = wheel_drawbar.simulate(
        points[args.slip],
        args.spacing,
        slip_at_effective_rim=False,  # the ablation's datum, whose variants it inspects
        settings={"density_reset": False},
        soil=soil,
        on_sample=read,
    )
    print(f"DP/W {record['ratio']:+.3f}, sinkage {1e3 * record['sinkage_m']:.1f} mm")
    x, rho, p = fields["x"], fields["rho"], fields["p"]
    bed = record["setup"]["bin"]
    top = x[:, 2] >= 0.5 * bed["depth"]
    rows = []
    for name, inside in regions(x, bed["start_x"]).items():
        for label, layer in (("top", top), ("bottom", ~top)):
            m = inside & layer
            if m.any():
                lo, hi = np.percentile(rho[m], [5, 95])
                rows.append(
                    {
                        "region": name,
                        "half": label,
                        "particles": int(m.sum()),
                        "rho_over_rho0": float(rho[m].mean()),
                        "p5": float(lo),
                        "p95": float(hi),
                        "pressure_pa": float(p[m].mean()),
                    }
                )
                print(
                    f"{name:7s} {label:8s} n {m.sum():4d}  rho/rho0 {rho[m].mean():.3f} "
                    f"({lo:.3f}-{hi:.3f})  p {p[m].mean():5.0f} Pa"
                )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        summary = {
            "slip": args.slip,
            "spacing": args.spacing,
            "soil_overrides": soil,
            "dp_over_w": record["ratio"],
            "sinkage_m": record["sinkage_m"],
            "regions": rows,
        }
        args.out.write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
