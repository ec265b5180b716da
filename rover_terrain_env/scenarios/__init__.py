"""The paper's experiments: ``pull``, ``sine``, ``racetrack`` and the ``single-wheel`` rig.

Each scenario module holds one ``...Params`` dataclass with every number of the experiment and
a ``build(params, seed)``; :func:`get_scenario` applies named overrides and builds it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from rover_terrain_env.scenarios import pull, racetrack, sine, single_wheel
from rover_terrain_env.scenarios.base import PAPER_SOIL, DrawbarLoad, RoverScenario, apply_overrides
from rover_terrain_env.validation import check_choice


@dataclass(frozen=True)
class ScenarioEntry:
    """A registered scenario: its parameter class, its builder, and the parameters that shape
    only the reference path (changing them leaves the terrain as it is)."""

    params: type
    build: Callable[[Any, int], Any]
    rover: bool
    path_keys: tuple[str, ...] = ()


SCENARIOS: dict[str, ScenarioEntry] = {
    "pull": ScenarioEntry(pull.PullParams, pull.build, True),
    "sine": ScenarioEntry(sine.SineParams, sine.build, True, ("amplitude", "periods")),
    "racetrack": ScenarioEntry(racetrack.RacetrackParams, racetrack.build, True),
    "single-wheel": ScenarioEntry(single_wheel.SingleWheelParams, single_wheel.build, False),
}


def scenario_params(name: str, overrides: Mapping[str, Any] | None = None) -> Any:
    """The parameter dataclass of scenario ``name`` with ``overrides`` applied."""
    entry = SCENARIOS[check_choice("scenario", name, SCENARIOS)]
    return apply_overrides(entry.params(), overrides, name)


def get_scenario(name: str, overrides: Mapping[str, Any] | None = None, seed: int = 0) -> Any:
    """Build scenario ``name``: a :class:`RoverScenario`, or the rig's ``SingleWheelParams``."""
    entry = SCENARIOS[check_choice("scenario", name, SCENARIOS)]
    return entry.build(scenario_params(name, overrides), seed)


__all__ = [
    "PAPER_SOIL",
    "SCENARIOS",
    "DrawbarLoad",
    "RoverScenario",
    "ScenarioEntry",
    "get_scenario",
    "scenario_params",
]
