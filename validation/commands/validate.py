"""``rover-crm validate``: run validation cases, print their table, write JSON and figures.

docs/validation.md §1 describes the output. Taichi and matplotlib load only inside
:func:`run`, so ``rover-crm --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

HELP = "run the physics validation cases against published measurements and theory"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument("--case", default=None, help="one case name (default: all cases)")
    parser.add_argument(
        "--spacing", default=None, help="particle spacing [m] in [0.004, 0.04] (default 0.02)"
    )
    parser.add_argument(
        "--out", type=Path, default=Path("validation_out"), help="folder of the JSON and figures"
    )


def format_table(results: list) -> str:
    """One line per comparison: case, spacing, quantity, measured, reference, band, verdict."""
    header = f"{'case':<22}{'d0 [m]':>8}  {'quantity':<32}{'measured':>11}{'reference':>11}"
    lines = [header + f"  {'band':<23}verdict"]
    for result in results:
        for c in result.comparisons:
            band = f"[{c.band[0]:.4g}, {c.band[1]:.4g}]"
            verdict = "pass" if c.passed else "FAIL"
            lines.append(
                f"{result.case:<22}{result.spacing:>8.3g}  {c.quantity:<32}"
                f"{c.measured:>11.4g}{c.reference:>11.4g}  {band:<23}{verdict}"
            )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Check the request, run the cases, print the table; 0 if every case passed, else 1."""
    from rover_terrain_env.validation import check_writable
    from validation.registry import resolve_case_spacing, resolve_cases

    cases = resolve_cases(args.case)
    spacing = None if args.spacing is None else resolve_case_spacing(args.spacing)
    check_writable("--out", args.out, folder=True)
    results = []
    for case in cases:
        chosen = case.default_spacing if spacing is None else spacing
        print(f"running {case.name} at d0 = {chosen:g} m: {case.summary}", flush=True)
        results.append(case.runner()(chosen, args.out, True))
    print(format_table(results))
    args.out.mkdir(parents=True, exist_ok=True)
    report = args.out / "validation.json"
    report.write_text(json.dumps([r.to_dict() for r in results], indent=1))
    print(f"wrote {report}")
    return 0 if all(r.passed for r in results) else 1
