"""Design space: encoding, integer rounding, fixed parameters and Sobol coverage."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optim.bo.space import (
    ALL_PARAMS,
    DEFAULT_BOUNDS,
    PAPER_FIXED_GAINS,
    PID_PARAMS,
    WHEEL_PARAMS,
    DesignSpace,
    sobol_wheels,
)
from rover_terrain_env.validation import ParameterError


def test_parameter_names_follow_the_interfaces():
    assert WHEEL_PARAMS == ("r_o", "w_r", "g_r", "n_g", "alpha_g")
    assert PID_PARAMS == ("kp", "ki", "kd")
    assert ALL_PARAMS == WHEEL_PARAMS + PID_PARAMS


def test_wheel_bounds_match_the_vehicle_study_bounds():
    vehicle = pytest.importorskip("rover_terrain_env.vehicle")
    for name in WHEEL_PARAMS:
        assert tuple(map(float, vehicle.STUDY_BOUNDS[name])) == DEFAULT_BOUNDS[name]


def test_encode_decode_round_trip_of_continuous_parameters():
    """Continuous parameters map linearly, so decode(encode(x)) = x to rounding error."""
    space = DesignSpace.create(ALL_PARAMS)
    design = {
        "r_o": 0.071,
        "w_r": 1.23,
        "g_r": 0.05,
        "n_g": 7.0,
        "alpha_g": 60.0,
        "kp": 3.3,
        "ki": 0.4,
        "kd": 4.9,
    }
    unit = space.encode(design)
    assert unit.shape == (8,)
    assert np.all((unit > 0) & (unit < 1))
    back = space.decode(unit)
    for name in ALL_PARAMS:
        assert back[name] == pytest.approx(design[name], abs=1e-12)


def test_cube_corners_map_to_bounds_and_integers_stay_inside():
    space = DesignSpace.create(WHEEL_PARAMS)
    low, high = space.decode(np.zeros(5)), space.decode(np.ones(5))
    for name in WHEEL_PARAMS:
        assert (low[name], high[name]) == DEFAULT_BOUNDS[name]


def test_n_g_is_rounded_and_every_integer_gets_the_same_share():
    """n_g's continuous range is [1.5, 16.5]: on a fine uniform grid of the cube, each of
    the 15 integers 2..16 takes 1/15 of the points (up to one grid point)."""
    space = DesignSpace.create(
        ("n_g",), {k: DEFAULT_BOUNDS[k][0] for k in WHEEL_PARAMS[:3]} | {"alpha_g": 90.0}
    )
    grid = (np.arange(15_000) + 0.5) / 15_000
    values = np.array([space.decode([u])["n_g"] for u in grid])
    assert np.all(values == np.round(values))
    counts = np.bincount(values.astype(int))[2:]
    assert len(counts) == 15
    assert np.all(np.abs(counts - 1000) <= 1)
    assert space.decode([0.5])["n_g"] == 9.0
    wheel, _ = space.split(space.decode([0.5]))
    assert isinstance(wheel["n_g"], int)


def test_fixed_parameters_are_filled_in_and_gains_default_to_the_paper():
    space = DesignSpace.create(WHEEL_PARAMS)
    design = space.decode(space.center())
    for name, value in PAPER_FIXED_GAINS.items():
        assert design[name] == value
    gains = DesignSpace.create(
        PID_PARAMS, {"r_o": 0.1, "w_r": 1.0, "g_r": 0.1, "n_g": 8.4, "alpha_g": 90.0}
    )
    assert gains.dim == 3
    assert gains.decode([0.0, 0.0, 0.0])["n_g"] == 8.0


def test_a_stored_space_reads_back_as_the_same_space():
    space = DesignSpace.create(
        PID_PARAMS,
        {"r_o": 0.1, "w_r": 1.0, "g_r": 0.1, "n_g": 8, "alpha_g": 90.0},
        {"kp": (1.0, 6.0)},
    )
    stored = json.loads(json.dumps(space.to_dict()))
    assert DesignSpace.from_dict(stored) == space
    bad = {**stored, "bounds": {**stored["bounds"], "kp": [6.0, 1.0]}}
    with pytest.raises(ParameterError, match="kp"):
        DesignSpace.from_dict(bad)


@pytest.mark.parametrize(
    ("free", "fixed", "needle"),
    [
        (("r_o", "speed"), None, "speed"),
        ((), None, "empty"),
        (("r_o",), {"r_o": 0.1}, "both free and fixed"),
        (PID_PARAMS, {"r_o": 0.1}, "lack a value"),
        (WHEEL_PARAMS, {"kp": 99.0}, "fixed kp"),
    ],
)
def test_bad_spaces_raise_parameter_errors(free, fixed, needle):
    with pytest.raises(ParameterError, match=needle):
        DesignSpace.create(free, fixed)


def test_encode_rejects_out_of_bounds_designs():
    space = DesignSpace.create(WHEEL_PARAMS)
    with pytest.raises(ParameterError, match="r_o"):
        space.encode({"r_o": 0.5, "w_r": 1.0, "g_r": 0.1, "n_g": 8, "alpha_g": 90})


def test_sobol_points_are_seeded_and_stratified():
    """A scrambled Sobol set of 2^10 points is a (t, m, s)-net: each 1-D margin has exactly
    n / 64 points in each of 64 equal bins, and dimensions 1-2 (t = 0) exactly n / 64 in
    each cell of an 8 x 8 grid. Pseudo-random points miss this by ~sqrt(16) points per bin."""
    space = DesignSpace.create(ALL_PARAMS)
    points = space.sobol(1024, seed=3)
    assert points.shape == (1024, 8)
    np.testing.assert_array_equal(points, space.sobol(1024, seed=3))
    assert not np.array_equal(points, space.sobol(1024, seed=4))
    for column in points.T:
        assert np.all(np.bincount((column * 64).astype(int), minlength=64) == 16)
    cells = (points[:, 0] * 8).astype(int) * 8 + (points[:, 1] * 8).astype(int)
    assert np.all(np.bincount(cells, minlength=64) == 16)
    # the first points of a longer draw are the shorter draw (resume relies on it)
    np.testing.assert_array_equal(space.sobol(100, seed=3), points[:100])


def test_sobol_wheels_are_named_designs_inside_the_wheel_box():
    """The first points of the seeded sequence, as WheelDesign dicts with an integer n_g;
    a longer draw starts with the same designs."""
    wheels = sobol_wheels(8, seed=0)
    assert list(wheels) == [f"sobol_{i}" for i in range(8)]
    for wheel in wheels.values():
        assert set(wheel) == set(WHEEL_PARAMS)
        assert isinstance(wheel["n_g"], int)
        for name, (lo, hi) in DEFAULT_BOUNDS.items():
            if name in wheel:
                assert lo <= wheel[name] <= hi
    assert sobol_wheels(3, seed=0) == {k: wheels[k] for k in ("sobol_0", "sobol_1", "sobol_2")}
    assert sobol_wheels(0, seed=0) == {}
