"""Feature extraction: every type, detection mask, and rows re-aligned after border drops."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tests.odometry.visual.scene import Corridor, drive_poses, texture
from vinenav.odometry.visual.features import FeatureExtractor
from vinenav.odometry.visual.options import FeatureType, VoOptions


@pytest.fixture(scope="module")
def frame():
    stamps, poses = drive_poses(1)
    return Corridor(texture()).render(poses[0], float(stamps[0]))


@pytest.mark.parametrize("kind", list(FeatureType))
def test_every_feature_type_respects_the_mask(kind, frame):
    extractor = FeatureExtractor(VoOptions(features=kind, max_features=500))
    mask = ((frame.depth_m > 0.1) & (frame.depth_m < 4.0)).astype(np.uint8) * 255
    feats = extractor.extract(frame.gray, mask)
    assert 20 <= len(feats) <= 500
    assert feats.descriptors.shape[0] == len(feats) == feats.responses.shape[0]
    cols = np.clip(np.rint(feats.uv[:, 0]).astype(int), 0, mask.shape[1] - 1)
    rows = np.clip(np.rint(feats.uv[:, 1]).astype(int), 0, mask.shape[0] - 1)
    assert np.mean(mask[rows, cols] > 0) > 0.97  # sub-pixel centres may round onto the edge
    assert feats.descriptors.dtype == (np.float32 if kind is FeatureType.SIFT else np.uint8)


def test_brief_rows_stay_aligned_after_border_points_are_dropped(frame):
    extractor = FeatureExtractor(VoOptions(max_features=800))
    feats = extractor.extract(frame.gray, None)
    detected = cv2.GFTTDetector.create(800, 0.001, 7.0).detect(frame.gray, None)
    assert len(feats) < len(detected)  # BRIEF dropped the border points
    assert feats.uv[:, 0].min() >= 20 and feats.uv[:, 1].min() >= 20
    brief = cv2.xfeatures2d.BriefDescriptorExtractor.create(32)
    for i in (0, len(feats) // 2, len(feats) - 1):
        one = [cv2.KeyPoint(float(feats.uv[i, 0]), float(feats.uv[i, 1]), 3.0)]
        _, single = brief.compute(frame.gray, one)
        np.testing.assert_array_equal(single[0], feats.descriptors[i])
