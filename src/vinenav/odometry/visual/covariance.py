"""The covariance of one frame-to-map registration, from its inlier residuals.

As RTAB-Map does for RGB-D registration: every inlier gives a map point expressed in the current
camera frame with the estimated pose (``a``) and the point the current depth image measures for
the same keypoint (``b``). The translational variance is a robust (median absolute deviation,
MAD) estimate of ``‖a − b‖``, the angular variance the same estimate of the angle between ``a``
and ``b`` seen from the camera centre; ``σ = 1.4826 · median``, so ``σ² = 2.1981 · median²``.
The result is the 6x6 covariance of ``x y z roll pitch yaw`` (m², rad²) of the camera pose; the
two isotropic blocks do not depend on the frame they are expressed in.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
MAD_TO_SIGMA_SQ = 1.4826**2
MIN_SAMPLES = 3


def registration_covariance(
    predicted_cam: Array, measured_cam: Array, min_variance: float, fallback_variance: float
) -> Array:
    """Diagonal 6x6 covariance from paired 3-D points (N, 3) in the current optical frame.

    Pairs whose measured point is not finite are ignored; with fewer than 3 usable pairs the
    ``fallback_variance`` is returned on every axis. Variances are floored at ``min_variance``.
    """
    usable = np.all(np.isfinite(measured_cam), axis=1) & np.all(np.isfinite(predicted_cam), axis=1)
    a, b = predicted_cam[usable], measured_cam[usable]
    if a.shape[0] < MIN_SAMPLES:
        return np.eye(6) * fallback_variance
    distances = np.linalg.norm(a - b, axis=1)
    norms = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    cosines = np.clip(np.einsum("ij,ij->i", a, b) / np.maximum(norms, 1e-12), -1.0, 1.0)
    angles = np.arccos(cosines)
    linear = max(MAD_TO_SIGMA_SQ * float(np.median(distances)) ** 2, min_variance)
    angular = max(MAD_TO_SIGMA_SQ * float(np.median(angles)) ** 2, min_variance)
    return np.diag([linear, linear, linear, angular, angular, angular])


def covariance_in_body(cov_cam: Array, R_body_cam: Array) -> Array:
    """The 6x6 pose covariance rotated from the camera frame into the body frame."""
    block = np.zeros((6, 6))
    block[:3, :3] = R_body_cam
    block[3:, 3:] = R_body_cam
    return np.asarray(block @ cov_cam @ block.T, dtype=np.float64)
