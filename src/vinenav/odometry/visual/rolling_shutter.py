"""Rolling-shutter readout estimated online from the tracked frames themselves.

A rolling shutter exposes image row ``v`` a fraction ``s = (v / H − ½) · ρ`` of a frame interval
away from the middle row; ``ρ`` is the readout (first to last row) as a fraction of the frame
interval, and :func:`.frame_points.unrolled` turns each keypoint's ray by ``exp(s ω)`` (``ω`` the
rotation vector of one frame interval) to the middle row's orientation. ``ρ`` is a property of the
sensor and rarely published, so it is estimated here, on any sequence, without ground truth:

1. Every tracked frame, after its pose refinement with the readout in use ``ρ₀``, linearises its
   robust reprojection residuals in the seven unknowns (pose, ``ρ``): ``∂r/∂ρ`` comes from
   ``∂ ray/∂ρ = a · ω × ray`` with ``a = v / H − ½``.
2. The pose is marginalised (Schur complement of the 7x7 Gauss-Newton system): the frame's
   information on ``ρ`` is ``I = H_ρρ − H_ρp H_pp⁻¹ H_pρ`` and its estimate
   ``ρ₀ − (g_ρ − H_ρp H_pp⁻¹ g_p) / I``.
3. The frames' estimates are pooled by information (a frame that barely turns says almost
   nothing), ``ρ̂ = Σ I_k ρ_k / Σ I_k``, clipped to [0, 1]; the next frame unrolls with ``ρ̂``.

The estimate starts from the configured readout (0 by default) and carries no tuned constant. On
the tests' rendered corridor (a global shutter) it ends at about 0.04, which is its resolution
there; on TUM fr1_rpy's Kinect it comes out at 0.01-0.05, indistinguishable from a global shutter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from vinenav.odometry.visual.bundle_adjustment import pose_linearisation
from vinenav.odometry.visual.frame_points import FramePoints

Array = NDArray[np.float64]
MIN_INFORMATION = 1e-12


def readout_derivative(data: FramePoints, R_step: Array) -> Array:
    """``∂ xy_norm / ∂ρ`` (N, 2) of the unrolled keypoints of ``data`` (unrolled with ``R_step``,
    one frame interval's rotation of the camera)."""
    omega = Rotation.from_matrix(R_step).as_rotvec()
    a = data.detected_uv[:, 1] / data.height - 0.5
    rays = np.column_stack((data.xy_norm, np.ones(len(data))))
    d_rays = a[:, None] * np.cross(omega[None, :], rays)
    return np.asarray(d_rays[:, :2] - data.xy_norm * d_rays[:, 2:3], dtype=np.float64)


def readout_evidence(
    T_cam_odom: Array,
    points_xyz: Array,
    xy_norm: Array,
    inv_depth: Array,
    d_xy_d_readout: Array,
    focal_px: float,
    *,
    baseline_m: float,
    huber_px: float,
) -> tuple[float, float]:
    """One frame's Gauss-Newton step on the readout with its pose marginalised, and the
    information of that step (1 / variance, in the units of the pixel residuals).

    ``T_cam_odom`` (4, 4) is the refined pose, ``points_xyz`` (N, 3) the matched map points
    (odometry frame, metres), ``xy_norm`` (N, 2) their unrolled observations, ``inv_depth`` (N,)
    the measured inverse depths (1/m, NaN where unknown) and ``d_xy_d_readout`` (N, 2) from
    :func:`readout_derivative`. Returns ``(step, information)``; information 0 when the frame
    does not constrain the readout.
    """
    J_pose, res, weights = pose_linearisation(
        T_cam_odom,
        points_xyz,
        xy_norm,
        inv_depth,
        focal_px,
        baseline_m=baseline_m,
        huber_px=huber_px,
    )
    n = points_xyz.shape[0]
    # The residual is f · (projection − observation): moving the observation by ∂xy/∂ρ.
    J_rho = np.zeros((n, 3))
    J_rho[:, :2] = -focal_px * d_xy_d_readout
    J = np.concatenate((J_pose, J_rho[:, :, None]), axis=2).reshape(-1, 7)
    Jw = J * weights.reshape(-1, 1)
    H = Jw.T @ J
    g = Jw.T @ res.reshape(-1)
    H_pp = H[:6, :6] + 1e-9 * np.eye(6)
    coupling = np.linalg.solve(H_pp, H[:6, 6])
    information = float(H[6, 6] - H[6, :6] @ coupling)
    if not np.isfinite(information) or information <= MIN_INFORMATION:
        return 0.0, 0.0
    reduced_gradient = float(g[6] - coupling @ g[:6])
    return -reduced_gradient / information, information


@dataclass
class ReadoutEstimator:
    """The pooled readout estimate ``ρ̂`` (fraction of the frame interval) and its information;
    ``initial`` is the readout used before any evidence."""

    initial: float = 0.0
    information_sum: float = 0.0
    weighted_sum: float = 0.0

    @property
    def readout(self) -> float:
        """The current estimate, clipped to [0, 1]; ``initial`` before any evidence."""
        if self.information_sum <= 0.0:
            return self.initial
        return float(np.clip(self.weighted_sum / self.information_sum, 0.0, 1.0))

    def add(self, readout_used: float, step: float, information: float) -> None:
        """Pool one frame's evidence: its estimate ``readout_used + step`` with ``information``."""
        if information <= 0.0 or not np.isfinite(step):
            return
        self.information_sum += information
        self.weighted_sum += information * (readout_used + step)
