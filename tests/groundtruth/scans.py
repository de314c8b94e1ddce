"""Synthetic 2-D LiDAR scans ray-traced against circles (exact geometry, SICK-like noise)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.types import LaserScanSample

Array = NDArray[np.float64]
LANDMARK_INTENSITY = 3000.0
CLUTTER_INTENSITY = 400.0
# The simulator's thesis layout: three landmarks 3 m apart, 0.8 m right of the alley's centre.
THESIS_LANDMARKS = np.array([[6.0, -0.8], [9.0, -0.8], [12.0, -0.8]])


@dataclass(frozen=True)
class Scanner:
    """A SICK LMS111-like scanner: 270° field of view, 0.5° beams, 20 m range."""

    fov_rad: float = math.radians(270.0)
    increment_rad: float = math.radians(0.5)
    range_min_m: float = 0.05
    range_max_m: float = 20.0

    @property
    def angles(self) -> Array:
        n = round(self.fov_rad / self.increment_rad) + 1
        return -self.fov_rad / 2.0 + self.increment_rad * np.arange(n)


def laser_pose(base_pose: Array, mount: Array) -> Array:
    """Planar pose of the scanner in the map from the base pose and the mount (x, y, yaw)."""
    c, s = math.cos(base_pose[2]), math.sin(base_pose[2])
    x = base_pose[0] + c * mount[0] - s * mount[1]
    y = base_pose[1] + s * mount[0] + c * mount[1]
    return np.array([x, y, base_pose[2] + mount[2]])


def ray_trace(
    pose: Array,
    centres: Array,
    radii: Array,
    intensities: Array,
    stamp_s: float = 0.0,
    scanner: Scanner | None = None,
    rng: np.random.Generator | None = None,
    sigma_m: float = 0.0,
    bias_max_m: float = 0.0,
    offset_m: float = 0.0,
    frame_id: str = "laser",
) -> LaserScanSample:
    """A scan from the scanner pose ``pose`` (x, y, yaw in the map) of circles; the nearest hit
    of each beam. Noise: ``N(0, sigma_m)`` per beam plus a bias uniform in ±``bias_max_m``
    drawn per circle (shared by that circle's beams, as a systematic error), plus ``offset_m``
    on every beam (the simulator's systematic error: one offset for the whole run)."""
    sc = scanner or Scanner()
    angles = sc.angles
    dirs = np.column_stack((np.cos(pose[2] + angles), np.sin(pose[2] + angles)))
    oc = centres - pose[:2]
    tca = dirs @ oc.T
    d2 = np.sum(oc**2, axis=1)[None, :] - tca**2
    inside = (d2 <= radii[None, :] ** 2) & (tca > 0)
    t = np.where(inside, tca - np.sqrt(np.maximum(radii[None, :] ** 2 - d2, 0.0)), np.inf)
    which = np.argmin(t, axis=1)
    ranges = t[np.arange(len(angles)), which]
    hit = np.isfinite(ranges)
    if rng is not None:
        bias = rng.uniform(-bias_max_m, bias_max_m, centres.shape[0])
        ranges = ranges + np.where(hit, rng.normal(0.0, sigma_m, ranges.shape) + bias[which], 0)
    ranges = ranges + offset_m
    hit &= ranges <= sc.range_max_m
    return LaserScanSample(
        stamp_s=stamp_s,
        frame_id=frame_id,
        angle_min_rad=float(angles[0]),
        angle_increment_rad=sc.increment_rad,
        range_min_m=sc.range_min_m,
        range_max_m=sc.range_max_m,
        ranges_m=np.where(hit, ranges, np.inf),
        intensities=np.where(hit, intensities[which], 0.0),
        scan_time_s=0.04,
    )


def world(
    landmarks: Array, radius: float = 0.05, clutter: Array | None = None
) -> tuple[Array, Array, Array]:
    """Centres, radii and intensities of the landmarks plus low-intensity clutter (trunks)."""
    extra = np.zeros((0, 2)) if clutter is None else clutter
    centres = np.vstack((landmarks, extra))
    radii = np.concatenate((np.full(len(landmarks), radius), np.full(len(extra), 0.04)))
    inten = np.concatenate(
        (np.full(len(landmarks), LANDMARK_INTENSITY), np.full(len(extra), CLUTTER_INTENSITY))
    )
    return centres, radii, inten


def vine_trunks(y_rows: tuple[float, ...] = (-1.25, 1.25), x_max: float = 20.0) -> Array:
    """Trunks every 1.3 m along rows at the given y (the thesis' 1.25-1.35 m spacing)."""
    xs = np.arange(0.65, x_max, 1.3)
    return np.array([[x, y] for y in y_rows for x in xs])
