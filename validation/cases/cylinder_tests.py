"""Bendix's load-penetration tests of flat cylinders in loose crushed scoria: data and scatter.

The tests are from the Bendix Corporation's *Lunar Module (LM) Soil Mechanics Study*, report
AM-68-1 (1968), as read from the scanned figures and released as numbers by the Terramechanics
Reference Data collection of the Simulation-Based Engineering Laboratory, University of
Wisconsin-Madison (release 1.0.0, doi:10.5281/zenodo.24477009, CC BY 4.0; docs/validation.md
§4.4). Each point is the collection's canonical reading of the recorder trace, in SI units:

* :data:`TEST_95` (record ``b68-lpt-095``, AM-68-1 Vol. I Fig. 2-45, printed page 2-81): a flat
  cylinder 4 inches in diameter pushed from the surface into loose soil No. 1;
* :data:`TEST_52` and :data:`TEST_53` (records ``b68-lpt-052``/``-053``, Fig. 2-32, page 2-63):
  a 2-inch cylinder pushed into the same loose soil from 1 and 2 inches below the surface. Past
  the start they are two measurements of one penetration, and their difference is the only
  repeat scatter the report prints for the loose soil.

Soil No. 1 is red crushed volcanic scoria ("RS"), narrowly graded (D50 2.2 mm in the soil
sheet of volume II, Fig. A-2; the soil table of volume I gives a mean size of 1.8 mm),
air-dry, placed loose (relative density about 0). Its unit weight in the report's soil table
is 41.4 pcf (663 kg/m^3); the report's own bearing analysis of these beds uses 45 pcf
(721 kg/m^3). Its friction angle in the soil table is 40 deg (direct shear tests on the loose
soil give 38.5 deg, the volume II soil sheet 41 deg, the report's back-analysis of the
penetration tests 39.5-40 deg); the report treats the soil as cohesionless.

Test 95 keeps every trace point from the ink's start to its end. Tests 52 and 53 keep the
points from the end of their first steep step to the last point before the ink's end; their
early points are still in the start's transient, which :func:`relative_band` leaves out. The
reading bounds are about 0.4 mm and 3.5 N for test 95, and 0.8-2.3 N for tests 52 and 53,
where they are as large as the two tests' difference.
"""

from __future__ import annotations

import numpy as np

SOURCE = "Bendix 1968 AM-68-1 load-penetration test 95 (Terramechanics Reference Data 1.0.0)"
DIAMETER = 4 * 0.0254  # test 95's cylinder [m]
REPEAT_DIAMETER = 2 * 0.0254  # tests 52 and 53's cylinder [m]
REPEAT_START_DEPTH = 2 * 0.0254  # the deeper of the repeats' starting depths (test 53) [m]
SOIL_DENSITY = 663.0  # soil No. 1, the report's soil table [kg/m^3]
SOIL_FRICTION_DEG = 40.0  # soil No. 1, the report's soil table (direct shear) [deg]
GRAIN_DIAMETER = 0.0022  # D50 of the volume II soil sheet [m]
BAND_SD = 2.0  # band half-width in standard deviations of one test about the repeats' mean

#: test 95: penetration from the surface [m], load on the cylinder [N]
TEST_95 = np.array(
    [
        (0.000929, 18.57),
        (0.006346, 102.34),
        (0.012702, 161.40),
        (0.019051, 199.74),
        (0.026039, 234.75),
        (0.031746, 262.15),
        (0.038097, 295.87),
        (0.044449, 324.86),
        (0.051437, 369.85),
        (0.057152, 409.36),
        (0.064132, 448.83),
        (0.069851, 487.24),
        (0.076834, 533.28),
        (0.082552, 576.16),
        (0.088900, 614.92),
        (0.095250, 659.57),
        (0.102234, 714.76),
        (0.107950, 753.19),
        (0.114299, 804.92),
        (0.120650, 853.45),
        (0.127632, 906.29),
        (0.133350, 948.93),
        (0.140335, 1010.62),
        (0.146046, 1053.90),
        (0.153034, 1115.36),
        (0.158748, 1147.07),
        (0.165097, 1225.87),
        (0.171454, 1278.46),
        (0.176531, 1329.97),
    ]
)
#: test 52 (started 1 inch down), from the end of its first steep step: depth [m], load [N]
TEST_52 = np.array(
    [
        (0.038266, 61.04),
        (0.044470, 71.02),
        (0.051536, 77.45),
        (0.057279, 84.63),
        (0.063527, 91.28),
        (0.069789, 98.26),
        (0.077175, 108.59),
        (0.083109, 115.14),
        (0.089287, 121.69),
        (0.095339, 128.57),
        (0.103349, 136.89),
        (0.108124, 141.91),
        (0.114247, 148.78),
        (0.120738, 157.07),
        (0.128211, 166.01),
        (0.133719, 173.00),
        (0.139842, 180.48),
        (0.145598, 187.46),
        (0.151479, 194.33),
        (0.159073, 201.42),
        (0.165563, 207.45),
        (0.171438, 214.13),
        (0.178543, 219.53),
    ]
)
#: test 53 (started 2 inches down), from its first steep step on: depth [m], load [N]
TEST_53 = np.array(
    [
        (0.057128, 58.31),
        (0.063433, 80.32),
        (0.069796, 93.52),
        (0.077054, 104.71),
        (0.082616, 112.55),
        (0.088919, 119.22),
        (0.095342, 125.88),
        (0.100281, 131.25),
        (0.108126, 139.94),
        (0.114372, 146.48),
        (0.120741, 153.90),
        (0.127846, 163.17),
        (0.133476, 170.59),
        (0.141068, 179.94),
        (0.146089, 186.49),
        (0.153194, 194.65),
        (0.158829, 199.16),
        (0.165197, 204.98),
        (0.171441, 210.15),
        (0.178546, 216.29),
    ]
)


def load_at(trace: np.ndarray, depth: float | np.ndarray) -> float | np.ndarray:
    """A trace's load [N] at ``depth`` [m], linear between its points (inside its range)."""
    low, high = trace[0, 0], trace[-1, 0]
    if np.any((np.asarray(depth) < low) | (np.asarray(depth) > high)):
        raise ValueError(f"depth outside the trace's range [{low:g}, {high:g}] m")
    return np.interp(depth, trace[:, 0], trace[:, 1])


def repeat_scatter(first: np.ndarray, second: np.ndarray, start: float, points: int = 50) -> float:
    """Relative standard deviation of one test about the mean of two repeats [-].

    Both traces are read at ``points`` depths from ``start`` to the end of the shorter one. At
    each depth the two loads a, b give the sample standard deviation |a - b| / sqrt(2) of a
    single test, relative to their mean; the result pools these over the depths (root mean
    square), as one scatter for the whole curve.
    """
    end = min(first[-1, 0], second[-1, 0])
    if start >= end:
        raise ValueError(f"start {start:g} m is past the repeats' common range (ends {end:g} m)")
    depths = np.linspace(start, end, points)
    a, b = load_at(first, depths), load_at(second, depths)
    relative = np.abs(a - b) / np.sqrt(2.0) / (0.5 * (a + b))
    return float(np.sqrt(np.mean(relative**2)))


def relative_band() -> float:
    """Half-width of the pass band relative to the measured load [-]: ``BAND_SD`` times the
    loose soil's repeat scatter, taken from one repeat diameter past the deeper start, where
    the start's transient has passed."""
    start = REPEAT_START_DEPTH + REPEAT_DIAMETER
    return BAND_SD * repeat_scatter(TEST_52, TEST_53, start)
