"""Tracker results as the body's ``nav_msgs/Odometry``, one frame at a time.

The tracker estimates ``T_odom_cam`` of the camera's optical frame (the odometry frame is the
first camera pose). The output is the body's motion through the mounting transform
``T_base_cam``: ``T_odom_base[k] = T_base_cam · T_odom_cam[k] · T_base_cam⁻¹``, so that ``odom``
coincides with the first ``base_link`` pose (REP-105). ``vinenav vo`` converts a whole run and
``vinenav node`` each result as its worker returns it: both through :class:`BodyOdometry`, so the
live and offline outputs are the same numbers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from vinenav import geometry
from vinenav.odometry.visual.covariance import covariance_in_body
from vinenav.odometry.visual.options import VoOptions
from vinenav.odometry.visual.tracker import TrackResult
from vinenav.types import OdometrySample

Array = NDArray[np.float64]


class BodyOdometry:
    """Converts tracker results, in stream order, to base_link odometry.

    Each sample holds the pose and its covariance (base frame) and the twist between consecutive
    results (m/s, rad/s in base_link) with the covariance of the frame's registration to the map
    it shares with the previous frame, ``Σ_motion / dt²`` (the map's own error is common to both
    frames and cancels in their difference). The first result has no twist: zero with
    ``unknown_variance`` on every axis.

    Args:
        T_base_cam: (4, 4) mount of the camera's optical frame on the body.
        odom_frame, base_frame: frame ids of the output.
        unknown_variance: variance of a twist that is not known (m²/s², rad²/s²).
    """

    def __init__(
        self,
        T_base_cam: Array,
        odom_frame: str,
        base_frame: str,
        unknown_variance: float = VoOptions().lost_variance,
    ) -> None:
        self.T_base_cam = np.asarray(T_base_cam, dtype=np.float64).copy()
        self._T_cam_base = geometry.inverse_poses(self.T_base_cam)
        self.odom_frame = odom_frame
        self.base_frame = base_frame
        self.unknown_variance = unknown_variance
        self._previous: tuple[float, Array] | None = None

    def convert(self, result: TrackResult) -> OdometrySample:
        """The odometry of the next result (a new sample)."""
        R_base_cam = self.T_base_cam[:3, :3]
        T = self.T_base_cam @ result.T_odom_cam @ self._T_cam_base
        cov = covariance_in_body(result.covariance, R_base_cam)
        lin, ang = np.zeros(3), np.zeros(3)
        twist_cov = np.eye(6) * self.unknown_variance
        previous = self._previous
        if previous is not None and result.stamp_s > previous[0]:
            dt = result.stamp_s - previous[0]
            rel = geometry.inverse_poses(previous[1]) @ T
            lin = rel[:3, 3] / dt
            ang = Rotation.from_matrix(rel[:3, :3]).as_rotvec() / dt
            twist_cov = covariance_in_body(result.motion_covariance, R_base_cam) / (dt * dt)
        quat = geometry.quats_xyzw_from_matrices(T[None, :3, :3])[0]
        self._previous = (result.stamp_s, T)
        return OdometrySample(
            result.stamp_s,
            self.odom_frame,
            self.base_frame,
            T[:3, 3].copy(),
            quat,
            cov,
            lin,
            ang,
            twist_cov,
        )
