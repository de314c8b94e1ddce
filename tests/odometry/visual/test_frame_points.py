"""Keypoint depths: the 3x3 smoothing averages noise away but never across a depth edge, and
ignores pixels without depth."""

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
        frame, FeatureExtractor(VoOptions()), CAMERA, VoOptions(depth_noise_per_m2=0)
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
    touching = np.isin(np.rint(smooth.detected_uv[:, 0]), (319, 320))  # windows span the edge
    assert np.count_nonzero(touching) >= 3
    assert set(np.round(smooth.depth_m, 9)) <= {1.0, 3.0}


def test_smoothing_ignores_missing_depth_and_the_image_border():
    depth = np.full((480, 640), 2.0)
    depth[::2, ::2] = 0.0  # a quarter of the pixels without data
    depth[:, :1] = 2.04  # the first column reads 4 cm long (within 3 sigma of 2 m)
    smooth = frame_points(_frame(depth), FeatureExtractor(VoOptions()), CAMERA, VoOptions())
    assert len(smooth) > 100 and np.all(np.isfinite(smooth.depth_m))
    inner = np.rint(smooth.detected_uv[:, 0]) >= 2
    np.testing.assert_allclose(smooth.depth_m[inner], 2.0)
