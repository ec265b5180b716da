"""Throughput of the CRM terrain: particle-steps per second of one full RK2 step.

One run = one soil box of about N particles (``--sizes``) in a 3-layer container, either all
active or with active domains (four 0.4 m boxes around four static bodies placed on the
surface, like the wheels of the rover). Each step includes the neighbour rebuild, two force
passes, the BCE extrapolation and the divergence check. Prints one JSON object per run (and
writes them, one per line, to ``--json FILE``).

    python benchmarks/bench_terrain.py --sizes 50000,200000,1000000 --json out.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--sizes", default="50000,200000,1000000", help="comma-separated soil particle counts"
    )
    parser.add_argument("--spacing", type=float, default=0.02, help="particle spacing [m]")
    parser.add_argument("--steps", type=int, default=5, help="timed steps per run")
    parser.add_argument("--warmup", type=int, default=2, help="untimed steps first")
    parser.add_argument("--modes", default="all,active", help="all and/or active")
    parser.add_argument("--rebuild-interval", type=int, default=1, help="neighbour rebuild k")
    parser.add_argument("--arch", default="auto", help="auto, cpu or cuda")
    parser.add_argument("--json", default=None, help="also append the JSON lines to FILE")
    return parser.parse_args(argv)


def wheel_markers(spacing: float, radius: float = 0.1, width: float = 0.1) -> np.ndarray:
    """A hollow 3-layer cylinder of markers (axis y), about a thousand at 1-2 cm."""
    points = []
    for layer in range(3):
        r = radius - layer * spacing
        count = max(int(2 * math.pi * r / spacing), 6)
        theta = 2 * math.pi * np.arange(count) / count
        for y in np.arange(-0.5 * width, 0.5 * width + 1e-9, spacing):
            points.append(
                np.column_stack([r * np.cos(theta), np.full(count, y), r * np.sin(theta)])
            )
    return np.concatenate(points)


def build(size: int, spacing: float, active: bool, arch: str, rebuild: int):
    from rover_terrain_env.terrain import CRMTerrain, SPHSettings

    layers = 5 if size <= 100_000 else 10  # 0.1 m / 0.2 m deep at 2 cm
    width_cells = max(int(math.sqrt(size / layers / 5)), 4)  # 5 : 1 patch like the rover's
    lo = np.zeros(3)
    hi = np.array([5 * width_cells, width_cells, layers]) * spacing
    terrain = CRMTerrain(spacing=spacing, arch=arch, settings=SPHSettings(rebuild_interval=rebuild))
    terrain.add_soil_box(lo, hi)
    terrain.add_container(lo, hi + np.array([0, 0, 0.1]))
    radius = 0.1
    for k in range(4):
        body = terrain.add_body(wheel_markers(spacing, radius))
        x = hi[0] * (0.3 + 0.15 * (k // 2))
        y = hi[1] * (0.3 + 0.4 * (k % 2))
        terrain.set_body_state(
            body, (x, y, hi[2] + radius - spacing), (1, 0, 0, 0), (1.0, 0, 0), (0, 10.0, 0)
        )
    if active:
        terrain.set_active_domain((0.4, 0.4, 0.4))
    return terrain


def run_one(size: int, args: argparse.Namespace, mode: str) -> dict:
    import taichi as ti

    import rover_terrain_env

    terrain = build(size, args.spacing, mode == "active", args.arch, args.rebuild_interval)
    for _ in range(args.warmup):
        terrain.step()
    ti.sync()
    rebuilds = terrain.neighbor_rebuilds
    start = time.perf_counter()
    for _ in range(args.steps):
        terrain.step()
    ti.sync()
    wall = time.perf_counter() - start
    integrated = terrain.num_active
    return {
        "benchmark": "terrain_rk2_step",
        "mode": mode,
        "soil_particles": terrain.num_soil,
        "boundary_markers": terrain.num_boundary,
        "active_particles": integrated,
        "steps": args.steps,
        "seconds_per_step": wall / args.steps,
        "particle_steps_per_s": terrain.num_soil * args.steps / wall,
        "active_particle_steps_per_s": integrated * args.steps / wall,
        "bytes_per_particle": terrain.memory_bytes() / (terrain.num_soil + terrain.num_boundary),
        "bytes_per_soil_particle": terrain.memory_bytes() / terrain.num_soil,
        "arch": terrain.arch,
        "spacing": args.spacing,
        "rebuild_interval": args.rebuild_interval,
        "rebuilds_per_step": (terrain.neighbor_rebuilds - rebuilds) / args.steps,
        "threads": os.cpu_count(),
        "dt": terrain.dt,
        "version": rover_terrain_env.__version__,
    }


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    sizes = [int(float(s)) for s in args.sizes.split(",") if s.strip()]
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    for size in sizes:
        for mode in modes:
            record = run_one(size, args, mode)
            line = json.dumps(record)
            print(line, flush=True)
            if args.json:
                with open(args.json, "a", encoding="utf-8") as out:
                    out.write(line + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
