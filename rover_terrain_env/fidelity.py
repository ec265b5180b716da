"""Fidelity presets: the SPH particle spacing d0 that sets cost and accuracy.

Particles scale as 1/d0^3 and steps as 1/d0, so one preset step finer costs about 16x.
Every result records the spacing it was made with.
"""

from __future__ import annotations

from rover_terrain_env.validation import ParameterError, check_range

#: preset name -> particle spacing d0 [m]
FIDELITY_PRESETS: dict[str, float] = {
    "paper": 0.005,  # the paper's resolution (GPU)
    "medium": 0.01,
    "coarse": 0.02,  # default on the CPU
}

#: smallest and largest spacing accepted [m]
SPACING_RANGE: tuple[float, float] = (0.002, 0.1)


def resolve_spacing(fidelity: float | str, name: str = "spacing") -> float:
    """Return the particle spacing [m] for a preset name or a number (a numeric string too).

    Args:
        fidelity: a key of :data:`FIDELITY_PRESETS` or a spacing in :data:`SPACING_RANGE` [m].
        name: the parameter as the user wrote it, for the error message (e.g. ``"--spacing"``).
    """
    if isinstance(fidelity, str):
        if fidelity in FIDELITY_PRESETS:
            return FIDELITY_PRESETS[fidelity]
        try:
            fidelity = float(fidelity)
        except ValueError:
            names = ", ".join(FIDELITY_PRESETS)
            raise ParameterError(
                f"{name}={fidelity!r} is neither a preset ({names}) nor a number in "
                f"[{SPACING_RANGE[0]}, {SPACING_RANGE[1]}] m"
            ) from None
    return check_range(name, fidelity, *SPACING_RANGE, unit="m")
