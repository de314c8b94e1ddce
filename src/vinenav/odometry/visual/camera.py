"""The pinhole camera of an RGB-D stream: intrinsics, plumb-bob distortion, (un)projection.

Points are in the camera's optical frame (z forward, x right, y down), metres; pixels are
``(u, v)`` with ``u`` along the image columns. "Normalised" coordinates are the undistorted
``(x / z, y / z)`` of a point.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.types import CameraInfoSample

Array = NDArray[np.float64]
PLUMB_BOB_TERMS = 5


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics in pixels and plumb-bob distortion ``k1 k2 t1 t2 k3`` (all zero: rectified)."""

    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not (self.fx > 0.0 and self.fy > 0.0) or not np.isfinite([self.cx, self.cy]).all():
            raise InputError(
                f"camera intrinsics fx={self.fx} fy={self.fy} cx={self.cx} cy={self.cy} are "
                "not usable (focal lengths must be positive)",
                field="camera",
            )
        if len(self.distortion) > PLUMB_BOB_TERMS:
            raise InputError(
                f"{len(self.distortion)} distortion terms given, plumb_bob has at most 5",
                field="distortion",
            )

    @classmethod
    def from_camera_info(cls, info: CameraInfoSample) -> PinholeCamera:
        """The camera of a ``sensor_msgs/CameraInfo`` (``plumb_bob`` or no distortion)."""
        k = np.asarray(info.K, dtype=np.float64).reshape(3, 3)
        d = tuple(float(x) for x in np.asarray(info.D, dtype=np.float64).ravel())
        if d and info.distortion_model not in ("plumb_bob", "rational_polynomial", ""):
            raise InputError(
                f"distortion model '{info.distortion_model}' is not supported (plumb_bob only)",
                field="camera_info.distortion_model",
            )
        return cls(float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]), d[:5])

    @property
    def K(self) -> Array:  # noqa: N802 (the camera matrix's textbook name)
        """(3, 3) camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist_coeffs(self) -> Array:
        """(5,) plumb-bob coefficients for OpenCV (zeros when rectified)."""
        out = np.zeros(PLUMB_BOB_TERMS)
        out[: len(self.distortion)] = self.distortion
        return out

    @property
    def is_distorted(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return any(c != 0.0 for c in self.distortion)

    @property
    def focal_px(self) -> float:
        """Mean focal length, pixels (scales normalised residuals to pixels)."""
        return 0.5 * (self.fx + self.fy)

    def normalized_from_pixels(self, uv: Array) -> Array:
        """Undistorted normalised coordinates (N, 2) of pixels (N, 2)."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        if not self.is_distorted:
            return np.column_stack(((uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy))
        out = cv2.undistortPoints(uv.reshape(-1, 1, 2), self.K, self.dist_coeffs)
        return np.asarray(out.reshape(-1, 2), dtype=np.float64)

    def pixels_from_normalized(self, xy: Array) -> Array:
        """Pixels (N, 2) of undistorted normalised coordinates (N, 2), distortion applied."""
        x, y = xy[:, 0], xy[:, 1]
        if self.is_distorted:
            k1, k2, t1, t2, k3 = self.dist_coeffs
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            xd = x * radial + 2.0 * t1 * x * y + t2 * (r2 + 2.0 * x * x)
            yd = y * radial + t1 * (r2 + 2.0 * y * y) + 2.0 * t2 * x * y
            x, y = xd, yd
        return np.column_stack((self.fx * x + self.cx, self.fy * y + self.cy))

    def project(self, points_cam: Array) -> tuple[Array, NDArray[np.bool_]]:
        """Pixels (N, 2) of points (N, 3) in the optical frame, and which lie in front (z > 0)."""
        z = points_cam[:, 2]
        front = z > 1e-6
        safe_z = np.where(front, z, 1.0)
        xy = points_cam[:, :2] / safe_z[:, None]
        return self.pixels_from_normalized(xy), front
