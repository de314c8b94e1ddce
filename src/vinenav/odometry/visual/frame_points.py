"""The keypoints of one RGB-D frame with their depth, normalised rays and 3-D points.

Keypoints are detected where the depth lies in the usable range, take the depth of their nearest
pixel (by default smoothed over its 3x3 neighbourhood, never across a depth edge) and are
back-projected into the optical frame (metres). A rolling shutter is compensated by
:func:`unrolled`, which moves every keypoint's ray to the time of the middle row.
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
        if options.depth_noise_per_m2 > 0.0:
            z = _smoothed_depth(depth, rows, cols, z, options.depth_noise_per_m2)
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
    noise_per_m2: float,
) -> Array:
    """Depth of each keypoint (metres) as the mean of the valid depths of its 3x3 neighbourhood
    (inside the image) within 3 σ of their median ``m`` (σ = ``noise_per_m2 · m²``, the sensor's
    depth noise), so a depth edge keeps only the side most of the window is on (no side when the
    median falls between them: then ``z``). The median, not the keypoint's own noisy pixel,
    centres the window: a centre reading long would widen it and bias far depths short.
    Keypoints whose own pixel has no valid depth keep ``z`` (they are dropped later)."""
    h, w = depth.shape
    window = np.full((z.size, 9), np.nan)
    for k, (dr, dc) in enumerate((dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)):
        r, c = rows + dr, cols + dc
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        d = np.full(z.size, np.nan)
        d[inside] = depth[r[inside], c[inside]]
        window[:, k] = np.where(np.isfinite(d) & (d > 0.0), d, np.nan)
    own = np.isfinite(z) & (z > 0.0)
    if not np.any(own):
        return z
    sub = window[own]
    median = np.nanmedian(sub, axis=1)
    limit = 3.0 * noise_per_m2 * median**2
    near = np.abs(sub - median[:, None]) <= limit[:, None]  # NaN compares False
    count = np.count_nonzero(near, axis=1)
    mean = np.sum(np.where(near, sub, 0.0), axis=1) / np.maximum(count, 1)
    out = z.copy()
    # An even split of valid pixels across an edge has a median on neither side: keep z there.
    out[own] = np.where(count > 0, mean, z[own])
    return out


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
    if readout == 0.0 or len(data) == 0:
        return data
    omega = Rotation.from_matrix(R_step).as_rotvec()
    if not np.any(omega):
        return data
    s = (data.detected_uv[:, 1] / data.height - 0.5) * readout
    rays = np.column_stack((data.xy_norm, np.ones(data.xy_norm.shape[0])))
    turned = Rotation.from_rotvec(s[:, None] * omega[None, :]).apply(rays)
    xy = turned[:, :2] / turned[:, 2:3]
    f = data.features
    features = Features(camera.pixels_from_normalized(xy), f.descriptors, f.responses)
    points = np.column_stack((xy * data.depth_m[:, None], data.depth_m))
    return FramePoints(features, xy, data.depth_m, points, data.detected_uv, data.height)
