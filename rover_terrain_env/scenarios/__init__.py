"""The paper's experiments: ``pull``, ``sine``, ``racetrack`` and the ``single-wheel`` rig.

Each scenario module holds one ``...Params`` dataclass with every number of the experiment and
a ``build(params, seed)``; :func:`get_scenario` applies a preset's values, then named overrides,
and builds it.

:data:`SCENARIOS` is the one registry of scenarios: every list of scenario choices, every
check of which option applies to which scenario and every message about them is derived from
its entries (docs/scenarios.md describes the experiments).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from rover_terrain_env.metrics import OBJECTIVE_PRESETS
from rover_terrain_env.scenarios import pull, racetrack, sine, single_wheel
from rover_terrain_env.scenarios.base import DrawbarLoad, RoverScenario, apply_overrides
from rover_terrain_env.validation import ParameterError, check_choice

#: presets that switch a rover scenario's path, look-ahead and J constants together
#: (docs/scenarios.md §1.5): "paper" follows the paper's text, "code" its public scripts; the
#: names are those of the objective-constant presets
PRESETS: tuple[str, ...] = tuple(OBJECTIVE_PRESETS)
#: the preset used when none is given
DEFAULT_PRESET = "paper"
#: options of ``evaluate`` that only an episode with a steered rover uses
ROVER_OPTIONS = ("pid", "weights", "objective", "preset", "gravity", "prune_above")
#: options of ``evaluate`` that only the single-wheel rig uses (its carriage and drive)
RIG_OPTIONS = ("rig",)


@dataclass(frozen=True)
class ScenarioEntry:
    """A registered scenario and what running it needs.

    Attributes:
        params: its parameter dataclass (every number of the experiment).
        build: ``build(params, seed)``: a :class:`RoverScenario` (or the rig's parameters).
        runner: ``"rover"``: the full vehicle (``RoverEpisode``); ``"rig"``: the single-wheel
            carriage.
        options: the runner-specific options it accepts (from :data:`ROVER_OPTIONS` and
            :data:`RIG_OPTIONS`); the others are errors for it.
        path_keys: parameters that shape only the reference path (changing them keeps the
            settled terrain).
        seeded_path: whether the episode seed picks the path (a new seed, a new track).
        steering_task: whether the path turns, so that steering is what the episode tests
            (the scenarios an RL steering policy trains and is compared on).
        preset_values: the parameter values each preset of :data:`PRESETS` sets (below the
            user's overrides); a preset not listed keeps the ``params`` defaults, so a
            scenario without entries is the same under every preset apart from J's constants.
    """

    params: type
    build: Callable[[Any, int], Any]
    runner: Literal["rover", "rig"]
    options: tuple[str, ...]
    path_keys: tuple[str, ...] = ()
    seeded_path: bool = False
    steering_task: bool = False
    preset_values: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)


SCENARIOS: dict[str, ScenarioEntry] = {
    "pull": ScenarioEntry(pull.PullParams, pull.build, "rover", ROVER_OPTIONS),
    "sine": ScenarioEntry(
        sine.SineParams,
        sine.build,
        "rover",
        ROVER_OPTIONS,
        path_keys=("amplitude", "periods"),
        steering_task=True,
        preset_values=sine.PRESET_VALUES,
    ),
    "racetrack": ScenarioEntry(
        racetrack.RacetrackParams,
        racetrack.build,
        "rover",
        ROVER_OPTIONS,
        seeded_path=True,
        steering_task=True,
    ),
    "single-wheel": ScenarioEntry(
        single_wheel.SingleWheelParams, single_wheel.build, "rig", RIG_OPTIONS
    ),
}


def scenario_names(
    runner: Literal["rover", "rig"] | None = None,
    *,
    steering_task: bool | None = None,
    path_key: str | None = None,
) -> tuple[str, ...]:
    """Names of the registered scenarios, optionally only those run by ``runner``, those
    that are (or are not) a ``steering_task``, or those whose path takes ``path_key``."""
    return tuple(
        name
        for name, entry in SCENARIOS.items()
        if (runner is None or entry.runner == runner)
        and (steering_task is None or entry.steering_task == steering_task)
        and (path_key is None or path_key in entry.path_keys)
    )


def scenario_entry(
    name: str, label: str = "scenario", choices: tuple[str, ...] | None = None
) -> ScenarioEntry:
    """The entry of scenario ``name``; ``ParameterError`` naming ``label`` and the allowed
    names (``choices``, default every scenario) when it is not one of them."""
    return SCENARIOS[check_choice(label, name, choices or tuple(SCENARIOS))]


def check_options(
    name: str, given: Mapping[str, bool], labels: Mapping[str, str] | None = None
) -> None:
    """``ParameterError`` for the first option set in ``given`` that scenario ``name`` does
    not accept, naming the scenarios that do (``labels`` maps an option to the name the user
    wrote, e.g. ``{"pid": "--pid"}``)."""
    accepted = scenario_entry(name).options
    for option, is_set in given.items():
        if is_set and option not in accepted:
            label = (labels or {}).get(option, option)
            allowed = ", ".join(n for n, e in SCENARIOS.items() if option in e.options)
            raise ParameterError(
                f"{label} does not apply to scenario {name!r}; it applies to: {allowed}"
            )


def scenario_params(
    name: str, overrides: Mapping[str, Any] | None = None, preset: str = DEFAULT_PRESET
) -> Any:
    """The parameter dataclass of scenario ``name`` with the values of ``preset`` (one of
    :data:`PRESETS`, else ``ParameterError``) and then ``overrides`` applied."""
    entry = scenario_entry(name)
    values = dict(entry.preset_values.get(check_choice("preset", preset, PRESETS), {}))
    values.update(overrides or {})
    return apply_overrides(entry.params(), values, name)


def get_scenario(
    name: str,
    overrides: Mapping[str, Any] | None = None,
    seed: int = 0,
    preset: str = DEFAULT_PRESET,
) -> Any:
    """Build scenario ``name`` under ``preset`` with ``overrides``: a :class:`RoverScenario`,
    or the rig's ``SingleWheelParams``."""
    entry = scenario_entry(name)
    return entry.build(scenario_params(name, overrides, preset), seed)


__all__ = [
    "DEFAULT_PRESET",
    "PRESETS",
    "RIG_OPTIONS",
    "ROVER_OPTIONS",
    "SCENARIOS",
    "DrawbarLoad",
    "RoverScenario",
    "ScenarioEntry",
    "check_options",
    "get_scenario",
    "scenario_entry",
    "scenario_names",
    "scenario_params",
]
