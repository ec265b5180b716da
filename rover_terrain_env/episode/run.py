"""One episode as one call: ``evaluate`` (any scenario) and the runners it dispatches to.

The scenario registry says which runner a scenario needs (the full rover, or the single-wheel
rig) and which options apply to it; an option that does not apply raises ``ParameterError``.
"""

from __future__ import annotations

import time as wallclock
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from rover_terrain_env.control import PIDGains
from rover_terrain_env.episode.rig import run_single_wheel
from rover_terrain_env.episode.rover import DEFAULT_GRAVITY, RoverEpisode
from rover_terrain_env.metrics import ObjectiveWeights
from rover_terrain_env.progress import progress_bar
from rover_terrain_env.results import EpisodeResult
from rover_terrain_env.scenarios import DEFAULT_PRESET, check_options, scenario_entry
from rover_terrain_env.validation import check_range

if TYPE_CHECKING:
    from rover_terrain_env.vehicle import WheelDesign


def evaluate(
    wheel: WheelDesign | Mapping[str, float] | None = None,
    pid: Mapping[str, float] | PIDGains | None = None,
    scenario: str = "pull",
    spacing: float | str = 0.02,
    seed: int = 0,
    *,
    weights: ObjectiveWeights | None = None,
    soil: Mapping[str, float] | None = None,
    arch: str = "auto",
    max_time: float | None = None,
    record_trajectory: bool = False,
    progress: bool = False,
    scenario_overrides: Mapping[str, Any] | None = None,
    objective: str | None = None,
    gravity: tuple[float, float, float] = DEFAULT_GRAVITY,
    preset: str = DEFAULT_PRESET,
    prune_above: float | None = None,
    marker_placement: str = "on_surface",
) -> EpisodeResult:
    """Run one episode of ``scenario`` with this design and return its result.

    Physical failures come back as ``status``; bad input raises ``ParameterError``.
    ``spacing`` is a particle spacing [m] or a fidelity preset ("coarse", "medium", "paper").
    ``progress`` shows a tqdm bar of simulated time when stderr is a terminal.
    ``preset`` ("paper" or "code") sets the scenario's path and look-ahead and J's constants
    together; ``objective`` ("paper" or "code"), when given, replaces the constants only, and
    ``scenario_overrides`` win over the preset's values (docs/scenarios.md §1.5). A wheel the
    spacing does not resolve gives a ``ResolutionWarning`` and the result's
    ``resolution_warning`` (docs/scenarios.md §9.1). ``prune_above`` stops the episode early
    with status ``"pruned"`` (see :func:`run_episode`). ``marker_placement`` puts the wheels'
    marker layers on their design surfaces ("on_surface", the paper's) or d0/2 inside them
    ("inset", so that the soil meets the design's surfaces; docs/vehicle.md §2.3).
    The "single-wheel" scenario runs the rig: it has no steering, no objective and takes
    the slope from ``scenario_overrides["slope_deg"]``, so ``pid``, ``weights``,
    ``objective``, ``preset``, ``gravity`` and ``prune_above`` must stay at their defaults
    there (else ParameterError).
    """
    entry = scenario_entry(scenario)
    check_options(
        scenario,
        {
            "pid": pid is not None,
            "weights": weights is not None,
            "objective": objective is not None,
            "preset": preset != DEFAULT_PRESET,
            "gravity": tuple(gravity) != DEFAULT_GRAVITY,
            "prune_above": prune_above is not None,
        },
    )
    if entry.runner == "rig":
        return run_single_wheel(
            wheel,
            spacing=spacing,
            seed=seed,
            soil=soil,
            arch=arch,
            overrides=scenario_overrides,
            max_time=max_time,
            progress=progress,
            record_trajectory=record_trajectory,
            marker_placement=marker_placement,
        )
    started = wallclock.perf_counter()
    episode = RoverEpisode(
        scenario,
        spacing,
        arch,
        soil,
        gravity,
        max_time,
        scenario_overrides,
        objective=objective,
        preset=preset,
        marker_placement=marker_placement,
    )
    return run_episode(
        episode, wheel, pid, seed, weights, record_trajectory, progress, started, prune_above
    )


def run_episode(
    episode: RoverEpisode,
    wheel: WheelDesign | Mapping[str, float] | None = None,
    pid: Mapping[str, float] | PIDGains | None = None,
    seed: int = 0,
    weights: ObjectiveWeights | None = None,
    record_trajectory: bool = False,
    progress: bool = False,
    started: float | None = None,
    prune_above: float | None = None,
) -> EpisodeResult:
    """Reset ``episode`` to this design, run it to its end and return the result.

    Reusing one episode for many designs restores its settled terrain instead of building a
    new one; the result is the same as from a new episode (tests/test_episode.py).
    ``wall_s`` counts from ``started`` (a ``time.perf_counter()`` value; default: now).
    ``prune_above``: stop the episode with status ``"pruned"`` as soon as the lower bound on
    its J (``RoverEpisode.objective_lower_bound``) exceeds this value; the result's
    ``objective_bound`` holds the bound (docs/scenarios.md §8.3).
    """
    started = wallclock.perf_counter() if started is None else started
    if prune_above is not None:
        check_range("prune_above", prune_above)
    episode.reset(wheel=wheel, pid=pid, seed=seed)
    run_to_end(episode, progress, prune_above=prune_above, weights=weights)
    result = episode.result(weights, record_trajectory)
    result.wall_s = wallclock.perf_counter() - started
    return result


def run_to_end(
    episode: RoverEpisode,
    progress: bool = False,
    chunk: float = 0.05,
    *,
    prune_above: float | None = None,
    weights: ObjectiveWeights | None = None,
) -> None:
    """Advance a reset ``episode`` until it ends, with an optional tqdm bar of simulated time;
    every ``chunk`` [s] prune it once its J's lower bound (under ``weights``) exceeds
    ``prune_above``."""
    with progress_bar(episode.time_limit, progress) as bar:
        while not episode.done:
            before = episode.time
            episode.advance(chunk)
            bar.update(round(episode.time - before, 3))
            bound_exceeded = (
                prune_above is not None and episode.objective_lower_bound(weights) > prune_above
            )
            if bound_exceeded:
                episode.prune()
