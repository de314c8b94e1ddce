"""Ground of the vineyard: a height grid with smooth bumps, and its exact triangle interpolation.

The grid covers the field in the world (``map``, ENU) frame; each cell is split along its
(x0, y0)–(x1, y1) diagonal into two triangles, the same triangles the PyBullet ground mesh is
built from, so :meth:`Terrain.heights_at` is the height of the very surface the LiDAR and camera
see. Heights in metres above the world origin's horizontal plane.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from vinenav.sim.scenario import Terrain as TerrainSpec

Array = NDArray[np.float64]
N_WAVES = 12


@dataclass(frozen=True, eq=False)
class Terrain:
    """Heights ``heights_m[iy, ix]`` at ``x = x0_m + ix * grid_m``, ``y = y0_m + iy * grid_m``."""

    x0_m: float
    y0_m: float
    grid_m: float
    heights_m: Array

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx) vertices."""
        ny, nx = self.heights_m.shape
        return int(ny), int(nx)

    def heights_at(self, xy: Array) -> Array:
        """Ground height (N,) under points (N, 2), metres (clamped to the grid's edge)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        ny, nx = self.shape
        gx = np.clip((xy[:, 0] - self.x0_m) / self.grid_m, 0.0, nx - 1 - 1e-9)
        gy = np.clip((xy[:, 1] - self.y0_m) / self.grid_m, 0.0, ny - 1 - 1e-9)
        ix, iy = np.floor(gx).astype(np.intp), np.floor(gy).astype(np.intp)
        u, v = gx - ix, gy - iy
        h = self.heights_m
        h00, h10 = h[iy, ix], h[iy, ix + 1]
        h01, h11 = h[iy + 1, ix], h[iy + 1, ix + 1]
        lower = h00 + u * (h10 - h00) + v * (h11 - h10)
        upper = h00 + v * (h01 - h00) + u * (h11 - h01)
        return np.where(u >= v, lower, upper)

    def height_at(self, x: float, y: float) -> float:
        """Ground height under one point, metres (the scalar twin of :meth:`heights_at`)."""
        ny, nx = self.heights_m.shape
        gx = min(max((x - self.x0_m) / self.grid_m, 0.0), nx - 1 - 1e-9)
        gy = min(max((y - self.y0_m) / self.grid_m, 0.0), ny - 1 - 1e-9)
        ix, iy = int(gx), int(gy)
        u, v = gx - ix, gy - iy
        row0, row1 = self._rows[iy], self._rows[iy + 1]
        h00, h10, h01, h11 = row0[ix], row0[ix + 1], row1[ix], row1[ix + 1]
        if u >= v:
            return float(h00 + u * (h10 - h00) + v * (h11 - h10))
        return float(h00 + v * (h01 - h00) + u * (h11 - h01))

    @cached_property
    def _rows(self) -> list[list[float]]:
        return [[float(h) for h in row] for row in self.heights_m]

    def vertex_normals(self) -> Array:
        """Unit normals (ny, nx, 3) of the surface at the grid vertices (central differences)."""
        dz_dy, dz_dx = np.gradient(self.heights_m, self.grid_m)
        normals = np.stack([-dz_dx, -dz_dy, np.ones_like(dz_dx)], axis=-1)
        return np.asarray(normals / np.linalg.norm(normals, axis=-1, keepdims=True))


def make_terrain(
    spec: TerrainSpec,
    bounds_xy: tuple[float, float, float, float],
    rng: np.random.Generator,
) -> Terrain:
    """A bumpy ground over ``bounds_xy = (x_min, y_min, x_max, y_max)`` (metres, world frame).

    Heights are a sum of plane waves with random directions, wavelengths within ±50 % of
    ``spec.bump_wavelength_m`` and phases, scaled so that their peak is ``bump_amplitude_m``.
    """
    x_min, y_min, x_max, y_max = bounds_xy
    g = spec.grid_m
    nx = int(np.ceil((x_max - x_min) / g)) + 1
    ny = int(np.ceil((y_max - y_min) / g)) + 1
    xs = x_min + g * np.arange(nx)
    ys = y_min + g * np.arange(ny)
    X, Y = np.meshgrid(xs, ys)
    directions = rng.uniform(0.0, 2.0 * np.pi, N_WAVES)
    wavelengths = spec.bump_wavelength_m * rng.uniform(0.5, 1.5, N_WAVES)
    phases = rng.uniform(0.0, 2.0 * np.pi, N_WAVES)
    heights = np.zeros_like(X)
    for theta, lam, phase in zip(directions, wavelengths, phases, strict=True):
        k = 2.0 * np.pi / lam
        heights += np.sin(k * (np.cos(theta) * X + np.sin(theta) * Y) + phase)
    peak = float(np.max(np.abs(heights)))
    scale = spec.bump_amplitude_m / peak if peak > 0.0 else 0.0
    return Terrain(float(x_min), float(y_min), float(g), heights * scale)
