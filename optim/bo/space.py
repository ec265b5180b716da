"""The design space of the co-design studies and its map to the unit cube.

A design is a dict of the eight parameters below. A study frees some of them and fixes the
rest; the free ones, in the order of :data:`ALL_PARAMS`, form the ``d``-dimensional design
vector that the GP sees in ``[0, 1]^d``.

Integer parameters (``n_g``) are continuous for the GP and rounded for the simulation, as in the
paper. Their continuous range is widened by half a step on each side (``n_g`` in ``[1.5, 16.5]``)
so that uniform (Sobol) points give every integer the same probability; rounding is
``floor(x + 0.5)`` clipped to the integer bounds.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from rover_terrain_env.control.pid import PIDGains
from rover_terrain_env.validation import ParameterError, check_known_keys, check_range
from rover_terrain_env.vehicle.wheel import STUDY_BOUNDS

#: wheel geometry parameters (keys of ``WheelDesign.to_dict``)
WHEEL_PARAMS: tuple[str, ...] = ("r_o", "w_r", "g_r", "n_g", "alpha_g")
#: steering PID gains (keys of ``PIDGains.to_dict``)
PID_PARAMS: tuple[str, ...] = ("kp", "ki", "kd")
#: every design parameter, in design-vector order
ALL_PARAMS: tuple[str, ...] = WHEEL_PARAMS + PID_PARAMS
#: parameters that the simulation takes as integers
INTEGER_PARAMS: frozenset[str] = frozenset({"n_g"})

#: study bounds. Wheel: the paper's (r_o [m], w_r = width / r_o, g_r = grouser height / r_o,
#: n_g grousers per revolution, alpha_g [deg]), taken from ``vehicle.STUDY_BOUNDS``.
#: Gains: kp [0, 15], ki and kd [0, 5], a box that holds the paper code's (kp [1, 15], ki and
#: kd [0, 4]) and the zero gains.
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    **{name: (float(lo), float(hi)) for name, (lo, hi) in STUDY_BOUNDS.items()},
    "kp": (0.0, 15.0),
    "ki": (0.0, 5.0),
    "kd": (0.0, 5.0),
}

#: steering gains held fixed in the wheel-only stages (paper, looped study)
PAPER_FIXED_GAINS: dict[str, float] = PIDGains().to_dict()


def round_integer(name: str, value: float, bounds: tuple[float, float]) -> float:
    """Round ``value`` of an integer parameter to the nearest integer inside ``bounds``."""
    lo, hi = bounds
    return float(min(max(math.floor(value + 0.5), lo), hi))


@dataclass(frozen=True)
class DesignSpace:
    """Free and fixed parameters of one optimization stage.

    Build it with :meth:`create`. ``free`` lists the free parameters in design-vector order;
    ``bounds`` holds the bounds of every parameter; ``fixed`` the values of the others.
    """

    free: tuple[str, ...]
    fixed: Mapping[str, float]
    bounds: Mapping[str, tuple[float, float]]

    @classmethod
    def create(
        cls,
        free: Iterable[str],
        fixed: Mapping[str, float] | None = None,
        bounds: Mapping[str, tuple[float, float]] | None = None,
    ) -> DesignSpace:
        """Validate and build a space.

        Args:
            free: names of the free parameters (any order; stored in :data:`ALL_PARAMS` order).
            fixed: values of every parameter that is not free. Missing gains default to the
                paper's fixed gains (5.5, 0, 1); missing wheel parameters are an error.
            bounds: overrides of :data:`DEFAULT_BOUNDS` (each inside the default range).
        """
        free_set = set(free)
        check_known_keys("free parameters", dict.fromkeys(free_set), ALL_PARAMS)
        if not free_set:
            raise ParameterError("free parameters is empty; allowed: " + ", ".join(ALL_PARAMS))
        merged = dict(DEFAULT_BOUNDS)
        for name, (lo, hi) in (bounds or {}).items():
            check_known_keys("bounds", {name: 0}, ALL_PARAMS)
            d_lo, d_hi = DEFAULT_BOUNDS[name]
            lo = check_range(f"bounds.{name} low", lo, d_lo, d_hi)
            hi = check_range(f"bounds.{name} high", hi, lo, d_hi, lo_open=True)
            merged[name] = (lo, hi)
        given = dict(fixed or {})
        check_known_keys("fixed parameters", given, ALL_PARAMS)
        overlap = sorted(free_set & set(given))
        if overlap:
            raise ParameterError(f"parameters {', '.join(overlap)} are both free and fixed")
        values = {k: v for k, v in PAPER_FIXED_GAINS.items() if k not in free_set}
        values.update(given)
        missing = [n for n in ALL_PARAMS if n not in free_set and n not in values]
        if missing:
            raise ParameterError(f"fixed parameters lack a value for {', '.join(missing)}")
        checked = {}
        for name, value in values.items():
            lo, hi = DEFAULT_BOUNDS[name]
            checked[name] = check_range(f"fixed {name}", value, lo, hi)
            if name in INTEGER_PARAMS:
                checked[name] = round_integer(name, checked[name], (lo, hi))
        order = tuple(n for n in ALL_PARAMS if n in free_set)
        return cls(free=order, fixed=checked, bounds=merged)

    @property
    def dim(self) -> int:
        """Number of free parameters ``d``."""
        return len(self.free)

    def continuous_bounds(self) -> np.ndarray:
        """``2 x d`` lower and upper bounds of the continuous (GP) range of the free parameters."""
        rows = []
        for name in self.free:
            lo, hi = self.bounds[name]
            if name in INTEGER_PARAMS:
                lo, hi = lo - 0.5, hi + 0.5
            rows.append((lo, hi))
        return np.asarray(rows, dtype=float).T

    def decode(self, unit: Sequence[float] | np.ndarray) -> dict[str, float]:
        """Map one point of ``[0, 1]^d`` to a full design dict ready for the simulation.

        Integers are rounded; fixed parameters are filled in. Values are clipped to the cube.
        """
        u = np.clip(np.asarray(unit, dtype=float).reshape(-1), 0.0, 1.0)
        if u.shape != (self.dim,):
            raise ParameterError(f"design vector has {u.size} entries; expected {self.dim}")
        lo, hi = self.continuous_bounds()
        values = lo + u * (hi - lo)
        design = dict(self.fixed)
        for name, value in zip(self.free, values, strict=True):
            if name in INTEGER_PARAMS:
                design[name] = round_integer(name, value, self.bounds[name])
            else:
                design[name] = float(value)
        return {name: design[name] for name in ALL_PARAMS}

    def encode(self, design: Mapping[str, float]) -> np.ndarray:
        """Map a design dict (free parameters at least) to its point ``(d,)`` in ``[0, 1]^d``."""
        lo, hi = self.continuous_bounds()
        values = []
        for name in self.free:
            if name not in design:
                raise ParameterError(f"design lacks free parameter {name}")
            b_lo, b_hi = self.bounds[name]
            values.append(check_range(name, design[name], b_lo, b_hi))
        return (np.asarray(values) - lo) / (hi - lo)

    def center(self) -> np.ndarray:
        """The centre of the cube ``(d,)``."""
        return np.full(self.dim, 0.5)

    def sobol(self, n: int, seed: int) -> np.ndarray:
        """``n x d`` scrambled (Owen) Sobol points in ``[0, 1)^d``, the same for the same seed."""
        from torch.quasirandom import SobolEngine

        engine = SobolEngine(self.dim, scramble=True, seed=int(seed))
        return engine.draw(int(n), dtype=_float64()).numpy()

    def split(self, design: Mapping[str, float]) -> tuple[dict[str, float], dict[str, float]]:
        """Split a full design into ``(wheel, pid)`` dicts (``n_g`` as an int)."""
        wheel = {n: design[n] for n in WHEEL_PARAMS}
        wheel["n_g"] = round(wheel["n_g"])
        return wheel, {n: design[n] for n in PID_PARAMS}

    def to_dict(self) -> dict[str, object]:
        """JSON-able description (stored with a study for ``--resume`` checks)."""
        return {
            "free": list(self.free),
            "fixed": dict(self.fixed),
            "bounds": {k: list(v) for k, v in self.bounds.items()},
        }

    @classmethod
    def from_dict(cls, stored: Mapping[str, object]) -> DesignSpace:
        """The space of a :meth:`to_dict` description (validated as by :meth:`create`)."""
        bounds = {k: (float(lo), float(hi)) for k, (lo, hi) in stored["bounds"].items()}
        return cls.create(stored["free"], stored["fixed"], bounds)


def sobol_wheels(n: int, seed: int) -> dict[str, dict[str, float]]:
    """The first ``n`` scrambled Sobol points of the wheel box (``STUDY_BOUNDS``, seed
    ``seed``) as wheel designs (``n_g`` an int), named ``sobol_0``, ``sobol_1``, ..."""
    space = DesignSpace.create(WHEEL_PARAMS)
    points = space.sobol(n, seed) if n else []
    return {f"sobol_{i}": space.split(space.decode(unit))[0] for i, unit in enumerate(points)}


def _float64():
    import torch

    return torch.float64
