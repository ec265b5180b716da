"""What the markers' velocity point does to rover episodes (docs/traction.md §5).

Runs one rover scenario for named designs of the study box (``STUDY_LANDMARKS``) with the
terrain's ``body_velocity`` at "markers" (the default) and at "surface", the rover's numerics
otherwise (``rover_sph_settings``). Every finished episode is appended to ``--journal`` (JSON
lines, one ``EpisodeResult.to_dict()`` each, with its terrain settings and a ``design`` key)
and skipped when the script runs again; at the end the script prints, per design, the
status, J, time to goal, RMS cross-track error and mean power with either setting, as JSON.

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


def run(scenario: str, spacing: float, designs: list[str], journal: Path) -> dict[str, object]:
    """Run the missing episodes into ``journal`` and return the comparison per design."""
    check_range("spacing", spacing, 0.005, 0.05, unit="m")
    for name in designs:
        check_choice("design", name, STUDY_LANDMARKS)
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
        result = run_episode(episode, wheel=STUDY_LANDMARKS[design])
        record = result.to_dict()
        record["design"] = design
        with journal.open("a") as out:
            out.write(json.dumps(record) + "\n")
        done[(design, velocity)] = record
    return {
        "scenario": scenario,
        "spacing_m": spacing,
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
    parser.add_argument(
        "--designs", nargs="+", default=["centre", "smallest", "largest"], help="landmarks"
    )
    parser.add_argument("--journal", type=Path, required=True, help="JSON-lines journal")
    args = parser.parse_args(argv)
    return print_json(lambda: run(args.scenario, args.spacing, args.designs, args.journal))


if __name__ == "__main__":
    sys.exit(main())
