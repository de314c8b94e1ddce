"""SICK LMS111-like 2-D LiDAR: one ``rayTestBatch`` per scan, ranges and intensities.

Beam ``k`` points at ``-fov/2 + k * resolution`` about the ``laser`` frame's z axis (x forward,
counter-clockwise). Range = true distance + the device's systematic offset (drawn once per run,
uniform within ±``systematic_max_m``) + white noise (σ = ``statistical_sigma_m``); beams without
a hit within ``range_max_m`` report ``inf``. Intensities follow the hit body's material and the
incidence angle θ between the beam and the surface normal: diffuse materials give
``gain · (0.3 + 0.7 cos θ)`` weakened with range, below :data:`DIFFUSE_MAX`; retro-reflective tape
returns ``gain · (0.7 + 0.3 cos θ)`` above :data:`RETRO_MIN` (the thesis' 1500 lies between). All
beams of a scan are cast from one pose (no motion distortion within the 40 ms sweep).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from vinenav.recording import FRAMES
from vinenav.sim.bullet import pybullet
from vinenav.sim.scenario import Lidar
from vinenav.types import LaserScanSample

Array = NDArray[np.float64]
# material code (vinenav.sim.world.MATERIALS order) -> intensity gain, device units
MATERIAL_GAIN = {"none": 0.0, "soil": 380.0, "leaves": 620.0, "bark": 700.0, "wood": 900.0,
                 "tape": 3000.0, "wire": 800.0, "robot": 500.0}  # fmt: skip
RETRO_MATERIALS = frozenset({"tape"})
DIFFUSE_MAX = 1400.0
RETRO_MIN = 1600.0
REFERENCE_RANGE_M = 8.0


class LidarModel:
    """Casts a scan from a laser pose in a PyBullet world."""

    def __init__(
        self,
        spec: Lidar,
        materials: tuple[str, ...],
        material_of: NDArray[np.int8],
        rng: np.random.Generator,
    ) -> None:
        self.spec = spec
        self.rng = rng
        self.material_of = material_of
        n = math.floor(spec.fov_rad / spec.resolution_rad + 1e-9) + 1
        self.angles = -0.5 * spec.fov_rad + spec.resolution_rad * np.arange(n)
        self.directions_laser = np.column_stack(
            [np.cos(self.angles), np.sin(self.angles), np.zeros(n)]
        )
        self.gain_of = np.array([MATERIAL_GAIN[m] for m in materials])
        self.retro_of = np.array([m in RETRO_MATERIALS for m in materials])
        self.systematic_m = rng.uniform(-spec.systematic_max_m, spec.systematic_max_m)

    @property
    def beam_count(self) -> int:
        """Beams per scan."""
        return int(self.angles.size)

    def scan(self, client: int, stamp_s: float, T_map_laser: Array) -> LaserScanSample:
        """One scan from ``T_map_laser`` (4, 4) at ``stamp_s``."""
        spec = self.spec
        origin = T_map_laser[:3, 3]
        dirs = self.directions_laser @ T_map_laser[:3, :3].T
        ends = origin + spec.range_max_m * dirs
        starts = np.tile(origin, (ends.shape[0], 1))
        hits = pybullet.rayTestBatch(starts, ends, physicsClientId=client)
        body = np.array([h[0] for h in hits], dtype=np.int64)
        fraction = np.array([h[2] for h in hits])
        hit = body >= 0
        normals = np.zeros((body.size, 3))
        hit_index = np.flatnonzero(hit)
        if hit_index.size:
            normals[hit_index] = [hits[i][4] for i in hit_index]
        true_range = fraction * spec.range_max_m
        noise = self.rng.standard_normal(body.size)
        ranges = np.where(
            hit, true_range + self.systematic_m + spec.statistical_sigma_m * noise, np.inf
        )
        ranges = np.where(hit & (ranges >= spec.range_min_m), ranges, np.inf)

        code = np.where(hit, self.material_of[np.clip(body, 0, self.material_of.size - 1)], 0)
        cos_inc = np.clip(np.abs(np.sum(normals * dirs, axis=1)), 0.0, 1.0)
        retro = self.retro_of[code]
        gain = self.gain_of[code]
        falloff = np.clip((REFERENCE_RANGE_M / np.maximum(true_range, 0.1)) ** 0.3, 0.6, 1.2)
        diffuse = np.minimum(gain * (0.3 + 0.7 * cos_inc) * falloff, DIFFUSE_MAX)
        reflected = np.maximum(gain * (0.7 + 0.3 * cos_inc), RETRO_MIN)
        wobble = 1.0 + spec.intensity_noise * self.rng.standard_normal(body.size)
        intensity = np.where(
            retro,
            np.maximum(reflected * wobble, RETRO_MIN),
            np.minimum(diffuse * wobble, DIFFUSE_MAX),
        )
        intensity = np.where(np.isfinite(ranges), intensity, 0.0)
        return LaserScanSample(
            stamp_s=stamp_s,
            frame_id=FRAMES.laser,
            angle_min_rad=float(self.angles[0]),
            angle_increment_rad=spec.resolution_rad,
            range_min_m=spec.range_min_m,
            range_max_m=spec.range_max_m,
            ranges_m=ranges,
            intensities=intensity,
            time_increment_s=spec.resolution_rad / (2.0 * math.pi * spec.rate_hz),
            scan_time_s=1.0 / spec.rate_hz,
        )
