"""The result of one episode (rover or single-wheel rig): what ``evaluate`` returns."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from rover_terrain_env._version import __version__
from rover_terrain_env.metrics import SCORED_STATUSES


def finite_or_none(value: float | None) -> float | None:
    """``value`` as a float, or None when it is None or not finite (JSON has no NaN)."""
    return float(value) if value is not None and math.isfinite(value) else None


def arch_name() -> str:
    """The Taichi backend in use ("cpu", "cuda", ...), or "unknown" before Taichi starts."""
    from rover_terrain_env.terrain.runtime import active_arch

    return active_arch() or "unknown"


@dataclass
class EpisodeResult:
    """Outcome of one episode (``to_dict`` is the ``rover-crm simulate --json`` contract).

    Times in s, lengths in m, power in W, angles in rad. ``objective`` is finite for the
    scored statuses ``"ok"`` and ``"timeout"`` (``metrics.SCORED_STATUSES``; a timeout's
    ``time_s`` is the time limit) and NaN for a failure. ``preset`` is the scenario preset
    ("paper" or "code", docs/scenarios.md §1.5; "none" for the rig), ``objective_preset`` the
    J constants actually used. ``formula_set`` names the terrain's formula set and
    ``terrain_settings`` holds every terrain setting (docs/terrain.md §13).
    ``resolution_warning`` is None when the spacing resolves the wheel, else what it does not
    resolve (docs/scenarios.md §9.1). ``marker_placement`` is where the wheels' marker layers
    sit against their design surfaces (``vehicle.MARKER_PLACEMENTS``, docs/vehicle.md §2.3).
    ``extra`` holds
    scenario-specific results (single-wheel: slip, sinkage_m, drawbar_n, torque_nm and their
    series) and is merged into ``to_dict``. The statuses and the objective are described in
    docs/scenarios.md §1 and §8.
    """

    scenario: str
    spacing: float
    wheel: dict[str, float]
    pid: dict[str, float]
    seed: int
    status: str
    time_s: float
    rms_error_m: float
    mean_power_w: float
    side_slip_rms_rad: float
    objective: float
    objective_terms: dict[str, float]
    weights: dict[str, float]
    wall_s: float
    sim_steps: int
    particles: int
    version: str = __version__
    timing: dict[str, float] = field(default_factory=dict)
    objective_preset: str = "paper"
    preset: str = "paper"
    resolution_warning: str | None = None
    objective_bound: float | None = None
    formula_set: str = "chrono"
    terrain_settings: dict[str, Any] = field(default_factory=dict)
    marker_placement: str = "on_surface"
    soil: dict[str, float] = field(default_factory=dict)
    arch: str = "cpu"
    trajectory: dict[str, list[float]] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Whether J is a score an optimizer can use: the rover reached the goal or ran out
        of time (``metrics.SCORED_STATUSES``), not a failure (``objective`` is then NaN)."""
        return self.status in SCORED_STATUSES and math.isfinite(self.objective)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict; non-finite floats become ``None`` (JSON null)."""
        out: dict[str, Any] = {}
        for key, value in self.__dict__.items():
            if key == "extra" or (key == "trajectory" and value is None):
                continue
            out[key] = value
        out.update(
            {k: finite_or_none(v) if isinstance(v, float) else v for k, v in self.extra.items()}
        )
        for key in ("time_s", "rms_error_m", "mean_power_w", "side_slip_rms_rad", "objective"):
            out[key] = finite_or_none(out[key])
        out["objective_terms"] = {k: finite_or_none(v) for k, v in self.objective_terms.items()}
        return out
