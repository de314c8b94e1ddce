"""Keypoint depths: the 3x3 smoothing averages noise away but never across a depth edge."""

from __future__ import annotations

import numpy as np

from vinenav.odometry.visual.camera import PinholeCamera
from vinenav.odometry.visual.features import FeatureExtractor
from vinenav.odometry.visual.frame_points import frame_points
from vinenav.odometry.visual.inputs import RgbdFrame
from vinenav.odometry.visual.options import VoOptions

CAMERA = PinholeCamera(525.0, 525.0, 319.5, 239.5)


def _frame(depth: np.ndarray) -> RgbdFrame:
    rng = np.random.default_rng(3)
    gray = (rng.random(depth.shape) * 255).astype(np.uint8)  # corners everywhere
    return RgbdFrame(0.0, gray, depth.astype(np.float32))


def test_smoothing_reduces_depth_noise_threefold_on_a_plane():
    rng = np.random.default_rng(0)
    depth = 2.0 + rng.normal(0.0, 0.01, (480, 640))
    frame = _frame(depth)
    raw = frame_points(
        frame, FeatureExtractor(VoOptions()), CAMERA, VoOptions(depth_smoothing_ratio=0)
    )
    smooth = frame_points(frame, FeatureExtractor(VoOptions()), CAMERA, VoOptions())
    assert len(raw) == len(smooth) > 500
    ratio = np.std(raw.depth_m - 2.0) / np.std(smooth.depth_m - 2.0)
    assert 2.6 < ratio < 3.2  # nine samples: sqrt(9) = 3
    np.testing.assert_allclose(smooth.points_cam[:, 2], smooth.depth_m)


def test_smoothing_keeps_each_side_of_a_depth_edge():
    depth = np.full((480, 640), 1.0)
    depth[:, 320:] = 3.0
    smooth = frame_points(_frame(depth), FeatureExtractor(VoOptions()), CAMERA, VoOptions())
    near_edge = np.abs(smooth.detected_uv[:, 0] - 319.5) < 2.0
    assert np.count_nonzero(near_edge) >= 3
    assert set(np.round(smooth.depth_m, 9)) <= {1.0, 3.0}
