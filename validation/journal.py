"""A JSON-lines journal of finished runs: one line per run, written as soon as it ends.

A sweep killed part-way loses nothing that finished, and a rerun skips the runs whose key is
already in the journal (docs/validation.md §1).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def read_journal(path: Path) -> list[dict[str, Any]]:
    """Every record of the journal at ``path`` (empty if it does not exist yet)."""
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def latest_records(path: Path) -> dict[str, dict[str, Any]]:
    """The latest record of each ``key`` in the journal at ``path`` (a rerun appends a newer
    record under the same key)."""
    return {record["key"]: record for record in read_journal(path)}


def finished_keys(path: Path) -> set[str]:
    """The ``key`` of every record already in the journal."""
    return {record["key"] for record in read_journal(path)}


def append_record(path: Path, record: dict[str, Any]) -> None:
    """Append ``record`` (which must hold a ``key``) as one line and flush it to disk."""
    if "key" not in record:
        raise ValueError("a journal record needs a 'key'")
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as stream:
        stream.write(json.dumps(record, sort_keys=True) + "\n")
        stream.flush()


def thinned(values: np.ndarray, decimals: int, points: int = 200) -> list[float]:
    """A 1-D trace cut to every k-th entry, k = max(1, len // ``points``) (so between
    ``points`` and 2 ``points`` - 1 entries when it is longer than ``points``), and rounded to
    ``decimals``, for a journal record; traces of equal length keep matching entries."""
    every = max(1, len(values) // points)
    return values[::every].round(decimals).tolist()
