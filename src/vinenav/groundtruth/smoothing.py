"""Optional smoothing of the landmark poses with odometry: an extended Rauch-Tung-Striebel pass.

State ``x = (x, y, ψ)`` of ``base_link`` in the map frame with covariance ``P``. Between two
scans that have a landmark pose, the odometry's relative motion ``u = (Δx, Δy, Δψ)`` (in the body
frame at the first scan, covariance ``Q``) predicts ``x̄ = x ⊕ u``, ``P̄ = F P Fᵀ + G Q Gᵀ`` with
``F = ∂(x ⊕ u)/∂x`` and ``G = ∂(x ⊕ u)/∂u``; each landmark pose ``z`` (covariance ``R``) corrects
it with ``H = I`` (``K = P̄ (P̄ + R)⁻¹``). The backward pass ``C = P Fᵀ P̄⁻¹``,
``x_s = x + C (x_s⁺ − x̄⁺)``, ``P_s = P + C (P_s⁺ − P̄⁺) Cᵀ`` gives every pose the information of
the whole run. Poses are produced only at scans that had a landmark pose: odometry bridges gaps in
the filter but never fills them in the output.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def _wrap(angle: Array | float) -> Array:
    return np.asarray((np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi)


def compose(pose: Array, motion: Array) -> Array:
    """``pose ⊕ motion``: a body-frame motion ``(Δx, Δy, Δψ)`` applied to ``(x, y, ψ)``."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.array(
        [
            pose[0] + c * motion[0] - s * motion[1],
            pose[1] + s * motion[0] + c * motion[1],
            float(_wrap(pose[2] + motion[2])),
        ]
    )


def relative_motion(pose_a: Array, pose_b: Array) -> Array:
    """The body-frame motion ``u`` with ``pose_a ⊕ u = pose_b``."""
    c, s = np.cos(pose_a[2]), np.sin(pose_a[2])
    dx, dy = pose_b[0] - pose_a[0], pose_b[1] - pose_a[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, float(_wrap(pose_b[2] - pose_a[2]))])


def smooth_poses(
    poses: Array, covs: Array, motions: Array, motion_covs: Array
) -> tuple[Array, Array]:
    """Smooth N landmark poses with the N−1 odometry motions between them.

    Args:
        poses: (N, 3) landmark poses ``x, y, ψ`` (m, m, rad), in time order.
        covs: (N, 3, 3) their covariances.
        motions: (N−1, 3) odometry motion from pose k to pose k+1, body frame at k.
        motion_covs: (N−1, 3, 3) their covariances.

    Returns:
        Smoothed poses (N, 3) and covariances (N, 3, 3).
    """
    n = poses.shape[0]
    filtered = np.zeros((n, 3))
    filtered_covs = np.zeros((n, 3, 3))
    predicted = np.zeros((n, 3))
    predicted_covs = np.zeros((n, 3, 3))
    jacobians = np.zeros((n, 3, 3))
    x, p = poses[0].copy(), covs[0].copy()
    filtered[0], filtered_covs[0] = x, p
    for k in range(1, n):
        u = motions[k - 1]
        c, s = np.cos(x[2]), np.sin(x[2])
        f = np.array([[1.0, 0.0, -s * u[0] - c * u[1]], [0.0, 1.0, c * u[0] - s * u[1]], [0, 0, 1]])
        g = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        x_bar = compose(x, u)
        p_bar = f @ p @ f.T + g @ motion_covs[k - 1] @ g.T
        innovation = poses[k] - x_bar
        innovation[2] = float(_wrap(innovation[2]))
        gain = p_bar @ np.linalg.inv(p_bar + covs[k])
        x = x_bar + gain @ innovation
        x[2] = float(_wrap(x[2]))
        p = (np.eye(3) - gain) @ p_bar
        p = 0.5 * (p + p.T)
        predicted[k], predicted_covs[k], jacobians[k] = x_bar, p_bar, f
        filtered[k], filtered_covs[k] = x, p
    smoothed, smoothed_covs = filtered.copy(), filtered_covs.copy()
    for k in range(n - 2, -1, -1):
        gain = filtered_covs[k] @ jacobians[k + 1].T @ np.linalg.inv(predicted_covs[k + 1])
        step = smoothed[k + 1] - predicted[k + 1]
        step[2] = float(_wrap(step[2]))
        smoothed[k] = filtered[k] + gain @ step
        smoothed[k, 2] = float(_wrap(smoothed[k, 2]))
        smoothed_covs[k] = (
            filtered_covs[k] + gain @ (smoothed_covs[k + 1] - predicted_covs[k + 1]) @ gain.T
        )
    return smoothed, smoothed_covs


def odometry_motions(
    stamps_s: Array,
    odom_stamps_s: Array,
    odom_poses: Array,
    sigma_m_per_sqrt_m: float,
    yaw_sigma_rad_per_sqrt_m: float,
) -> tuple[Array, Array]:
    """Odometry motions between consecutive ``stamps_s`` and their covariances.

    Args:
        stamps_s: (N,) stamps of the landmark poses, seconds.
        odom_stamps_s: (M,) increasing odometry stamps, seconds (they must span ``stamps_s``).
        odom_poses: (M, 3) odometry poses ``x, y, ψ`` in its own frame (``odom``).
        sigma_m_per_sqrt_m: position error per √metre travelled (slip, white), m/√m.
        yaw_sigma_rad_per_sqrt_m: heading error per √(metre travelled + radian turned).

    Returns:
        Motions (N−1, 3) in the body frame at each earlier stamp, covariances (N−1, 3, 3)
        (with a floor of 1 mm and 0.001 rad so that a standstill is not taken as certain).
    """
    yaw = np.unwrap(odom_poses[:, 2])
    at = np.column_stack(
        [np.interp(stamps_s, odom_stamps_s, values) for values in (*odom_poses[:, :2].T, yaw)]
    )
    motions = np.array([relative_motion(at[k], at[k + 1]) for k in range(len(at) - 1)])
    distance = np.linalg.norm(motions[:, :2], axis=1)
    turned = np.abs(motions[:, 2])
    covs = np.zeros((len(motions), 3, 3))
    covs[:, 0, 0] = covs[:, 1, 1] = sigma_m_per_sqrt_m**2 * distance + 1e-3**2
    covs[:, 2, 2] = yaw_sigma_rad_per_sqrt_m**2 * (distance + turned) + 1e-3**2
    return motions, covs
