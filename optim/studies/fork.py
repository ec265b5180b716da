"""A Sobol-only campaign that starts from the Sobol trials a BO campaign already ran.

A single-fidelity stage begins with its centre trial and ``n_sobol`` scrambled Sobol points,
all fixed by the seed, and early stopping compares each of them with the incumbent of the
trials before it. A Sobol-only stage of the same study, space, spacing, seed and
early-stopping margin (all of which ``--resume`` checks) therefore runs the same trials
first, so that comparing the two campaigns (docs/results.md §2.1) need not pay for them
twice: :func:`fork_sobol_campaign` copies them, with their measured costs, into a new store
whose stage is configured as Sobol only, and ``rover-crm optimize ... --sobol N --budget N
--resume`` continues it.
"""

from __future__ import annotations

import json
import sqlite3
from contextlib import closing
from pathlib import Path

from optim.runs.store import TrialStore
from rover_terrain_env.validation import ParameterError

#: trial kinds of the start of a stage that the seed alone fixes
PREFIX_KINDS = ("center", "sobol")


def fork_sobol_campaign(
    source: str | Path, target: str | Path, study: str, stage: int, n_sobol: int
) -> int:
    """Write a new store ``target`` holding stage ``stage`` of ``study`` as a Sobol-only stage
    of ``n_sobol`` trials, with the finished centre and Sobol trials of ``source``'s stage
    copied as its first trials; returns how many were copied.

    Raises:
        ParameterError: ``target`` exists, the source stage is missing or multi-fidelity,
            ``n_sobol`` is smaller than the source's Sobol count, or the source's start is
            not complete (a trial of it pending or missing).
    """
    source, target = Path(source), Path(target)
    if target.exists():
        raise ParameterError(f"target {target} exists; the fork writes a new store")
    if not source.is_file():
        raise ParameterError(f"source {source} is not a file")
    with TrialStore(source) as store:
        config = store.stage_config(study, stage)
        if config is None:
            raise ParameterError(f"{source} holds no study {study!r} stage {stage}")
        if config.get("fidelities") is not None:
            raise ParameterError("a multi-fidelity stage's trials depend on its model: no fork")
        prefix = int(config["n_sobol"])
        if n_sobol < prefix:
            raise ParameterError(f"n_sobol={n_sobol}; allowed: >= {prefix}, the source's count")
        frame = store.frame(study, stage)
    start = frame[frame["trial_index"] < prefix]
    finished = start[start["kind"].isin(PREFIX_KINDS) & (start["status"] != "pending")]
    if sorted(finished["trial_index"]) != list(range(prefix)):
        raise ParameterError(
            f"{source}: the stage's first {prefix} trials are not all finished; "
            "fork once the source has passed its Sobol trials"
        )
    target.parent.mkdir(parents=True, exist_ok=True)
    forked_config = {**config, "n_sobol": int(n_sobol), "budget": int(n_sobol)}
    stage_row = (study, int(stage), json.dumps(forked_config, sort_keys=True))
    with closing(sqlite3.connect(source)) as reader, closing(sqlite3.connect(target)) as writer:
        reader.backup(writer)
        writer.execute(
            "DELETE FROM trials WHERE study != ? OR stage != ? OR trial_index >= ?",
            (study, int(stage), prefix),
        )
        writer.execute("DELETE FROM stages")
        writer.execute("INSERT INTO stages (study, stage, config) VALUES (?, ?, ?)", stage_row)
        writer.commit()
    return prefix
