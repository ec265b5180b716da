"""Pressing a rigid body straight down into a settled bed at a constant speed.

Shared by the plate and the cylinder of the bearing-capacity cases (docs/validation.md §4) and
the wheel at rest of the wheel-drawbar case (§5): :func:`settled_bed` fills a container with
soil, parks the body above it and lets the bed settle; :func:`press_down` then moves the body's
frame origin down at ``speed`` while the terrain steps, and reads the soil's vertical force on
the body after every step; :func:`press_from_contact` does so for a flat base, from just above
contact, and returns the penetration. Given a :class:`~validation.checkpoint.PressCheckpoint`,
the settle and the press save their progress and a rerun resumes from it.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from rover_terrain_env.progress import progress_bar
from rover_terrain_env.terrain import CRMTerrain, Soil, SPHSettings
from rover_terrain_env.validation import ParameterError
from validation.checkpoint import PressCheckpoint

PARKING_HEIGHT = 0.3  # height of the body's origin above the bed while it settles [m]


@dataclass
class SettledBed:
    """A settled bed with a body parked above its centre.

    Attributes:
        terrain: the terrain, settled.
        body: the body's id.
        centre_xy: (x, y) of the bed's centre [m], where the body is pressed.
        surface: height of the settled surface, the top particle centres plus d0 / 2 [m].
    """

    terrain: CRMTerrain
    body: int
    centre_xy: tuple[float, float]
    surface: float


def centred_ticks(count: int, spacing: float) -> np.ndarray:
    """``count`` cell centres one ``spacing`` apart, centred on 0 [m]: one axis of the marker
    lattice of a flat-based body."""
    return (np.arange(count) + 0.5) * spacing - 0.5 * count * spacing


def settled_bed(
    soil: Soil,
    spacing: float,
    bed: Sequence[float],
    markers: np.ndarray,
    settle_s: float,
    damping: float,
    settings: SPHSettings | None = None,
    checkpoint: PressCheckpoint | None = None,
) -> SettledBed:
    """Fill a container with a box of soil, park a body of ``markers`` above its centre and
    let the bed settle under gravity, or, when ``checkpoint`` has a file, put the bed back
    to its last saved state.

    Args:
        soil: the bed's material.
        spacing: particle spacing d0 [m].
        bed: (length x, width y, depth z) of the soil box [m], its corner at the origin; the
            container's walls rise two spacings above it.
        markers: the body's BCE markers in its frame [m], shape (n, 3).
        settle_s: settling time [s].
        damping: velocity damping while settling [1/s].
        settings: terrain numerics (None: the solver's defaults).
        checkpoint: where the settled bed is saved, and the press after it (None: no saves).
    """
    length, width, depth = bed
    terrain = CRMTerrain(soil=soil, spacing=spacing, settings=settings, arch="auto")
    setup = {
        "soil": soil.to_dict(),
        "numerics": terrain.settings.to_dict(),
        "spacing": spacing,
        "bed": list(bed),
        "body": hashlib.sha256(np.asarray(markers, dtype=np.float64).tobytes()).hexdigest(),
        "settle": [settle_s, damping],
    }
    terrain.add_soil_box((0.0, 0.0, 0.0), (length, width, depth))
    terrain.add_container((0.0, 0.0, 0.0), (length, width, depth + 2 * spacing))
    body = terrain.add_body(markers)
    centre = (0.5 * length, 0.5 * width)
    parked = (*centre, depth + PARKING_HEIGHT)
    terrain.set_body_state(body, parked, (1, 0, 0, 0), (0, 0, 0), (0, 0, 0))
    if checkpoint is not None and checkpoint.resume(terrain, setup):
        return SettledBed(terrain, body, centre, checkpoint.surface)
    terrain.settle(settle_s, damping=damping)
    surface = float(terrain.positions()[:, 2].max()) + 0.5 * spacing
    if checkpoint is not None:
        checkpoint.settled(terrain, surface, setup)
    return SettledBed(terrain, body, centre, surface)


def press_from_contact(
    bed: SettledBed,
    spacing: float,
    travel: float,
    speed: float,
    progress: bool = False,
    gap: float = 0.25,
    observe: Callable[[CRMTerrain, tuple[float, float, float]], None] | None = None,
    checkpoint: PressCheckpoint | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Press a body whose lowest marker layer lies at z = 0 of its frame (a flat base) at
    ``speed`` [m/s] from ``gap`` spacings above contact to half a spacing past the penetration
    ``travel`` [m], so that a window of one spacing about ``travel`` is covered;
    ``observe`` and ``checkpoint`` (the one the bed was settled with) as in
    :func:`press_down`.

    The soil meets the base d0 / 2 below its lowest markers, and the surface is that of
    :class:`SettledBed`, so the penetration is ``surface - (origin height - d0 / 2)``.

    Returns:
        The penetration [m] and the soil's vertical force on the body [N] after each step,
        two 1-D arrays of equal length.
    """
    base = bed.surface + (0.5 + gap) * spacing
    duration = (travel + (0.5 + gap) * spacing) / speed
    heights, forces = press_down(
        bed.terrain,
        bed.body,
        bed.centre_xy,
        base,
        speed,
        duration,
        progress=progress,
        observe=observe,
        checkpoint=checkpoint,
    )
    return bed.surface - (heights - 0.5 * spacing), forces


def check_saveable(
    observe: Callable[[CRMTerrain, tuple[float, float, float]], None] | None,
    checkpoint: PressCheckpoint | None,
) -> None:
    """ParameterError when a press is both observed and saved: a save keeps the terrain and
    the trace, not the observer's own state, so a resumed observer would miss the steps
    before the save."""
    if observe is not None and checkpoint is not None:
        raise ParameterError("press: observe and checkpoint cannot be given together")


def mean_over(s: np.ndarray, values: np.ndarray, low: float, high: float) -> float:
    """Mean of ``values`` where the penetration ``s`` lies in [low, high] [m] (NaN if none);
    ``s`` and ``values`` are 1-D arrays of equal length."""
    inside = (s >= low) & (s <= high)
    return float(np.mean(values[inside])) if inside.any() else float("nan")


def press_down(
    terrain: CRMTerrain,
    body: int,
    centre_xy: Sequence[float],
    start_z: float,
    speed: float,
    duration: float,
    max_force: float = float("inf"),
    progress: bool = False,
    observe: Callable[[CRMTerrain, tuple[float, float, float]], None] | None = None,
    checkpoint: PressCheckpoint | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Move ``body`` (unrotated) down at ``speed`` [m/s] for ``duration`` [s], or until the
    soil pushes back with ``max_force`` [N].

    Args:
        terrain: a terrain holding ``body``, its bed already settled.
        body: the body id.
        centre_xy: (x, y) of the body origin [m], held fixed.
        start_z: height of the body origin at the start [m].
        speed: downward speed [m/s], > 0.
        duration: longest pressing time [s].
        max_force: stop once the vertical soil force reaches this [N].
        progress: show a tqdm bar of the simulated time.
        observe: called after every step with the terrain and the origin (x, y, z) that step
            moved the body to [m], for diagnostics that read the soil's state as it sinks.
        checkpoint: saves the press every ``checkpoint.interval_s`` and, when the terrain
            was resumed from it, goes on from its saved trace (None: no saves). Not with
            ``observe`` (:func:`check_saveable`).

    Returns:
        The origin's height [m] and the soil's vertical force on the body [N] (positive up)
        after each step, two arrays of equal length.
    """
    check_saveable(observe, checkpoint)
    if checkpoint is None:
        start, heights, forces = terrain.time, [], []
    else:
        setup = {"start_z": start_z, "speed": speed, "duration": duration, "max_force": max_force}
        done = checkpoint.trace(terrain.time, setup)
        start, heights, forces = done.start_time, done.heights.tolist(), done.forces.tolist()
    x, y = centre_xy
    with progress_bar(duration, progress) as bar:
        bar.update(round(terrain.time - start, 4))
        while terrain.time - start < duration:
            z = start_z - speed * (terrain.time - start)
            terrain.set_body_state(body, (x, y, z), (1, 0, 0, 0), (0.0, 0.0, -speed), (0, 0, 0))
            terrain.step()
            force, _ = terrain.body_wrench(body)
            heights.append(z)
            forces.append(float(force[2]))
            if observe is not None:
                observe(terrain, (x, y, z))
            bar.update(round(terrain.dt, 4))
            if forces[-1] >= max_force:
                break
            if checkpoint is not None:
                checkpoint.save_if_due(terrain, start, heights, forces)
    return np.array(heights), np.array(forces)
