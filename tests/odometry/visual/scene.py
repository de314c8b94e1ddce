"""A synthetic RGB-D corridor for the visual-odometry tests: textured floor and side walls.

The scene is expressed in the first camera's optical frame (z forward, x right, y down): a floor
at ``y = +0.8 m``, walls at ``x = ±1.25 m`` (a vine row's spacing) and a far wall at ``z = 30 m``,
each painted with a seeded blurred-noise texture. Frames are rendered exactly (ray-plane
intersection and bilinear texture lookup), so depth is noise-free and the true poses are known.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from vinenav.odometry.visual.camera import PinholeCamera
from vinenav.odometry.visual.inputs import RgbdFrame

Array = NDArray[np.float64]
WIDTH, HEIGHT = 320, 240
CAMERA = PinholeCamera(260.0, 260.0, 159.5, 119.5)
TEXELS_PER_M = 100.0
# (normal axis, plane offset, the two in-plane axes used as texture coordinates)
PLANES = ((1, 0.8, (0, 2)), (0, -1.25, (2, 1)), (0, 1.25, (2, 1)), (2, 30.0, (0, 1)))


def texture(seed: int = 7, size: int = 1024) -> NDArray[np.uint8]:
    """A seeded blurred-noise texture with corners at many scales."""
    rng = np.random.default_rng(seed)
    coarse = cv2.GaussianBlur(rng.random((size, size)).astype(np.float32), (0, 0), 6.0)
    fine = cv2.GaussianBlur(rng.random((size, size)).astype(np.float32), (0, 0), 2.5)
    img = 0.7 * (coarse - coarse.mean()) / coarse.std() + 0.3 * (fine - fine.mean()) / fine.std()
    img = (img - img.min()) / (img.max() - img.min())
    return (img * 255.0).astype(np.uint8)


@dataclass(frozen=True)
class Corridor:
    """Renders the corridor seen by :data:`CAMERA` from poses ``T_world_cam``."""

    tex: NDArray[np.uint8]

    def render(self, T_world_cam: Array, stamp_s: float) -> RgbdFrame:
        """The exact grey and depth images (metres) of the camera at ``T_world_cam``."""
        u, v = np.meshgrid(np.arange(WIDTH, dtype=np.float64), np.arange(HEIGHT, dtype=np.float64))
        rays_cam = np.stack(
            ((u - CAMERA.cx) / CAMERA.fx, (v - CAMERA.cy) / CAMERA.fy, np.ones_like(u)), axis=-1
        )
        R, c = T_world_cam[:3, :3], T_world_cam[:3, 3]
        dirs = rays_cam @ R.T
        best_t = np.full(u.shape, np.inf)
        tex_uv = np.zeros((*u.shape, 2))
        for axis, offset, (a, b) in PLANES:
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (offset - c[axis]) / dirs[..., axis]
            hit = np.isfinite(t) & (t > 0.05) & (t < best_t)
            points = c + t[..., None] * dirs
            best_t = np.where(hit, t, best_t)
            coords = np.stack((points[..., a], points[..., b]), axis=-1) * TEXELS_PER_M
            shift = 97.0 * (axis + 1) + offset * 13.0
            tex_uv = np.where(hit[..., None], coords + shift, tex_uv)
        size = self.tex.shape[0]
        map_uv = np.mod(tex_uv, size - 1).astype(np.float32)
        gray = cv2.remap(
            self.tex, map_uv[..., 0], map_uv[..., 1], cv2.INTER_LINEAR, cv2.BORDER_WRAP
        )
        depth = np.where(np.isfinite(best_t), best_t, 0.0).astype(np.float32)
        return RgbdFrame(stamp_s, np.asarray(gray, dtype=np.uint8), depth)


def drive_poses(n: int, rate_hz: float = 15.0, speed_m_s: float = 0.6) -> tuple[Array, Array]:
    """Stamps (s) and poses ``T_world_cam`` (n, 4, 4) of a camera driving down the corridor
    with a gentle weave in heading (yaw about the optical y axis) and a small bounce."""
    stamps = 100.0 + np.arange(n) / rate_hz
    t = stamps - stamps[0]
    poses = np.tile(np.eye(4), (n, 1, 1))
    yaw = 0.12 * np.sin(2.0 * np.pi * t / 4.0)
    poses[:, :3, :3] = Rotation.from_euler("y", yaw[:, None]).as_matrix()
    poses[:, 0, 3] = 0.15 * np.sin(2.0 * np.pi * t / 6.0)
    poses[:, 1, 3] = 0.01 * np.sin(2.0 * np.pi * t)
    poses[:, 2, 3] = speed_m_s * t
    return stamps, poses
