"""A Sobol-only campaign that starts from the Sobol trials a BO campaign already ran.

A single-fidelity first stage begins with its centre trial and ``n_sobol`` scrambled Sobol
points, all fixed by the seed. With one worker, or with early stopping off, what each of them
returns does not depend on the proposer either: early stopping compares a trial with the
incumbent of the trials finished before it, and with one worker those are all the trials
before it. A Sobol-only stage of the same study, space, spacing, seed and early-stopping
margin (all of which ``--resume`` checks) therefore runs the same trials first, so that
comparing the two campaigns (docs/results.md §2) need not pay for them twice:
:func:`fork_sobol_campaign` copies them, with their measured costs, into a new store whose
stage is configured as Sobol only, and ``rover-crm optimize ... --sobol N --budget N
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


def fork_sobol_campaign(source: str | Path, target: str | Path, study: str, n_sobol: int) -> int:
    """Write a new store ``target`` holding stage 1 of ``study`` as a Sobol-only stage of
    ``n_sobol`` trials (budget ``n_sobol``), with the finished centre and Sobol trials of
    ``source``'s stage 1 copied as its first trials; returns how many were copied.

    Only a first stage can be forked: a later stage's fixed parameters come from the stages
    before it, which a Sobol-only campaign would run differently.

    Raises:
        ParameterError: ``target`` exists, ``source`` is not a trial store holding a
            single-fidelity stage 1 of ``study``, ``n_sobol`` (``--sobol``) is smaller than
            the source's Sobol count, or the source's start is not complete (a trial of it
            pending or missing).
    """
    source, target = Path(source), Path(target)
    if target.exists():
        raise ParameterError(f"target {target} exists; the fork writes a new store")
    config, prefix = _source_start(source, study)
    if n_sobol < prefix:
        raise ParameterError(f"--sobol {n_sobol}; allowed: >= {prefix}, the source's start")
    forked = {**config, "n_sobol": int(n_sobol), "budget": int(n_sobol)}
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        with closing(sqlite3.connect(source)) as reader, closing(sqlite3.connect(target)) as out:
            reader.backup(out)
            out.execute(
                "DELETE FROM trials WHERE study != ? OR stage != 1 OR trial_index >= ?",
                (study, prefix),
            )
            out.execute("DELETE FROM stages")
            out.execute(
                "INSERT INTO stages (study, stage, config) VALUES (?, 1, ?)",
                (study, json.dumps(forked, sort_keys=True)),
            )
            out.commit()
    except BaseException:
        target.unlink(missing_ok=True)
        raise
    return prefix


def _source_start(source: Path, study: str) -> tuple[dict, int]:
    """The stage-1 configuration of ``study`` in ``source`` and the length of its start (the
    centre and Sobol trials, all finished)."""
    if not source.is_file():
        raise ParameterError(f"source {source} is not a file")
    try:
        with TrialStore(source) as store:
            config = store.stage_config(study, 1)
            frame = store.frame(study, 1)
    except sqlite3.DatabaseError as error:
        raise ParameterError(f"source {source} is not a trial store ({error})") from None
    if config is None or "n_sobol" not in config:
        raise ParameterError(f"{source} holds no study {study!r} stage 1")
    if config.get("fidelities") is not None:
        raise ParameterError("a multi-fidelity stage's trials depend on its model: no fork")
    prefix = min(int(config["n_sobol"]), int(config.get("budget", config["n_sobol"])))
    start = frame[frame["trial_index"] < prefix]
    finished = start[start["kind"].isin(PREFIX_KINDS) & (start["status"] != "pending")]
    if sorted(finished["trial_index"]) != list(range(prefix)):
        raise ParameterError(
            f"{source}: the stage's first {prefix} trials are not all finished; "
            "fork once the source has passed its Sobol trials"
        )
    return config, prefix
