"""The keypoints of one RGB-D frame with their depth, normalised rays and 3-D points.

Keypoints are detected where the depth lies in the usable range, looked up in the depth image at
their nearest pixel, and back-projected into the optical frame (metres). A rolling shutter is
compensated by :func:`unrolled`, which moves every keypoint's ray to the time of the middle row.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from vinenav.odometry.visual.camera import PinholeCamera
from vinenav.odometry.visual.features import FeatureExtractor, Features
from vinenav.odometry.visual.inputs import RgbdFrame
from vinenav.odometry.visual.options import VoOptions

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class FramePoints:
    """Keypoints of a frame that have a depth.

    Attributes:
        features: the keypoints (pixels as used for matching) and descriptors.
        xy_norm: (N, 2) undistorted normalised coordinates of the keypoints.
        depth_m: (N,) their depth, metres.
        points_cam: (N, 3) their 3-D points in the optical frame, metres.
        detected_uv: (N, 2) the pixels where they were detected (before any unrolling).
        height: image height, pixels.
    """

    features: Features
    xy_norm: Array
    depth_m: Array
    points_cam: Array
    detected_uv: Array
    height: int

    def __len__(self) -> int:
        return len(self.features)


def frame_points(
    frame: RgbdFrame, extractor: FeatureExtractor, camera: PinholeCamera, options: VoOptions
) -> FramePoints:
    """Detect keypoints where the depth is in ``[min_depth_m, max_depth_m]`` and lift them."""
    depth = frame.depth_m
    valid = (depth > options.min_depth_m) & (depth < options.max_depth_m)
    features = extractor.extract(frame.gray, valid.astype(np.uint8) * 255)
    z = np.zeros(0)
    if len(features):
        h, w = depth.shape
        cols = np.clip(np.rint(features.uv[:, 0]).astype(np.intp), 0, w - 1)
        rows = np.clip(np.rint(features.uv[:, 1]).astype(np.intp), 0, h - 1)
        z = depth[rows, cols].astype(np.float64)
        if options.depth_smoothing_ratio > 0.0:
            z = _smoothed_depth(depth, rows, cols, z, options.depth_smoothing_ratio)
        good = (z > options.min_depth_m) & (z < options.max_depth_m)
        features = Features(features.uv[good], features.descriptors[good], features.responses[good])
        z = z[good]
    xy = camera.normalized_from_pixels(features.uv)
    points = np.column_stack((xy * z[:, None], z)) if z.size else np.zeros((0, 3))
    return FramePoints(features, xy, z, points, features.uv, int(depth.shape[0]))


def _smoothed_depth(
    depth: NDArray[np.float32],
    rows: NDArray[np.intp],
    cols: NDArray[np.intp],
    z: Array,
    ratio: float,
) -> Array:
    """Mean of the 3x3 depths around each keypoint that lie within ``ratio · z`` of its own depth
    ``z`` (a depth edge keeps only its own side), metres."""
    h, w = depth.shape
    total, count = np.zeros(z.size), np.zeros(z.size)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            r = np.clip(rows + dr, 0, h - 1)
            c = np.clip(cols + dc, 0, w - 1)
            d = depth[r, c].astype(np.float64)
            near = np.isfinite(d) & (np.abs(d - z) <= ratio * z)
            total += np.where(near, d, 0.0)
            count += near
    return np.where(count > 0, total / np.maximum(count, 1.0), z)


def unrolled(
    data: FramePoints, camera: PinholeCamera, readout: float, R_step: Array
) -> FramePoints:
    """The keypoints moved to the camera orientation of the middle image row (a new object).

    A rolling shutter exposes row ``v`` a fraction ``s = (v / H − ½) · readout`` of a frame
    interval away from the middle row, when the camera had turned by ``s · ω`` (``ω`` the
    rotation vector of ``R_step``, one frame interval's rotation), so the ray seen there is
    ``exp(s ω) · ray`` in the middle row's camera; rotation dominates the effect, translation is
    neglected. With a global shutter (``readout`` 0) ``data`` itself is returned.
    """
    omega = Rotation.from_matrix(R_step).as_rotvec()
    if readout == 0.0 or len(data) == 0 or not np.any(omega):
        return data
    s = (data.detected_uv[:, 1] / data.height - 0.5) * readout
    rays = np.column_stack((data.xy_norm, np.ones(data.xy_norm.shape[0])))
    turned = Rotation.from_rotvec(s[:, None] * omega[None, :]).apply(rays)
    xy = turned[:, :2] / turned[:, 2:3]
    f = data.features
    features = Features(camera.pixels_from_normalized(xy), f.descriptors, f.responses)
    points = np.column_stack((xy * data.depth_m[:, None], data.depth_m))
    return FramePoints(features, xy, data.depth_m, points, data.detected_uv, data.height)
