"""Start a Sobol-only campaign from the Sobol trials that a single-fidelity BO campaign ran.

Both campaigns begin with the same centre and Sobol trials when they share the study, space,
spacing, seed and early-stopping setting and run one worker or no early stopping
(``optim.studies.fork``), so the comparison of docs/results.md §2 runs them once. This
copies them, with their measured costs, into a new store configured as Sobol only; continue
it with ``rover-crm optimize`` and the same settings::

    python scripts/fork_sobol_campaign.py studies/pull/pull_sf2cm.db \\
        studies/pull/pull_sobol2cm.db --sobol 100
    rover-crm optimize --study pull --spacing 0.02 --seed 0 --sobol 100 --budget 100 \\
        --no-prune --store studies/pull/pull_sobol2cm.db --resume
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from optim.studies.fork import fork_sobol_campaign
from rover_terrain_env.validation import ParameterError


def main() -> int:
    """Fork; exit code 2 with one line on bad input."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="store of the single-fidelity BO campaign")
    parser.add_argument("target", type=Path, help="new store of the Sobol-only campaign")
    parser.add_argument("--sobol", type=int, required=True, help="its Sobol trials (= budget)")
    parser.add_argument("--study", default="pull", help="the study whose first stage is forked")
    args = parser.parse_args()
    try:
        copied = fork_sobol_campaign(args.source, args.target, args.study, args.sobol)
    except ParameterError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"{args.target}: {copied} trials copied; {args.sobol - copied} Sobol trials to run")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
