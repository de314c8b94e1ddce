"""RealSense D435i-like RGB-D camera rendered with PyBullet's CPU renderer (ER_TINY_RENDERER).

Pinhole intrinsics ``fx = fy = focal_px_at_480 · height / 480``, principal point at the image
centre (OpenCV convention: pixel centres at integers); the OpenGL projection matrix is built from
them so that a point of the optical frame (z forward, x right, y down) lands on
``u = fx x / z + cx``, ``v = fy y / z + cy``. The depth buffer is converted to metric z and
measured as the D435's registered depth: σ = ``depth_noise_per_m2 · z²``, zero outside
[``depth_min_m``, ``depth_max_m``], ``16UC1`` millimetres. Colour is ``rgb8``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vinenav.recording import FRAMES
from vinenav.sim.bullet import pybullet
from vinenav.sim.scenario import Camera
from vinenav.types import CameraInfoSample

Array = NDArray[np.float64]
NEAR_PLANE_M = 0.05
# optical frame (z forward, y down) -> OpenGL eye frame (-z forward, y up)
GL_FROM_OPTICAL = np.diag([1.0, -1.0, -1.0, 1.0])
LIGHT_DIRECTION = (0.4, 0.3, 1.0)


class CameraModel:
    """Renders colour and depth from an optical-frame pose in a PyBullet world."""

    def __init__(self, spec: Camera, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng
        self.width, self.height = spec.width, spec.height
        f = spec.focal_px_at_480 * spec.height / 480.0
        self.K = np.array(
            [[f, 0.0, (self.width - 1) / 2.0], [0.0, f, (self.height - 1) / 2.0], [0.0, 0.0, 1.0]]
        )
        self.near, self.far = NEAR_PLANE_M, spec.far_plane_m
        self.projection = self._projection()

    def _projection(self) -> list[float]:
        """Column-major OpenGL projection matrix of the intrinsics."""
        w, h, n, f = self.width, self.height, self.near, self.far
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        P = np.zeros((4, 4))
        P[0, 0] = 2.0 * fx / w
        P[0, 2] = 1.0 - 2.0 * (cx + 0.5) / w
        P[1, 1] = 2.0 * fy / h
        P[1, 2] = 2.0 * (cy + 0.5) / h - 1.0
        P[2, 2] = -(f + n) / (f - n)
        P[2, 3] = -2.0 * f * n / (f - n)
        P[3, 2] = -1.0
        return [float(v) for v in P.T.ravel()]

    def info(self, stamp_s: float) -> CameraInfoSample:
        """The ``CameraInfo`` of the colour (and registered depth) stream."""
        return CameraInfoSample(
            stamp_s, FRAMES.camera_optical, self.width, self.height, self.K.copy(), np.zeros(5)
        )

    def render(self, client: int, T_map_optical: Array) -> tuple[NDArray[np.uint8], Array]:
        """Colour (H, W, 3) uint8 and true depth z (H, W) in metres (``inf`` where nothing)."""
        view = GL_FROM_OPTICAL @ np.linalg.inv(T_map_optical)
        _, _, rgba, depth_buffer, _ = pybullet.getCameraImage(
            self.width,
            self.height,
            viewMatrix=[float(v) for v in view.T.ravel()],
            projectionMatrix=self.projection,
            renderer=pybullet.ER_TINY_RENDERER,
            lightDirection=LIGHT_DIRECTION,
            shadow=0,
            flags=pybullet.ER_NO_SEGMENTATION_MASK,
            physicsClientId=client,
        )
        rgb = np.ascontiguousarray(
            np.reshape(np.asarray(rgba, dtype=np.uint8), (self.height, self.width, 4))[..., :3]
        )
        d = np.reshape(np.asarray(depth_buffer, dtype=np.float64), (self.height, self.width))
        n, f = self.near, self.far
        z = f * n / (f - (f - n) * d)
        return rgb, np.where(d >= 1.0 - 1e-7, np.inf, z)

    def measure_depth(self, z_m: NDArray[np.floating[Any]]) -> NDArray[np.uint16]:
        """Registered depth as the D435 reports it: noisy, clipped to its range, in mm."""
        spec = self.spec
        finite = np.where(np.isfinite(z_m), z_m, 0.0)
        sigma = spec.depth_noise_per_m2 * finite**2
        noisy = finite + sigma * self.rng.standard_normal(z_m.shape)
        valid = np.isfinite(z_m) & (noisy >= spec.depth_min_m) & (noisy <= spec.depth_max_m)
        mm = np.where(valid, np.rint(noisy * 1000.0), 0.0)
        return mm.astype(np.uint16)
