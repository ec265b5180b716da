"""What the markers' velocity point does to rover episodes (docs/traction.md §5).

Runs one rover scenario for named designs of the study box with the terrain's
``body_velocity`` at "markers" (the default) and at "surface", the rover's numerics otherwise
(``rover_sph_settings``). The designs are the landmarks (``STUDY_LANDMARKS``) and, with
``--sobol N``, the first N scrambled Sobol points of the wheel box (seed 0, named
``sobol_0`` ..., the points of the resolution study, docs/results.md §1). Every finished
episode is appended to ``--journal`` (JSON lines, one ``EpisodeResult.to_dict()`` each, with
its terrain settings and a ``design`` key) and skipped when the script runs again. At the
end the script prints, per design, the status, J, time to goal, RMS cross-track error and
mean power with either setting, and Kendall's tau between the two settings' J over the
designs that reached the goal with both, as JSON. Two processes may run disjoint
``--designs`` into two journals; the script run on their concatenation then only reports.

Usage::

    python scripts/body_velocity_episodes.py --scenario pull --spacing 0.03 \\
        --journal validation/results/body_velocity/episodes_pull_d30mm.jsonl
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from _json_output import print_json
from tqdm import tqdm

from rover_terrain_env.episode.rover import RoverEpisode, rover_sph_settings
from rover_terrain_env.episode.run import run_episode
from rover_terrain_env.terrain.settings import BODY_VELOCITIES
from rover_terrain_env.validation import ParameterError, check_choice, check_range
from rover_terrain_env.vehicle import STUDY_LANDMARKS

REPORTED = ("status", "objective", "time_s", "rms_error_m", "mean_power_w")
SOBOL_SEED = 0


def all_designs(sobol: int) -> dict[str, dict[str, float]]:
    """The landmarks and the first ``sobol`` Sobol points of the wheel box, by name."""
    from optim.bo.space import sobol_wheels

    return {**STUDY_LANDMARKS, **sobol_wheels(sobol, SOBOL_SEED)}


def run(
    scenario: str, spacing: float, designs: list[str], journal: Path, sobol: int
) -> dict[str, object]:
    """Run the missing episodes into ``journal`` and return the comparison per design."""
    check_range("spacing", spacing, 0.005, 0.05, unit="m")
    check_range("sobol", sobol, 0, 64)
    wheels = all_designs(int(sobol))
    for name in designs:
        check_choice("design", name, wheels)
    try:
        journal.parent.mkdir(parents=True, exist_ok=True)
        journal.touch()
    except OSError as error:
        raise ParameterError(f"journal={str(journal)!r} is not writable: {error}") from error
    done = {
        (r["design"], r["terrain_settings"]["body_velocity"]): r
        for r in map(json.loads, journal.read_text().splitlines())
    }
    todo = [(d, v) for d in designs for v in BODY_VELOCITIES if (d, v) not in done]
    for design, velocity in tqdm(todo, desc="episodes"):
        episode = RoverEpisode(
            scenario,
            spacing=spacing,
            arch="cpu",
            sph_settings=rover_sph_settings(body_velocity=velocity),
        )
        result = run_episode(episode, wheel=wheels[design])
        record = result.to_dict()
        record["design"] = design
        with journal.open("a") as out:
            out.write(json.dumps(record) + "\n")
        done[(design, velocity)] = record
    reached = [d for d in designs if all(done[(d, v)]["status"] == "ok" for v in BODY_VELOCITIES)]
    tau = None
    if len(reached) >= 3:
        from scipy.stats import kendalltau

        j = {v: [done[(d, v)]["objective"] for d in reached] for v in BODY_VELOCITIES}
        tau = float(kendalltau(j["markers"], j["surface"]).statistic)
    return {
        "scenario": scenario,
        "spacing_m": spacing,
        "kendall_tau": tau,
        "reached_with_both": reached,
        "designs": {
            d: {v: {key: done[(d, v)][key] for key in REPORTED} for v in BODY_VELOCITIES}
            for d in designs
        },
    }


def main(argv: list[str] | None = None) -> int:
    """Parse the options, run and print the comparison as JSON; exit code 2 on bad input."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="pull", help="rover scenario (default pull)")
    parser.add_argument("--spacing", type=float, default=0.03, help="particle spacing [m]")
    parser.add_argument("--sobol", type=int, default=0, help="Sobol points of the wheel box")
    parser.add_argument(
        "--designs", nargs="+", default=None, help="design names (default: every design)"
    )
    parser.add_argument("--journal", type=Path, required=True, help="JSON-lines journal")
    args = parser.parse_args(argv)

    def compute() -> dict[str, object]:
        names = args.designs or list(all_designs(max(args.sobol, 0)))
        return run(args.scenario, args.spacing, names, args.journal, args.sobol)

    return print_json(compute)


if __name__ == "__main__":
    sys.exit(main())
