"""Parameter validation helpers and fidelity presets: messages name the parameter and range."""

import pytest

from rover_terrain_env.fidelity import FIDELITY_PRESETS, resolve_spacing
from rover_terrain_env.validation import (
    ParameterError,
    check_choice,
    check_int_range,
    check_known_keys,
    check_range,
    parse_key_values,
)


def test_check_range_accepts_bounds_and_rejects_outside():
    assert check_range("r_o", 0.05, 0.05, 0.14) == 0.05
    assert check_range("r_o", "0.1", 0.05, 0.14) == 0.1
    message = r"r_o=0\.2 is out of range; allowed range \[0\.05, 0\.14\] m"
    with pytest.raises(ParameterError, match=message):
        check_range("r_o", 0.2, 0.05, 0.14, unit="m")


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "abc", None])
def test_check_range_rejects_non_numbers(bad):
    with pytest.raises(ParameterError, match="spacing"):
        check_range("spacing", bad, 0.0, None, lo_open=True)


def test_open_bounds_exclude_the_bound():
    with pytest.raises(ParameterError, match=r"\(0, inf\)"):
        check_range("spacing", 0.0, 0.0, None, lo_open=True)


def test_check_int_range():
    assert check_int_range("n_g", 8.0, 2, 16) == 8
    with pytest.raises(ParameterError, match=r"n_g=8\.5 must be an integer"):
        check_int_range("n_g", 8.5, 2, 16)


def test_choices_and_keys():
    assert check_choice("scenario", "pull", ["pull", "sine"]) == "pull"
    with pytest.raises(ParameterError, match="scenario='hill' is unknown; allowed: pull, sine"):
        check_choice("scenario", "hill", ["pull", "sine"])
    with pytest.raises(ParameterError, match="unknown key"):
        check_known_keys("options", {"wheel": {}, "tyre": {}}, ["wheel", "pid"])


def test_parse_key_values():
    assert parse_key_values("--pid", "kp=5.5, ki=0,kd=1") == {"kp": 5.5, "ki": 0.0, "kd": 1.0}
    with pytest.raises(ParameterError, match="--pid: 'kp' is not of the form key=value"):
        parse_key_values("--pid", "kp")
    with pytest.raises(ParameterError, match="--pid: kp='x' is not a number"):
        parse_key_values("--pid", "kp=x")


def test_fidelity_presets_resolve():
    assert resolve_spacing("paper") == FIDELITY_PRESETS["paper"] == 0.005
    assert resolve_spacing("0.03") == 0.03
    with pytest.raises(ParameterError, match="preset"):
        resolve_spacing("ultra")
