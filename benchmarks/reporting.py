"""Shared output of the benchmark scripts: one JSON object per run, with the machine it ran on."""

from __future__ import annotations

import json
import os
import platform
from typing import Any

from rover_terrain_env import __version__


def machine() -> dict[str, Any]:
    """Where a figure came from: cores, load, CPU, Python and package versions."""
    return {
        "cpu_count": os.cpu_count(),
        "load_avg_1min": round(os.getloadavg()[0], 2),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "version": __version__,
    }


def emit(record: dict[str, Any], json_path: str | None = None) -> None:
    """Print ``record`` (plus :func:`machine`) as one JSON line; append it to ``json_path``."""
    line = json.dumps({**record, **machine()})
    print(line, flush=True)
    if json_path:
        with open(json_path, "a") as handle:
            handle.write(line + "\n")
