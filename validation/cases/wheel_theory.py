"""Bekker's pressure-sinkage law for a rigid wheel: the load of a wheel pressed into the soil,
the law fitted to a press, and the compaction resistance of a rut (docs/validation.md §5.6).

A plate pressed to a depth z [m] into the soil carries the pressure p(z) = k z^n [Pa]
(Bekker's law, with his k_c / b + k_phi folded into one modulus k for one wheel width). A
rigid wheel of radius r [m] and width b [m] pressed straight down to a depth z below the
undisturbed surface meets the soil over the chord |x| <= x_0 = sqrt(r^2 - (r - z)^2), where
the soil under it has been pressed to z - r + sqrt(r^2 - x^2). With p acting vertically
(Bekker's assumption) it carries

    W_s(z) = 2 b ∫_0^{x_0} p(z - r + sqrt(r^2 - x^2)) dx.

A wheel rolling along the soil leaves a rut of depth z: every column it passes has been
pressed from 0 to z, so per unit of travel it does the work b ∫_0^z p(z') dz', and the force
that does it is Bekker's compaction resistance R_c = b k z^(n + 1) / (n + 1) [N]. It leaves out
the soil pushed ahead of the wheel and any elastic rebound behind it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PressLaw:
    """p(z) = k z^n: ``modulus`` k [Pa / m^n], ``exponent`` n, and ``rms_log_error``, the
    root-mean-square of log(fitted load / measured load) over the points fitted."""

    modulus: float
    exponent: float
    rms_log_error: float = 0.0

    def pressure(self, depth: float) -> float:
        """p [Pa] of soil pressed to ``depth`` [m] (0 at and above the surface)."""
        return self.modulus * depth**self.exponent if depth > 0.0 else 0.0

    def compaction_resistance(self, rut_depth: float, width: float) -> float:
        """R_c [N] of a wheel of ``width`` [m] leaving a rut ``rut_depth`` [m] deep."""
        n = self.exponent
        return width * self.modulus * max(rut_depth, 0.0) ** (n + 1.0) / (n + 1.0)


def static_load(law: PressLaw, depth: float, radius: float, width: float) -> float:
    """W_s [N] of a rigid wheel (``radius``, ``width`` [m]) pressed ``depth`` [m] into soil
    with the pressure-sinkage law ``law``; ``depth`` at most ``radius``."""
    from scipy.integrate import quad

    if depth > radius:
        raise ValueError(f"depth={depth!r} m; allowed: at most the radius {radius!r} m")
    if depth <= 0.0:
        return 0.0
    half_chord = math.sqrt(radius**2 - (radius - depth) ** 2)

    def pressure_at(x: float) -> float:
        return law.pressure(depth - radius + math.sqrt(radius**2 - x**2))

    integral, _ = quad(pressure_at, 0.0, half_chord)
    return 2.0 * width * integral


def fit_press_law(
    sinkage: Sequence[float], load: Sequence[float], radius: float, width: float
) -> PressLaw:
    """The law whose :func:`static_load` fits the press points (``sinkage`` [m] > 0,
    ``load`` [N] > 0, equal lengths, at least two) best in log(load), the exponent kept in
    [0, 3]. The fit weighs errors in load; a press's measured scatter is in sinkage."""
    from scipy.optimize import least_squares

    z = np.asarray(sinkage, dtype=float)
    w = np.asarray(load, dtype=float)
    if z.shape != w.shape or z.size < 2 or np.any(z <= 0) or np.any(w <= 0):
        raise ValueError("fit_press_law needs two or more points with sinkage > 0 and load > 0")

    def residuals(params: np.ndarray) -> np.ndarray:
        law = PressLaw(math.exp(params[0]), params[1])
        return np.array(
            [
                math.log(static_load(law, zi, radius, width) / wi)
                for zi, wi in zip(z, w, strict=True)
            ]
        )

    # start: n = 1 through the middle point, where W_s ~ (4/3) b k z sqrt(2 r z)
    middle = z.size // 2
    start_k = w[middle] / (4.0 / 3.0 * width * z[middle] * math.sqrt(2.0 * radius * z[middle]))
    solution = least_squares(
        residuals, [math.log(start_k), 1.0], bounds=([-np.inf, 0.0], [np.inf, 3.0])
    )
    rms = float(np.sqrt(np.mean(solution.fun**2)))
    return PressLaw(math.exp(solution.x[0]), float(solution.x[1]), rms)
