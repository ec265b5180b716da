"""What the wheel markers' velocity point and placement do to rover episodes
(docs/traction.md §5, §6).

Runs one rover scenario for named designs of the study box with each wheel model of
:data:`MODELS`: the terrain's ``body_velocity`` and the wheels' ``marker_placement``
(docs/vehicle.md §2.3), the rover's numerics otherwise (``rover_sph_settings``). "markers" is
the default (the markers' own velocity, layers on the design's surfaces), "surface" takes the
velocity of the surface the soil meets, d0/2 beyond the layers, and "inset" moves the layers
d0/2 inside the design's surfaces as well, so that the soil meets the design's rim and is
sheared with its speed. The designs are the landmarks (``STUDY_LANDMARKS``) and, with
``--sobol N``, the first N scrambled Sobol points of the wheel box (seed 0, named
``sobol_0`` ..., the points of the resolution study, docs/results.md §1). Every finished
episode is appended to ``--journal`` (JSON lines, one ``EpisodeResult.to_dict()`` each, with
its terrain settings and a ``design`` key) and skipped when the script runs again. At the
end the script prints, per design, the status, J, time to goal, RMS cross-track error and
mean power with each model, and Kendall's tau between the default's J and each other model's
over the designs scored with both (reached the goal or ran out of time), as JSON (``--models``
picks the models). With ``--finest`` (the resolution study's CSV export,
``benchmarks/results/fidelity/fidelity.csv``) it also compares each model's J with the J of
each design's finest scored level there, and ``--figure`` draws that comparison.
Two processes may run disjoint ``--designs`` into two journals; the script run on their
concatenation then only reports.

Usage::

    python scripts/body_velocity_episodes.py --scenario pull --spacing 0.03 \\
        --journal validation/results/body_velocity/episodes_pull_d30mm.jsonl
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np
from _json_output import print_json
from tqdm import tqdm

from rover_terrain_env.episode.rover import RoverEpisode, rover_sph_settings
from rover_terrain_env.episode.run import run_episode
from rover_terrain_env.metrics import SCORED_STATUSES
from rover_terrain_env.validation import ParameterError, check_choice, check_range
from rover_terrain_env.vehicle import STUDY_LANDMARKS

REPORTED = ("status", "objective", "time_s", "rms_error_m", "mean_power_w")
SOBOL_SEED = 0
#: wheel model -> (terrain body_velocity, wheel marker_placement); the first is the default
MODELS = {
    "markers": ("markers", "on_surface"),
    "surface": ("surface", "on_surface"),
    "inset": ("surface", "inset"),
}
DEFAULT_MODEL = "markers"


def model_of(record: dict[str, object]) -> str:
    """The :data:`MODELS` name a journal record was made with (records made before the
    placement was recorded had the layers on the surfaces)."""
    key = (
        record["terrain_settings"]["body_velocity"],
        record.get("marker_placement", "on_surface"),
    )
    return next(name for name, value in MODELS.items() if value == key)


def all_designs(sobol: int) -> dict[str, dict[str, float]]:
    """The landmarks and the first ``sobol`` Sobol points of the wheel box, by name."""
    from optim.bo.space import sobol_wheels

    return {**STUDY_LANDMARKS, **sobol_wheels(sobol, SOBOL_SEED)}


def finest_objectives(path: Path, scenario: str) -> dict[str, tuple[float, float]]:
    """Design name -> (spacing [m], J) of its finest scored episode of ``scenario`` in the
    resolution study's CSV export (``benchmarks/bench_fidelity.py``)."""
    try:
        rows = list(csv.DictReader(path.open()))
    except OSError as error:
        raise ParameterError(f"finest={str(path)!r} is not readable: {error}") from error
    finest: dict[str, tuple[float, float]] = {}
    for row in rows:
        if row.get("scenario") != scenario or row.get("status") not in SCORED_STATUSES:
            continue
        spacing, name = float(row["spacing"]), row["design_name"]
        if name not in finest or spacing < finest[name][0]:
            finest[name] = (spacing, float(row["objective"]))
    return finest


def against_finest(
    done: dict[tuple[str, str], dict], designs: list[str], models: list[str], finest: dict
) -> dict[str, object]:
    """Each model's J against the finest level's, over the designs that every model and the
    study scored (reached the goal or ran out of time): Kendall's tau and the relative error
    (median, max)."""
    from scipy.stats import kendalltau

    common = [
        d
        for d in designs
        if d in finest and all(done[(d, m)]["status"] in SCORED_STATUSES for m in models)
    ]
    out: dict[str, object] = {"designs": common}
    if len(common) < 3:
        return out
    reference = [finest[d][1] for d in common]
    for model in models:
        j = [done[(d, model)]["objective"] for d in common]
        error = [abs(a / b - 1.0) for a, b in zip(j, reference, strict=True)]
        out[model] = {
            "kendall_tau": float(kendalltau(j, reference).statistic),
            "median_error": float(np.median(error)),
            "max_error": max(error),
        }
    return out


def plot_against_finest(
    done: dict[tuple[str, str], dict],
    designs: list[str],
    models: list[str],
    finest: dict,
    spacing: float,
    path: Path,
) -> None:
    """J of every design with each model against its finest level's J (a failure is drawn at
    the bottom of the axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(5.5, 5))
    compared = [d for d in designs if d in finest]
    reference = [finest[d][1] for d in compared]
    low, high = 0.9 * min(reference), 1.1 * max(reference)
    failures = []
    for model, marker in zip(models, "osD^v", strict=False):
        x, y, failed = [], [], []
        for d in compared:
            record = done[(d, model)]
            if record["status"] in SCORED_STATUSES:
                x.append(finest[d][1])
                y.append(record["objective"])
            else:
                failed.append(finest[d][1])
        axis.scatter(x, y, marker=marker, label=f"{model}", alpha=0.8)
        failures.append((failed, marker))
        high = max(high, 1.05 * max(y, default=high))
    floor = low + 0.02 * (high - low)
    for failed, marker in failures:
        axis.scatter(failed, [floor] * len(failed), marker=marker, facecolors="none", color="k")
    axis.plot([low, high], [low, high], color="grey", lw=0.8)
    axis.set_xlim(low, high)
    axis.set_ylim(low, high)
    axis.set_xlabel("J at the finest spacing of the resolution study")
    axis.set_ylabel(f"J at {100 * spacing:g} cm")
    axis.set_title("Wheel models against the finest level (open: failed)", fontsize=10)
    axis.legend()
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)


def run(
    scenario: str,
    spacing: float,
    designs: list[str],
    journal: Path,
    sobol: int,
    models: list[str],
    finest_csv: Path | None = None,
    figure: Path | None = None,
) -> dict[str, object]:
    """Run the missing episodes into ``journal`` and return the comparison per design; with
    ``finest_csv`` also each model against the resolution study's finest level, drawn to
    ``figure`` if given."""
    check_range("spacing", spacing, 0.005, 0.05, unit="m")
    check_range("sobol", sobol, 0, 64)
    wheels = all_designs(int(sobol))
    for name in designs:
        check_choice("design", name, wheels)
    for name in models:
        check_choice("model", name, MODELS)
    if DEFAULT_MODEL not in models:
        models = [DEFAULT_MODEL, *models]
    finest = finest_objectives(finest_csv, scenario) if finest_csv is not None else None
    if figure is not None and finest is None:
        raise ParameterError("figure needs finest (the resolution study's CSV export)")
    try:
        journal.parent.mkdir(parents=True, exist_ok=True)
        journal.touch()
    except OSError as error:
        raise ParameterError(f"journal={str(journal)!r} is not writable: {error}") from error
    done = {
        (r["design"], model_of(r)): r for r in map(json.loads, journal.read_text().splitlines())
    }
    todo = [(d, m) for d in designs for m in models if (d, m) not in done]
    for design, model in tqdm(todo, desc="episodes"):
        velocity, placement = MODELS[model]
        episode = RoverEpisode(
            scenario,
            spacing=spacing,
            arch="cpu",
            sph_settings=rover_sph_settings(body_velocity=velocity),
            marker_placement=placement,
        )
        result = run_episode(episode, wheel=wheels[design])
        record = result.to_dict()
        record["design"] = design
        with journal.open("a") as out:
            out.write(json.dumps(record) + "\n")
        done[(design, model)] = record
    comparisons = {}
    for model in models:
        if model == DEFAULT_MODEL:
            continue
        pair = (DEFAULT_MODEL, model)
        scored = [
            d for d in designs if all(done[(d, m)]["status"] in SCORED_STATUSES for m in pair)
        ]
        tau = None
        if len(scored) >= 3:
            from scipy.stats import kendalltau

            j = {m: [done[(d, m)]["objective"] for d in scored] for m in pair}
            tau = float(kendalltau(j[DEFAULT_MODEL], j[model]).statistic)
        comparisons[model] = {"kendall_tau": tau, "scored_with_both": scored}
    out: dict[str, object] = {
        "scenario": scenario,
        "spacing_m": spacing,
        "against_default": comparisons,
        "designs": {
            d: {m: {key: done[(d, m)][key] for key in REPORTED} for m in models} for d in designs
        },
    }
    if finest is not None:
        out["against_finest"] = against_finest(done, designs, models, finest)
        if figure is not None:
            plot_against_finest(done, designs, models, finest, spacing, figure)
    return out


def main(argv: list[str] | None = None) -> int:
    """Parse the options, run and print the comparison as JSON; exit code 2 on bad input."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="pull", help="rover scenario (default pull)")
    parser.add_argument("--spacing", type=float, default=0.03, help="particle spacing [m]")
    parser.add_argument("--sobol", type=int, default=0, help="Sobol points of the wheel box")
    parser.add_argument(
        "--designs", nargs="+", default=None, help="design names (default: every design)"
    )
    parser.add_argument(
        "--models", nargs="+", default=["markers", "surface"], help=f"of {list(MODELS)}"
    )
    parser.add_argument("--journal", type=Path, required=True, help="JSON-lines journal")
    parser.add_argument(
        "--finest", type=Path, default=None, help="the resolution study's CSV (fidelity.csv)"
    )
    parser.add_argument("--figure", type=Path, default=None, help="PNG against the finest J")
    args = parser.parse_args(argv)

    def compute() -> dict[str, object]:
        names = args.designs or list(all_designs(max(args.sobol, 0)))
        return run(
            args.scenario,
            args.spacing,
            names,
            args.journal,
            args.sobol,
            args.models,
            args.finest,
            args.figure,
        )

    return print_json(compute)


if __name__ == "__main__":
    sys.exit(main())
