"""Where everything of the vineyard stands: rows of vines, posts, wires, canopy, landmarks.

Pure geometry (no PyBullet): :func:`vineyard_layout` places primitives in the world frame
(``map``, ENU; rows along +x, row ``r`` on ``y = r * spacing``), standing on the terrain.
:mod:`vinenav.sim.world` turns each primitive into one body whose collision and visual shapes
are the same, so the LiDAR hits what the camera sees.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.sim.scenario import Vineyard
from vinenav.sim.terrain import Terrain

Array = NDArray[np.float64]
SINK_M = 0.05
CANOPY_SIZE_CLASSES = 4


@dataclass(frozen=True)
class Cylinder:
    """An upright cylinder: base centre (x, y, z) in metres, radius, height, material name."""

    x: float
    y: float
    z: float
    radius: float
    height: float
    material: str


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: centre (x, y, z) and half extents, metres; material name."""

    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]
    material: str


@dataclass(frozen=True)
class Layout:
    """The placed primitives, the landmarks' centres (N, 2) and radius, the row spacing (metres,
    world frame)."""

    cylinders: tuple[Cylinder, ...]
    boxes: tuple[Box, ...]
    landmarks_xy: Array
    landmark_radius_m: float
    row_spacing_m: float


def field_bounds(spec: Vineyard) -> tuple[float, float, float, float]:
    """(x_min, y_min, x_max, y_max) of the ground: rows plus headlands, one spacing outside."""
    rows = spec.rows
    head = spec.terrain.headland_m
    return (-head, -rows.spacing_m, rows.length_m + head, rows.count * rows.spacing_m)


def gap_center_y(spec: Vineyard, gap: int) -> float:
    """World y of the centre line of alley ``gap`` (between rows ``gap`` and ``gap + 1``), m."""
    return (gap + 0.5) * spec.rows.spacing_m


def vine_positions_x(spec: Vineyard, rng: np.random.Generator) -> Array:
    """x of the vines of one row: spacing uniform in [min, max] plus Gaussian jitter, metres."""
    rows = spec.rows
    xs: list[float] = []
    x = 0.5 * rows.vine_spacing_min_m
    while x < rows.length_m - 0.25 * rows.vine_spacing_min_m:
        xs.append(x + rng.normal(0.0, rows.vine_jitter_m))
        x += rng.uniform(rows.vine_spacing_min_m, rows.vine_spacing_max_m)
    return np.asarray(xs)


def vineyard_layout(spec: Vineyard, terrain: Terrain, rng: np.random.Generator) -> Layout:
    """Place rows, trellis, canopy, overhead cover and landmarks on ``terrain``."""
    rows = spec.rows
    cylinders: list[Cylinder] = []
    boxes: list[Box] = []

    def ground(x: float, y: float) -> float:
        return float(terrain.heights_at(np.array([[x, y]]))[0]) - SINK_M

    half_w = 0.5 * rows.canopy_width_m
    height_c = rows.canopy_top_m - rows.canopy_bottom_m
    for r in range(rows.count):
        y = r * rows.spacing_m
        xs = vine_positions_x(spec, rng)
        for x in xs:
            trunk_h = rows.canopy_bottom_m + 0.1 + SINK_M
            cylinders.append(Cylinder(x, y, ground(x, y), rows.trunk_radius_m, trunk_h, "bark"))
        edges = np.concatenate(([0.0], 0.5 * (xs[1:] + xs[:-1]), [rows.length_m]))
        for i in range(len(xs)):
            size = 1.0 + 0.1 * (rng.integers(CANOPY_SIZE_CLASSES) / (CANOPY_SIZE_CLASSES - 1) - 0.5)
            seg = 0.5 * (edges[i + 1] - edges[i] - rows.canopy_gap_m)
            cx = 0.5 * (edges[i] + edges[i + 1])
            cz = ground(cx, y) + SINK_M + rows.canopy_bottom_m + 0.5 * height_c * size
            boxes.append(
                Box((cx, y, cz), (round(seg, 3), half_w * size, 0.5 * height_c * size), "leaves")
            )
        post_x = [0.0, *edges[rows.post_every_vines : -1 : rows.post_every_vines], rows.length_m]
        for x in post_x:
            height = rows.post_height_m + SINK_M
            cylinders.append(
                Cylinder(float(x), y, ground(x, y), rows.post_radius_m, height, "wood")
            )
        # wires in vine-long pieces: the CPU renderer scans each triangle's screen bounding box
        w = rows.wire_radius_m
        for x0, x1 in itertools.pairwise(edges):
            cx = 0.5 * (x0 + x1)
            base = ground(cx, y) + SINK_M
            for z in rows.wire_heights_m:
                boxes.append(Box((cx, y, base + z), (0.5 * (x1 - x0), w, w), "wire"))

    for cover in spec.canopy_cover:
        mid_x = 0.5 * (cover.x_start_m + cover.x_end_m)
        mid_y = gap_center_y(spec, cover.gap)
        mid_z = ground(mid_x, mid_y) + SINK_M + cover.height_m + 0.5 * cover.thickness_m
        length = cover.x_end_m - cover.x_start_m
        half = (0.5 * length, 0.5 * rows.spacing_m + half_w, 0.5 * cover.thickness_m)
        boxes.append(Box((mid_x, mid_y, mid_z), half, "leaves"))

    lm = spec.landmarks
    lm_y = gap_center_y(spec, lm.gap) + lm.offset_y_m
    lm_xy = np.array([[lm.first_x_m + k * lm.spacing_m, lm_y] for k in range(lm.count)])
    lm_xy = lm_xy.reshape(-1, 2)
    for x, y in lm_xy:
        cylinders.append(
            Cylinder(float(x), float(y), ground(x, y), lm.radius_m, lm.height_m + SINK_M, "tape")
        )
    return Layout(tuple(cylinders), tuple(boxes), lm_xy, lm.radius_m, rows.spacing_m)
