"""Episode metrics and the paper's composite objective.

Quantities (the paper's definitions, docs/scenarios.md §1):

- cross-track error e: horizontal distance of the chassis reference point to the scenario's
  error curve [m] (the reference waypoint polyline by default; the racetrack's tracked Bezier
  path), sampled from ``error_start_s`` on; e_rms is its RMS;
- mean mechanical motor power P_avg = mean(tau_m omega_m) after ``power_start_s`` [W];
- side slip beta = atan2(v_y, v_x) in the chassis frame, sampled when the planar speed is at
  least ``slip_min_speed_mps``; beta_rms is its RMS [rad];
- time t to reach the goal [s].

Composite J = w_s r_t + w_t e_n + w_p p_n with r_t = s (t - t_0) / (L / v_ref),
e_n = s e_rms / e_ideal and p_n = s P_avg / P_ideal, s = 10. Preset "paper" (default):
t_0 = 0, v_ref = 5 m/s, e_ideal = 0.01 m, P_ideal = 20 W. Preset "code" (the paper's public
scripts): t_0 = 0.5 s, v_ref = 3 m/s (the target speed), e_ideal = 0.03 m, P_ideal = 100 W.

J is finite for the statuses in :data:`SCORED_STATUSES`: the goal reached, or the time limit
reached, whose time term is taken at the limit (docs/scenarios.md §1.2, §8.2).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass

import numpy as np

from rover_terrain_env.validation import ParameterError, check_choice, check_known_keys, check_range

#: tolerance on w_s + w_t + w_p = 1
WEIGHT_SUM_TOLERANCE = 1e-6
#: end statuses of a rover episode that are scored with a finite J: "ok" (the goal reached)
#: and "timeout" (the time limit reached; its time term at the limit); every other status is
#: a failure with J = NaN (docs/scenarios.md §8.2)
SCORED_STATUSES: tuple[str, ...] = ("ok", "timeout")
#: the status of an episode stopped early because a lower bound on its J already exceeded a
#: threshold (``run_episode(prune_above=...)``): not a failure, not scored, J is censored
PRUNED_STATUS = "pruned"


def polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Horizontal distance [m] of each point to the nearest segment of a polyline.

    Args:
        points: ``(k, 2)`` (or ``(k, 3)``, z ignored) query points [m].
        polyline: ``(n >= 2, 2)`` vertices [m].

    Returns:
        ``(k,)`` distances [m].
    """
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))[:, None, :2]  # (k, 1, 2)
    a = np.asarray(polyline, dtype=np.float64)[:-1, :2][None]  # (1, n-1, 2)
    ab = np.asarray(polyline, dtype=np.float64)[1:, :2][None] - a
    length2 = np.maximum(np.sum(ab * ab, axis=2), 1e-300)
    u = np.clip(np.sum((p - a) * ab, axis=2) / length2, 0.0, 1.0)
    nearest = a + u[..., None] * ab
    return np.min(np.linalg.norm(p - nearest, axis=2), axis=1)


def polyline_length(polyline: np.ndarray) -> float:
    """Total length [m] of a ``(n, 2)`` polyline."""
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(polyline)[:, :2], axis=0), axis=1)))


@dataclass(frozen=True, kw_only=True)
class ObjectiveWeights:
    """Weights of J: w_s (time), w_t (tracking), w_p (power); non-negative, summing to 1.

    The default is the paper's joint study (0.4, 0.2, 0.4).
    """

    w_s: float = 0.4
    w_t: float = 0.2
    w_p: float = 0.4

    def __post_init__(self) -> None:
        for name in ("w_s", "w_t", "w_p"):
            object.__setattr__(
                self, name, check_range(f"weights.{name}", getattr(self, name), 0.0, 1.0)
            )
        total = self.w_s + self.w_t + self.w_p
        if abs(total - 1.0) > WEIGHT_SUM_TOLERANCE:
            raise ParameterError(f"weights w_s+w_t+w_p={total:g} must equal 1")

    @classmethod
    def from_dict(cls, values: Mapping[str, float]) -> ObjectiveWeights:
        """Build from ``{"w_s":..,"w_t":..,"w_p":..}`` (missing keys take the defaults)."""
        check_known_keys("weights", values, ("w_s", "w_t", "w_p"))
        return cls(**{key: float(value) for key, value in values.items()})

    def to_dict(self) -> dict[str, float]:
        """``{"w_s":..,"w_t":..,"w_p":..}``."""
        return asdict(self)


@dataclass(frozen=True, kw_only=True)
class ObjectiveConstants:
    """Normalisations of J's terms.

    Attributes:
        v_ref_mps: speed of the ideal completion time L / v_ref [m/s].
        time_offset_s: subtracted from the completion time before normalising [s].
        e_ideal_m: reference RMS cross-track error [m].
        p_ideal_w: reference mean mechanical power [W].
        scale: common factor of every term.
    """

    v_ref_mps: float = 5.0
    time_offset_s: float = 0.0
    e_ideal_m: float = 0.01
    p_ideal_w: float = 20.0
    scale: float = 10.0

    def __post_init__(self) -> None:
        check_range("v_ref_mps", self.v_ref_mps, 0.0, None, lo_open=True, unit="m/s")
        check_range("time_offset_s", self.time_offset_s, 0.0, None, unit="s")
        check_range("e_ideal_m", self.e_ideal_m, 0.0, None, lo_open=True, unit="m")
        check_range("p_ideal_w", self.p_ideal_w, 0.0, None, lo_open=True, unit="W")
        check_range("scale", self.scale, 0.0, None, lo_open=True)

    @classmethod
    def preset(cls, name: str) -> ObjectiveConstants:
        """``"paper"`` (the paper's text) or ``"code"`` (the paper's public scripts)."""
        return OBJECTIVE_PRESETS[check_choice("objective preset", name, OBJECTIVE_PRESETS)]

    def terms(
        self, time_s: float, path_length_m: float, rms_error_m: float, mean_power_w: float
    ) -> dict[str, float]:
        """The normalised terms ``{"r_t":.., "e_n":.., "p_n":..}`` of J."""
        ideal_time = path_length_m / self.v_ref_mps
        return {
            "r_t": self.scale * (time_s - self.time_offset_s) / ideal_time,
            "e_n": self.scale * rms_error_m / self.e_ideal_m,
            "p_n": self.scale * mean_power_w / self.p_ideal_w,
        }


OBJECTIVE_PRESETS: dict[str, ObjectiveConstants] = {
    "paper": ObjectiveConstants(),
    "code": ObjectiveConstants(v_ref_mps=3.0, time_offset_s=0.5, e_ideal_m=0.03, p_ideal_w=100.0),
}


def composite(terms: Mapping[str, float], weights: ObjectiveWeights) -> float:
    """J = w_s r_t + w_t e_n + w_p p_n; a term with zero weight never contributes (even NaN)."""
    total = 0.0
    for weight, key in ((weights.w_s, "r_t"), (weights.w_t, "e_n"), (weights.w_p, "p_n")):
        if weight > 0.0:
            total += weight * terms[key]
    return total


class EpisodeMetrics:
    """Running accumulators of one episode's metrics.

    Args:
        polyline: ``(n, 2)`` reference waypoint polyline [m]: the curve of the cross-track
            error unless ``distance`` is given, and L by default.
        path_length_m: L of the time term [m] (the polyline length by default).
        constants: normalisations of J.
        distance: horizontal distance [m] of a world ``(2,)`` point (x, y) to the curve the
            cross-track error is measured against; default: to the polyline.
        error_start_s: first time at which the cross-track error is counted [s].
        power_start_s: first time at which the motor power is counted [s].
        slip_min_speed_mps: minimum planar speed for a side-slip sample [m/s].
    """

    def __init__(
        self,
        polyline: np.ndarray,
        path_length_m: float | None = None,
        constants: ObjectiveConstants | None = None,
        *,
        distance: Callable[[np.ndarray], float] | None = None,
        error_start_s: float = 0.5,
        power_start_s: float = 0.5,
        slip_min_speed_mps: float = 0.1,
    ) -> None:
        self.polyline = np.asarray(polyline, dtype=np.float64)[:, :2]
        self.path_length_m = (
            polyline_length(self.polyline) if path_length_m is None else path_length_m
        )
        self.constants = constants or ObjectiveConstants()
        self.distance = distance or self._polyline_distance
        self.error_start_s = error_start_s
        self.power_start_s = power_start_s
        self.slip_min_speed_mps = slip_min_speed_mps
        self.reset()

    def _polyline_distance(self, point: np.ndarray) -> float:
        """Horizontal distance [m] of a ``(2,)`` point to the reference polyline."""
        return float(polyline_distance(point[None], self.polyline)[0])

    def reset(self) -> None:
        """Forget every sample."""
        self.time_s = 0.0
        self.num_samples = 0
        self.finish_time_s: float | None = None
        self._error_sq = 0.0
        self._error_count = 0
        self._power_sum = 0.0
        self._power_count = 0
        self._slip_sq = 0.0
        self._slip_count = 0
        self.last_error_m = 0.0

    def add_sample(
        self,
        time_s: float,
        position: np.ndarray,
        body_velocity: tuple[float, float],
        motor_power_w: float,
    ) -> None:
        """Record one sample.

        Args:
            time_s: episode time [s].
            position: chassis reference point (x, y[, z]) [m].
            body_velocity: (v_x, v_y) of the chassis in its own frame [m/s].
            motor_power_w: mechanical motor power tau_m omega_m at this time [W].
        """
        self.time_s = time_s
        self.num_samples += 1
        if time_s >= self.error_start_s:
            self.last_error_m = float(self.distance(np.asarray(position, dtype=np.float64)[:2]))
            self._error_sq += self.last_error_m**2
            self._error_count += 1
        if time_s >= self.power_start_s:
            self._power_sum += motor_power_w
            self._power_count += 1
        vx, vy = body_velocity
        if math.hypot(vx, vy) >= self.slip_min_speed_mps:
            self._slip_sq += math.atan2(vy, vx) ** 2
            self._slip_count += 1

    @property
    def rms_error_m(self) -> float:
        """RMS cross-track error so far [m] (0 before the first counted sample)."""
        return math.sqrt(self._error_sq / self._error_count) if self._error_count else 0.0

    @property
    def mean_power_w(self) -> float:
        """Mean mechanical motor power so far [W] (0 before the first counted sample)."""
        return self._power_sum / self._power_count if self._power_count else 0.0

    @property
    def side_slip_rms_rad(self) -> float:
        """RMS side-slip angle so far [rad] (0 before the first counted sample)."""
        return math.sqrt(self._slip_sq / self._slip_count) if self._slip_count else 0.0

    def terms(self, time_s: float | None = None) -> dict[str, float]:
        """J's normalised terms at ``time_s`` (default: the finish time, else the last sample)."""
        if time_s is None:
            time_s = self.finish_time_s if self.finish_time_s is not None else self.time_s
        return self.constants.terms(time_s, self.path_length_m, self.rms_error_m, self.mean_power_w)

    def objective_terms_so_far(
        self, weights: ObjectiveWeights, time_s: float | None = None
    ) -> np.ndarray:
        """Weighted terms ``(3,)`` = (w_s r_t, w_t e_n, w_p p_n) so far; they sum to
        :meth:`objective_so_far`. Zeros before any sample; a zero weight gives exactly 0.

        ``time_s`` [s] replaces the time of the time term (default as in :meth:`terms`); the
        env charges a run that ends without reaching the goal the time limit this way.
        """
        if self.num_samples == 0:
            return np.zeros(3)
        terms = self.terms(time_s)
        pairs = ((weights.w_s, "r_t"), (weights.w_t, "e_n"), (weights.w_p, "p_n"))
        return np.array([w * terms[key] if w > 0.0 else 0.0 for w, key in pairs])

    def objective_so_far(self, weights: ObjectiveWeights) -> float:
        """Running J with the time so far as the time term; 0 before any sample.

        At the goal it equals the episode's final J, so per-step increments sum to J.
        """
        if self.num_samples == 0:
            return 0.0
        return composite(self.terms(), weights)
