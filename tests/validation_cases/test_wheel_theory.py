"""Bekker's law for a rigid wheel: the load integral in its closed-form limits, and the fit."""

from __future__ import annotations

import math

import pytest

from validation.cases.wheel_theory import PressLaw, fit_press_law, static_load

RADIUS, WIDTH = 0.0625, 0.06  # the experiments' wheel [m]


def test_a_constant_pressure_is_carried_over_the_chord() -> None:
    """n = 0: the load is the pressure times the contact's chord times the width, exactly."""
    law = PressLaw(5.0e3, 0.0)
    depth = 0.02
    chord = 2.0 * math.sqrt(RADIUS**2 - (RADIUS - depth) ** 2)
    assert static_load(law, depth, RADIUS, WIDTH) == pytest.approx(5.0e3 * chord * WIDTH, rel=1e-9)


@pytest.mark.parametrize("depth", [0.0005, 0.01, 0.03])
def test_a_linear_press_follows_its_closed_form(depth: float) -> None:
    """n = 1: W = 2 b k [(z - r) x0 + (x0 sqrt(r^2 - x0^2) + r^2 asin(x0 / r)) / 2] exactly,
    x0 the half chord; Bekker's shallow form (4/3) b k z sqrt(2 r z) only as z / r -> 0."""
    law = PressLaw(2.0e6, 1.0)
    x0 = math.sqrt(RADIUS**2 - (RADIUS - depth) ** 2)
    segment = x0 * math.sqrt(RADIUS**2 - x0**2) + RADIUS**2 * math.asin(x0 / RADIUS)
    exact = 2.0 * WIDTH * law.modulus * ((depth - RADIUS) * x0 + 0.5 * segment)
    assert static_load(law, depth, RADIUS, WIDTH) == pytest.approx(exact, rel=1e-9)
    shallow = 4.0 / 3.0 * WIDTH * law.modulus * depth * math.sqrt(2.0 * RADIUS * depth)
    assert exact == pytest.approx(shallow, rel=depth / RADIUS)


def test_nothing_is_carried_above_the_surface_and_nothing_below_the_axle() -> None:
    assert static_load(PressLaw(1.0e6, 1.0), -0.001, RADIUS, WIDTH) == 0.0
    assert PressLaw(5.0e3, 0.0).pressure(0.0) == 0.0
    with pytest.raises(ValueError, match="at most the radius"):
        static_load(PressLaw(1.0e6, 1.0), 1.5 * RADIUS, RADIUS, WIDTH)


@pytest.mark.parametrize("exponent", [0.1, 1.3])
def test_the_fit_recovers_the_law_of_a_synthetic_press(exponent: float) -> None:
    law = PressLaw(3.0e6 if exponent > 1 else 2.0e4, exponent)
    depths = [0.004, 0.008, 0.012, 0.016]
    loads = [static_load(law, z, RADIUS, WIDTH) for z in depths]
    fitted = fit_press_law(depths, loads, RADIUS, WIDTH)
    assert fitted.exponent == pytest.approx(exponent, abs=1e-4)
    assert fitted.modulus == pytest.approx(law.modulus, rel=1e-3)
    assert fitted.rms_log_error < 1e-6


def test_the_compaction_resistance_is_the_work_of_pressing_the_rut() -> None:
    """R_c is b times the integral of p from 0 to the rut depth (the work per unit travel)."""
    from scipy.integrate import quad

    law = PressLaw(3.0e6, 1.3)
    work, _ = quad(law.pressure, 0.0, 0.015)
    assert law.compaction_resistance(0.015, WIDTH) == pytest.approx(WIDTH * work, rel=1e-9)


def test_the_fit_refuses_points_it_cannot_take() -> None:
    with pytest.raises(ValueError, match="sinkage > 0"):
        fit_press_law([0.0, 0.01], [1.0, 2.0], RADIUS, WIDTH)
