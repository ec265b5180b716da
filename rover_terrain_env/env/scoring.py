"""One number per episode for optimizers outside this package (:func:`penalized_objective`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from rover_terrain_env.validation import check_range


def penalized_objective(result: Any, penalty: float) -> float:
    """The number an external optimizer minimizes: J of a scored run, else ``penalty``.

    A scored run (status ``"ok"`` or ``"timeout"``, ``metrics.SCORED_STATUSES``) returns its
    objective J; a failure (``"diverged"``, ``"flipped"``, ``"stuck"``, ``"left_terrain"``,
    J = NaN) returns ``penalty``. Pick a penalty above every J the optimizer can see (the
    built-in BO's ``worst`` failure rule uses the worst J so far instead; its default models
    failures with a feasibility GP, docs/optimization.md §2). A run stopped early by
    ``prune_above`` (status ``"pruned"``) returns its ``objective_bound``, the lower bound on
    J it passed (docs/scenarios.md §8.3).

    Args:
        result: an :class:`~rover_terrain_env.results.EpisodeResult` (from ``evaluate``) or
            its dict (``to_dict()``, the env's final ``info["metrics"]``).
        penalty: the value of a failed run, a finite number.
    """
    from rover_terrain_env.metrics import PRUNED_STATUS, SCORED_STATUSES

    penalty = check_range("penalty", penalty)
    values = result if isinstance(result, Mapping) else dataclasses.asdict(result)
    objective = values.get("objective")
    scored = values.get("status") in SCORED_STATUSES
    if scored and objective is not None and math.isfinite(objective):
        return float(objective)
    bound = values.get("objective_bound")
    if values.get("status") == PRUNED_STATUS and bound is not None and math.isfinite(bound):
        return float(bound)
    return penalty
