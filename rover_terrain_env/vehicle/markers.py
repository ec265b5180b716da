"""BCE marker cloud of a wheel: how the CRM terrain sees the wheel.

Frame: origin at the wheel centre, axle along +y; azimuth theta is measured in the x-z plane
from +x, radial direction e_r = (cos theta, 0, sin theta). Shapes: m markers -> (m, 3) [m].

Construction (after the paper's generator, docs/vehicle.md §2.3, with spacing d0):

* Rim shell: cylindrical layers at radii R, R - d0, R - 2 d0, ... (outermost on the surface R,
  layers inward). As many layers as the shell thickness holds (``int(t/d0) + 1``: 5 at the
  paper's 5 mm), but at least :data:`MIN_BCE_LAYERS` = 3 so the SPH kernel (support 2h =
  2.4 d0) always sees a full boundary, as far as the radius stays positive. Axially the
  layer spans [-W/2, W/2] with its end rows on the rim sides; azimuthally each layer has
  round(2 pi r / d0) markers, so the arc spacing is ~d0 on every layer.
* Grousers: plates parallel to the axle at azimuths 2 pi k / n_g. Height layers from the tip
  (R + g_h, on the surface) inward in steps of d0, down to R + d0/2 (the rim's outer layer
  carries the foot). Across the thickness ``int(t_g/d0) + 1`` rows centred on the mid-plane
  (3 rows at -5, 0, +5 mm in the paper). The fan angle is realised as in the paper's code: at
  height h above the rim the plate spans y in [-(W/2 + h cot alpha_g), W/2 + h cot alpha_g].
  Rows along y are spread evenly over that span (symmetric, unlike the paper's truncation).

Placement against the design's surfaces (``placement``, docs/vehicle.md §2.3): soil stops
about d0/2 beyond a marker layer, so with the layers on the design's surfaces ("on_surface",
the paper's generator, the default) the soil meets a wheel d0/2 larger on every face. "inset"
moves every face's layers d0/2 inwards (rim layers to R - d0/2, R - 3 d0/2, ...; rim rows
over |y| <= W/2 - d0/2; grouser layers with the rim, each end of their spans d0/2 in), so
the soil meets the design's rim, sides and grouser tips. A grouser's rows across its
thickness stay (moved in, one not thicker than d0 would keep none), so its flanks keep the
d0/2 stand-off.

Deviation from the paper's code, on purpose: the paper drops grousers shorter than 2 d0 (at
d0 = 5 mm, anything under 1 cm). Here a grouser keeps its tip layer as long as it is at least
d0/2 tall, so coarse-fidelity runs still feel the grousers.
"""

from __future__ import annotations

import math

import numpy as np

from rover_terrain_env.validation import check_choice, check_range
from rover_terrain_env.vehicle.wheel import WheelDesign

#: Minimum BCE depth in marker layers (SPH kernel support 2h = 2.4 d0 < 3 d0).
MIN_BCE_LAYERS = 3

#: Where the marker layers sit against the design's surfaces: "on_surface" (the paper's
#: generator; the soil meets the wheel d0/2 outside them) or "inset" (d0/2 inside them, so the
#: soil meets the design's surfaces).
MARKER_PLACEMENTS = ("on_surface", "inset")


def marker_inset(placement: str, spacing: float) -> float:
    """How far [m] every face's marker layers sit inside the design's surface."""
    check_choice("placement", placement, MARKER_PLACEMENTS)
    return 0.5 * spacing if placement == "inset" else 0.0


def _even_rows(half_extent: float, spacing: float) -> np.ndarray:
    """Evenly spread coordinates on [-half, half], step <= ~spacing, both ends included."""
    count = max(round(2.0 * half_extent / spacing), 0) + 1
    return np.linspace(-half_extent, half_extent, count) if count > 1 else np.zeros(1)


def rim_layer_radii(
    wheel: WheelDesign, spacing: float, placement: str = "on_surface"
) -> np.ndarray:
    """Radii of the rim shell's marker layers [m], outermost (R, or R - d0/2 inset) first.

    Layers closer to the axis than d0/4 are dropped. Inset layers sit half a spacing deeper,
    so that rule would leave a core wider than d0 empty whenever it drops one: there an inset
    layer within d0/4 of the axis becomes the axis itself (radius 0, one marker per row)."""
    count = max(int(wheel.shell_thickness / spacing + 1e-9) + 1, MIN_BCE_LAYERS)
    outer = wheel.rim_radius - marker_inset(placement, spacing)
    radii = outer - spacing * np.arange(count)
    if placement == "inset":
        radii = np.where(np.abs(radii) <= 0.25 * spacing, 0.0, radii)
        return radii[radii >= 0.0]
    return radii[radii > 0.25 * spacing]


def grouser_layer_heights(wheel: WheelDesign, spacing: float) -> np.ndarray:
    """Heights above the rim of the grouser marker layers [m], tip first (empty if none)."""
    if not wheel.has_grousers:
        return np.zeros(0)
    heights = wheel.grouser_height - spacing * np.arange(int(wheel.grouser_height / spacing) + 1)
    return heights[heights >= 0.5 * spacing - 1e-12]


def _rim_markers(wheel: WheelDesign, spacing: float, placement: str) -> np.ndarray:
    rows_y = _even_rows(0.5 * wheel.width - marker_inset(placement, spacing), spacing)
    blocks = []
    for radius in rim_layer_radii(wheel, spacing, placement):
        count = max(round(2.0 * math.pi * radius / spacing), 3) if radius > 0.0 else 1
        theta = np.arange(count) * (2.0 * math.pi / count)
        ring = np.stack([radius * np.cos(theta), radius * np.sin(theta)], axis=1)
        block = np.empty((count * rows_y.size, 3))
        block[:, 0] = np.repeat(ring[:, 0], rows_y.size)
        block[:, 1] = np.tile(rows_y, count)
        block[:, 2] = np.repeat(ring[:, 1], rows_y.size)
        blocks.append(block)
    return np.concatenate(blocks, axis=0)


def _grouser_plate(wheel: WheelDesign, spacing: float, placement: str) -> np.ndarray:
    """Markers of one grouser at azimuth 0, as (u, s, y): radial, tangential, axial [m]."""
    inset = marker_inset(placement, spacing)
    offsets = _even_rows(0.5 * wheel.grouser_thickness, spacing)
    rows = []
    for height in grouser_layer_heights(wheel, spacing):
        ys = _even_rows(wheel.grouser_half_width_at(height) - inset, spacing)
        u = wheel.rim_radius - inset + height
        for s in offsets:
            rows.append(np.stack([np.full(ys.size, u), np.full(ys.size, s), ys], axis=1))
    return np.concatenate(rows, axis=0) if rows else np.zeros((0, 3))


def wheel_markers(wheel: WheelDesign, spacing: float, placement: str = "on_surface") -> np.ndarray:
    """BCE marker positions of ``wheel`` at marker spacing ``spacing`` (d0) [m].

    Args:
        wheel: the design.
        spacing: marker spacing d0 [m] (the terrain's particle spacing), > 0.
        placement: one of :data:`MARKER_PLACEMENTS`: the layers on the design's surfaces
            ("on_surface", the paper's) or d0/2 inside them ("inset").

    Returns:
        ``m x 3`` float64 marker positions in the wheel frame (origin at the centre, axle +y).
    """
    rim, grousers = _rim_and_grousers(wheel, spacing, placement)
    return np.concatenate([rim, grousers], axis=0)


def _rim_and_grousers(
    wheel: WheelDesign, spacing: float, placement: str
) -> tuple[np.ndarray, np.ndarray]:
    """The rim shell's and the grousers' markers (each ``k x 3``, wheel frame [m]), in the
    order :func:`wheel_markers` concatenates them."""
    spacing = check_range("spacing", spacing, 0.0, wheel.r_o, lo_open=True, unit="m")
    plate = _grouser_plate(wheel, spacing, placement)
    grousers = [np.zeros((0, 3))]
    for theta in wheel.grouser_azimuths():
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        # e_r = (cos, 0, sin), e_t = (-sin, 0, cos): p = u e_r + s e_t + y e_y
        x = plate[:, 0] * cos_t - plate[:, 1] * sin_t
        z = plate[:, 0] * sin_t + plate[:, 1] * cos_t
        grousers.append(np.stack([x, plate[:, 2], z], axis=1))
    return _rim_markers(wheel, spacing, placement), np.concatenate(grousers, axis=0)


def wheel_velocity_points(
    wheel: WheelDesign, spacing: float, placement: str = "on_surface"
) -> np.ndarray:
    """The points whose rigid velocity the markers of :func:`wheel_markers` (same
    ``placement``) prescribe to the soil (``CRMTerrain.add_body``), in the same order and
    frame (``m x 3`` [m]).

    Soil stops about d0/2 beyond the outer marker layer, so the soil meets the rim on the
    cylinder r = R + d0/2 and its sides |y| = W/2 + d0/2 (docs/vehicle.md §2.3; R and W with
    "inset" placement, whose layers sit d0/2 inside them). A rim marker
    prescribes the velocity of the nearest point of that surface: on the cylinder (the
    nearer for the outer layer and most of the shell) it is moved out radially to R + d0/2,
    on a side it keeps its own velocity (the wheel spins about y). Without this a rim marker
    at depth r below R + d0/2 prescribes the tangential velocity of a wheel that much smaller
    (docs/terrain.md §8.2). Grouser markers keep their own positions: the soil meets their
    faces, whose velocity is along the normal and the same at the marker's radius. Markers on
    the axis (inset placement's core, :func:`rim_layer_radii`) have no nearest point on the
    cylinder and keep theirs: the centre's velocity.
    """
    shell, grousers = _rim_and_grousers(wheel, spacing, placement)
    radius = np.hypot(shell[:, 0], shell[:, 2])
    stand_off = 0.5 * spacing - marker_inset(placement, spacing)
    outer = wheel.rim_radius + stand_off
    to_cylinder = outer - radius
    to_side = 0.5 * wheel.width + stand_off - np.abs(shell[:, 1])
    on_cylinder = (to_cylinder <= to_side + 1e-12) & (radius > 0.0)
    scale = np.where(on_cylinder, outer / np.where(radius > 0.0, radius, 1.0), 1.0)
    shell[:, 0] *= scale
    shell[:, 2] *= scale
    return np.concatenate([shell, grousers], axis=0)
