"""Keypoints and descriptors of one grey image, detected where the depth image has data.

``gftt-brief`` (Shi-Tomasi corners + 32-byte BRIEF) is the default; ORB, SIFT, AKAZE, BRISK and
GFTT+ORB are the alternatives the thesis names as future work. Descriptor extractors drop
keypoints too close to the border; pixels are read back from the keypoints the extractor
returns, so that pixels and descriptors stay row-aligned (re-indexed) after that drop.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from vinenav.odometry.visual.options import FeatureType, VoOptions

Array = NDArray[np.float64]
_SUBPIX_STOP = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 10, 0.01)


@dataclass(frozen=True, eq=False)
class Features:
    """Keypoints of one image.

    Attributes:
        uv: (N, 2) keypoint pixels (column, row).
        descriptors: (N, D) uint8 (binary) or float32 (SIFT) descriptors, row-aligned with ``uv``.
        responses: (N,) detector responses (larger is stronger).
    """

    uv: Array
    descriptors: NDArray[Any]
    responses: Array

    def __len__(self) -> int:
        return int(self.uv.shape[0])


class FeatureExtractor:
    """Detects and describes keypoints with the chosen :class:`FeatureType`."""

    def __init__(self, options: VoOptions) -> None:
        self.kind = options.features
        n = options.max_features
        self._subpixel = options.subpixel_window_px > 0 and self.kind in (
            FeatureType.GFTT_BRIEF,
            FeatureType.GFTT_ORB,
        )
        self._subpix_win = (options.subpixel_window_px, options.subpixel_window_px)
        self._max = n
        gftt = cv2.GFTTDetector.create(n, options.gftt_quality, options.gftt_min_distance_px)
        self._detector: Any
        self._extractor: Any
        if self.kind is FeatureType.GFTT_BRIEF:
            self._detector = gftt
            self._extractor = cv2.xfeatures2d.BriefDescriptorExtractor.create(32)
        elif self.kind is FeatureType.GFTT_ORB:
            self._detector = gftt
            self._extractor = cv2.ORB.create(n)
        elif self.kind is FeatureType.ORB:
            self._detector = self._extractor = cv2.ORB.create(n)
        elif self.kind is FeatureType.SIFT:
            self._detector = self._extractor = cv2.SIFT.create(n)
        elif self.kind is FeatureType.AKAZE:
            self._detector = self._extractor = cv2.xfeatures2d.AKAZE.create()
        else:
            self._detector = self._extractor = cv2.xfeatures2d.BRISK.create()

    @property
    def norm_type(self) -> int:
        """The OpenCV norm of the descriptors (Hamming for binary, L2 for SIFT)."""
        return cv2.NORM_L2 if self.kind is FeatureType.SIFT else cv2.NORM_HAMMING

    @property
    def is_binary(self) -> bool:
        """Whether descriptors are bit strings compared by Hamming distance."""
        return self.kind is not FeatureType.SIFT

    def extract(self, gray: NDArray[np.uint8], mask: NDArray[np.uint8] | None) -> Features:
        """Keypoints of ``gray`` (H, W) inside ``mask`` (non-zero = allowed), strongest first."""
        keypoints = self._detector.detect(gray, mask)
        if len(keypoints) > self._max:
            keypoints = sorted(keypoints, key=lambda k: -k.response)[: self._max]
        if not keypoints:
            return _empty(self.is_binary)
        if self._subpixel:
            corners = np.array([kp.pt for kp in keypoints], dtype=np.float32).reshape(-1, 1, 2)
            refined = cv2.cornerSubPix(gray, corners, self._subpix_win, (-1, -1), _SUBPIX_STOP)
            for kp, pt in zip(keypoints, refined.reshape(-1, 2), strict=True):
                kp.pt = (float(pt[0]), float(pt[1]))
        described, descriptors = self._extractor.compute(gray, keypoints)
        if descriptors is None or not described:
            return _empty(self.is_binary)
        uv = np.array([kp.pt for kp in described], dtype=np.float64)
        responses = np.array([kp.response for kp in described], dtype=np.float64)
        return Features(uv, descriptors, responses)


def _empty(binary: bool) -> Features:
    dtype = np.uint8 if binary else np.float32
    return Features(np.zeros((0, 2)), np.zeros((0, 32), dtype=dtype), np.zeros(0))
