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


def motion_covariance(J_pose: Array, res: Array, weights: Array, fallback_variance: float) -> Array:
    """Covariance (6, 6) of ``x y z roll pitch yaw`` (m², rad²) of a frame's motion relative to
    the map, in its optical frame, from the linearised motion-only problem at its solution.

    ``J_pose`` (N, 3, 6), ``res`` (N, 3) pixels and ``weights`` (N, 3) are those of
    :func:`.bundle_adjustment.pose_linearisation` (Jacobian columns: rotation, then
    translation, of the left perturbation of ``T_cam_odom``). This is ``σ̂² (JᵀWJ)⁻¹`` with
    ``σ̂²`` the weighted mean square residual over the degrees of freedom (the residuals' own
    scale, not an assumed pixel noise). The left perturbation ``(δθ, δt)`` of ``T_cam_odom`` moves
    the camera by ``(−δθ, −δt)`` in its own frame, so the covariance is the same up to the order
    of its blocks. Rows without a measured depth carry zero Jacobian and residual in their third
    component and count for nothing. With fewer than 4 observations, or a singular system,
    ``fallback_variance`` is returned on every axis.
    """
    used = np.any(J_pose != 0.0, axis=2)
    n_rows = int(np.count_nonzero(used))
    if J_pose.shape[0] < 4 or n_rows <= 6:
        return np.eye(6) * fallback_variance
    J = J_pose.reshape(-1, 6)
    w = weights.reshape(-1)
    r = res.reshape(-1)
    H = (J * w[:, None]).T @ J
    sigma_sq = float(np.sum(w * r * r)) / (n_rows - 6)
    try:
        cov_rot_first = sigma_sq * np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return np.eye(6) * fallback_variance
    order = [3, 4, 5, 0, 1, 2]
    return np.asarray(cov_rot_first[np.ix_(order, order)], dtype=np.float64)
