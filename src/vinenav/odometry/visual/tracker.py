"""Frame-to-map RGB-D odometry (RTAB-Map's F2M): predict → guided match → PnP RANSAC → refine →
keyframe + local bundle adjustment → covariance.

Per frame ``k`` with camera pose ``T_odom_cam[k]`` (odometry frame = the first camera pose):

1. Detect keypoints where the depth is valid and look up their depth (metres).
2. Predict ``T̂_k = T_{k-1} · (T_{k-2}⁻¹ T_{k-1})`` (constant velocity, the motion scaled to the
   frame's own interval) and project the map points.
3. Match them to the keypoints inside a window around each prediction (NNDR test).
4. ``solvePnPRansac`` (EPnP hypotheses) on the 3-D map points ↔ undistorted keypoints,
   ``solvePnPRefineLM`` on its inliers, every match the refined pose reprojects within the
   threshold taken as an inlier, ``solvePnPRefineLM`` again and a motion-only refinement that
   adds the current depth as disparity residuals and a Gaussian prior about the
   constant-velocity prediction (:func:`.bundle_adjustment.refine_pose`; the prior's deviations,
   ``a · dt²``, are scaled by the frame's robust pixel noise so that they keep their weight
   against the reprojection residuals). The map is then matched again in a narrow window
   (``rematch_window_px``) around its projections with that pose, and the refinement repeated
   on the inliers of this search when they are more.
   With a rolling shutter
   (``rolling_shutter_readout``) the keypoints are first moved to the middle row's time with the
   predicted rotation, then again with the estimated one, and the pose refined once more; with
   ``estimate_readout`` the frame then adds its evidence on the readout to the pooled estimate
   the next frame uses (:mod:`.rolling_shutter`).
5. When inliers / keypoints fall below the keyframe ratio, the frame becomes a keyframe: its
   unmatched keypoints with depth join the map and the window of keyframes is bundle-adjusted
   (by default, as in RTAB-Map's odometry, only the newest keyframe's pose moves, with the
   points it observes).
6. The pose covariance comes from the inliers' 3-D residuals, the covariance of the motion
   since the previous frame from the refinement's Gauss-Newton system (:mod:`.covariance`).

A frame that cannot be registered (too few keypoints, matches or inliers, or a pose implausibly
far from the prediction) is reported ``lost``:
its pose is the last good pose, its covariance ``lost_variance`` on every axis, and the map is
rebuilt from it when it has enough keypoints with depth (re-initialisation); the estimate never
jumps without a flag.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from vinenav.geometry import inverse_poses
from vinenav.odometry.visual.bundle_adjustment import (
    BundleProblem,
    MotionPrior,
    bundle_adjust,
    pose_linearisation,
    refine_pose,
)
from vinenav.odometry.visual.camera import PinholeCamera
from vinenav.odometry.visual.covariance import motion_covariance, registration_covariance
from vinenav.odometry.visual.features import FeatureExtractor
from vinenav.odometry.visual.frame_points import FramePoints, frame_points, unrolled
from vinenav.odometry.visual.inputs import RgbdFrame
from vinenav.odometry.visual.local_map import Keyframe, LocalMap
from vinenav.odometry.visual.matching import Matches, guided_matches
from vinenav.odometry.visual.options import VoOptions
from vinenav.odometry.visual.rolling_shutter import (
    ReadoutEstimator,
    readout_derivative,
    readout_evidence,
)

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]
_IDENTITY_K = np.eye(3)
MAD_TO_SIGMA = 1.4826
MIN_PIXEL_SIGMA = 0.05


class TrackStatus(StrEnum):
    """Outcome of one frame."""

    INITIALISED = "initialised"
    TRACKED = "tracked"
    LOST = "lost"


@dataclass(frozen=True, eq=False)
class TrackResult:
    """What the tracker made of one frame.

    Attributes:
        frame_index: position of the frame in the stream.
        stamp_s: the frame's stamp, seconds.
        T_odom_cam: (4, 4) camera (optical frame) pose in the odometry frame.
        covariance: (6, 6) covariance of x y z (m²) and roll pitch yaw (rad²), camera frame.
        motion_covariance: (6, 6) covariance of the frame's registration to the map (same
            axes): the uncertainty of its motion since the previous frame, whose map it
            shares, from the motion-only problem at its solution (:func:`.motion_covariance`).
        status: initialised, tracked or lost.
        reason: why a frame was lost (empty otherwise).
        reinitialised: the map was rebuilt from this frame.
        keyframe: the frame became a keyframe.
        n_features: keypoints detected (with valid depth).
        n_matches: map points matched to them.
        n_inliers: PnP inliers.
        map_size: map points after the frame.
        readout: rolling-shutter readout used for the frame (fraction of the frame interval).
        timings_ms: milliseconds per stage (features, matching, pnp, ba, total).
    """

    frame_index: int
    stamp_s: float
    T_odom_cam: Array
    covariance: Array
    motion_covariance: Array
    status: TrackStatus
    reason: str = ""
    reinitialised: bool = False
    keyframe: bool = False
    n_features: int = 0
    n_matches: int = 0
    n_inliers: int = 0
    map_size: int = 0
    readout: float = 0.0
    timings_ms: dict[str, float] = field(default_factory=dict)


def _pose_from_rvec(rvec: NDArray[Any], tvec: NDArray[Any]) -> Array:
    """``T_odom_cam`` from OpenCV's ``T_cam_odom`` as a rotation vector and translation."""
    T_cam_odom = np.eye(4)
    T_cam_odom[:3, :3] = cv2.Rodrigues(rvec)[0]
    T_cam_odom[:3, 3] = tvec.ravel()
    return np.asarray(inverse_poses(T_cam_odom), dtype=np.float64)


class FrameToMapTracker:
    """Stateful visual odometry over a stream of :class:`RgbdFrame` s of one camera."""

    def __init__(self, camera: PinholeCamera, options: VoOptions | None = None) -> None:
        self.camera = camera
        self.options = options or VoOptions()
        self.extractor = FeatureExtractor(self.options)
        self.map = LocalMap(self.options.max_map_points, self.options.ba_window)
        self._pose = np.eye(4)
        self._velocity = np.eye(4)
        self._velocity_known = False
        self._velocity_dt_s = 0.0
        self._stamp_s = 0.0
        self._prior: MotionPrior | None = None
        self._index = -1
        self.readout = ReadoutEstimator(initial=self.options.rolling_shutter_readout)

    def track(self, frame: RgbdFrame) -> TrackResult:
        """Register ``frame`` against the local map and return its pose (a new result object)."""
        self._index += 1
        opts = self.options
        clock = time.perf_counter()
        timings: dict[str, float] = {}
        detected = frame_points(frame, self.extractor, self.camera, self.options)
        readout = self.readout.readout
        step = self._predicted_step(frame.stamp_s - self._stamp_s)
        data = unrolled(detected, self.camera, readout, step[:3, :3])
        timings["features"] = _lap(clock)
        n_feat = len(data.features)
        if len(self.map) == 0:
            return self._initialise(frame, data, timings, clock, lost_reason="")
        # 2-3. Predict, project, match.
        start = time.perf_counter()
        T_pred = self._pose @ step
        T_cam_odom = inverse_poses(T_pred)
        self._prior = None
        matches = self._match(data, T_cam_odom, opts.window_px, frame.gray.shape[:2])
        timings["matching"] = _lap(start)
        if len(matches) < opts.min_inliers:
            return self._lose(frame, data, timings, clock, "few matches", len(matches), 0)
        # 4. RANSAC PnP, Levenberg-Marquardt on its inliers, the inliers re-selected with the
        # refined pose, LM again. All on undistorted normalised coordinates (camera matrix I),
        # the threshold scaled by f.
        start = time.perf_counter()
        object_pts = self.map.points_xyz[matches.map_rows]
        image_pts = data.xy_norm[matches.feature_rows]
        rvec0 = cv2.Rodrigues(T_cam_odom[:3, :3])[0]
        tvec0 = T_cam_odom[:3, 3].reshape(3, 1).copy()
        ok, rvec, tvec, inliers = cv2.solvePnPRansac(
            object_pts,
            image_pts,
            _IDENTITY_K,
            None,
            rvec0,
            tvec0,
            useExtrinsicGuess=True,
            iterationsCount=opts.pnp_iterations,
            reprojectionError=opts.pnp_reprojection_px / self.camera.focal_px,
            confidence=0.99,
            flags=cv2.SOLVEPNP_EPNP,
        )
        if ok and inliers is not None and inliers.size >= 4:
            # Refine on RANSAC's inliers, then take as inliers every match the refined pose
            # reprojects within the threshold (recovers those a short RANSAC missed).
            inl = inliers.ravel()
            rvec, tvec = cv2.solvePnPRefineLM(
                object_pts[inl], image_pts[inl], _IDENTITY_K, None, rvec, tvec
            )
            inl = self._reprojected_within(object_pts, image_pts, rvec, tvec)
        else:
            inl = np.zeros(0, dtype=np.intp)
        n_inl = int(inl.size)
        if not ok or n_inl < opts.min_inliers:
            timings["pnp"] = _lap(start)
            return self._lose(frame, data, timings, clock, "few inliers", len(matches), n_inl)
        rvec, tvec = cv2.solvePnPRefineLM(
            object_pts[inl], image_pts[inl], _IDENTITY_K, None, rvec, tvec
        )
        pixel_sigma = self._pixel_sigma(object_pts[inl], image_pts[inl], rvec, tvec)
        self._prior = self._motion_prior(T_cam_odom, frame.stamp_s - self._stamp_s, pixel_sigma)
        feat_rows = matches.feature_rows[inl]
        map_rows = matches.map_rows[inl]
        inlier_ids = self.map.ids[map_rows]
        T_new = self._refine_with_depth(_pose_from_rvec(rvec, tvec), data, feat_rows, map_rows)
        if opts.rematch_window_px > 0.0:
            again = self._rematch(T_new, data, frame.gray.shape[:2])
            if again[0].size > feat_rows.size:
                feat_rows, map_rows, pixel_sigma = again
                self._prior = self._motion_prior(
                    T_cam_odom, frame.stamp_s - self._stamp_s, pixel_sigma
                )
                T_new = self._refine_with_depth(T_new, data, feat_rows, map_rows)
                inlier_ids = self.map.ids[map_rows]
                n_inl = int(feat_rows.size)
        R_step = (inverse_poses(self._pose) @ T_new)[:3, :3]
        if readout or opts.estimate_readout:
            # Unroll again with this frame's own rotation, then refine once more.
            data = unrolled(detected, self.camera, readout, R_step)
            T_new = self._refine_with_depth(T_new, data, feat_rows, map_rows)
        timings["pnp"] = _lap(start)
        jump = inverse_poses(T_pred) @ T_new
        jump_rad = float(np.linalg.norm(Rotation.from_matrix(jump[:3, :3]).as_rotvec()))
        if np.linalg.norm(jump[:3, 3]) > opts.max_jump_m or jump_rad > opts.max_jump_rad:
            return self._lose(
                frame, data, timings, clock, "implausible motion", len(matches), n_inl
            )
        if opts.estimate_readout:
            self._add_readout_evidence(T_new, data, R_step, feat_rows, map_rows, readout)
        motion_cov = self._motion_covariance(T_new, data, feat_rows, map_rows)
        # 5. Keyframe: new points and local bundle adjustment.
        start = time.perf_counter()
        keyframe = n_inl < opts.keyframe_ratio * max(n_feat, 1)
        if keyframe:
            T_new = self._add_keyframe(data, T_new, feat_rows, map_rows)
        else:
            self.map.mark_seen(map_rows, self._index)
            self.map.prune(map_rows)
        timings["ba"] = _lap(start)
        # 6. Covariance from the inliers' 3-D residuals.
        T_cam_new = inverse_poses(T_new)
        current_rows = self.map.rows_of(inlier_ids)
        still = current_rows >= 0
        predicted = self.map.points_xyz[current_rows[still]]
        predicted_cam = predicted @ T_cam_new[:3, :3].T + T_cam_new[:3, 3]
        cov = registration_covariance(
            predicted_cam, data.points_cam[feat_rows[still]], opts.min_variance, opts.lost_variance
        )
        self._velocity = inverse_poses(self._pose) @ T_new
        self._velocity_known = True
        self._velocity_dt_s = frame.stamp_s - self._stamp_s
        self._pose = T_new
        self._stamp_s = frame.stamp_s
        timings["total"] = _lap(clock)
        return TrackResult(
            self._index,
            frame.stamp_s,
            T_new.copy(),
            cov,
            motion_cov,
            TrackStatus.TRACKED,
            keyframe=keyframe,
            n_features=n_feat,
            n_matches=len(matches),
            n_inliers=n_inl,
            map_size=len(self.map),
            readout=readout,
            timings_ms=timings,
        )

    # --- steps -----------------------------------------------------------------------------

    def _predicted_step(self, dt_s: float) -> Array:
        """The constant-velocity motion ``T_prev⁻¹ T_k`` (4, 4) over ``dt_s`` seconds since the
        last registered pose: the last registered motion scaled from its own interval to
        ``dt_s`` (rotation vector and translation alike, first order), so a gap left by a lost
        frame or a dropped image is predicted over its real length; identity while the velocity
        is unknown."""
        if not self._velocity_known:
            return np.eye(4)
        if self._velocity_dt_s <= 0.0 or dt_s <= 0.0:
            return self._velocity
        scale = dt_s / self._velocity_dt_s
        step = np.eye(4)
        step[:3, :3] = cv2.Rodrigues(cv2.Rodrigues(self._velocity[:3, :3])[0] * scale)[0]
        step[:3, 3] = self._velocity[:3, 3] * scale
        return step

    def _match(
        self, data: FramePoints, T_cam_odom: Array, window_px: float, shape: tuple[int, ...]
    ) -> Matches:
        """Map points projected with ``T_cam_odom``, matched to keypoints within ``window_px``."""
        opts = self.options
        pts_cam = self.map.points_xyz @ T_cam_odom[:3, :3].T + T_cam_odom[:3, 3]
        uv, front = self.camera.project(pts_cam)
        h, w = shape
        visible = (
            front
            & (uv[:, 0] > -window_px)
            & (uv[:, 0] < w + window_px)
            & (uv[:, 1] > -window_px)
            & (uv[:, 1] < h + window_px)
        )
        rows = np.flatnonzero(visible)
        descriptors = self.map.descriptors
        return guided_matches(
            data.features.uv,
            data.features.descriptors,
            uv[rows],
            rows,
            descriptors if descriptors is not None else data.features.descriptors[:0],
            binary=self.extractor.is_binary,
            window_px=window_px,
            nndr=opts.nndr,
            max_distance=float(opts.max_hamming) if self.extractor.is_binary else None,
        )

    def _rematch(
        self, T_odom_cam: Array, data: FramePoints, shape: tuple[int, ...]
    ) -> tuple[IntArray, IntArray, float]:
        """The map matched again around its projections with the registered pose ``T_odom_cam``
        (within ``rematch_window_px``, where far fewer candidates compete in the NNDR test than
        in the prediction's wide window); every match the pose reprojects within the PnP
        threshold is an inlier. Returns the inliers' keypoint rows, their map rows and their
        robust pixel noise (:meth:`_pixel_sigma`; 0 without inliers)."""
        T_cam = inverse_poses(T_odom_cam)
        again = self._match(data, T_cam, self.options.rematch_window_px, shape)
        object_pts = self.map.points_xyz[again.map_rows]
        image_pts = data.xy_norm[again.feature_rows]
        rvec = cv2.Rodrigues(T_cam[:3, :3])[0]
        tvec = T_cam[:3, 3].reshape(3, 1).copy()
        inl = self._reprojected_within(object_pts, image_pts, rvec, tvec)
        if inl.size == 0:
            return inl, inl, 0.0
        pixel_sigma = self._pixel_sigma(object_pts[inl], image_pts[inl], rvec, tvec)
        return again.feature_rows[inl], again.map_rows[inl], pixel_sigma

    def _reprojected_within(
        self, object_pts: Array, image_pts: Array, rvec: NDArray[Any], tvec: NDArray[Any]
    ) -> IntArray:
        """Rows of the matches that ``(rvec, tvec)`` reprojects within the PnP threshold."""
        R = cv2.Rodrigues(rvec)[0]
        pc = object_pts @ R.T + tvec.ravel()
        z = np.maximum(pc[:, 2], 1e-6)
        err = np.hypot(pc[:, 0] / z - image_pts[:, 0], pc[:, 1] / z - image_pts[:, 1])
        limit = self.options.pnp_reprojection_px / self.camera.focal_px
        return np.flatnonzero((pc[:, 2] > 0.0) & (err <= limit)).astype(np.intp)

    def _refine_with_depth(
        self, T_odom_cam: Array, data: FramePoints, feat_rows: IntArray, map_rows: IntArray
    ) -> Array:
        """Motion-only adjustment on the inliers with the current depth as disparity residuals."""
        if self.options.ba_baseline_m <= 0.0:
            return T_odom_cam
        T_cam_odom = refine_pose(
            inverse_poses(T_odom_cam),
            self.map.points_xyz[map_rows],
            data.xy_norm[feat_rows],
            1.0 / data.depth_m[feat_rows],
            self.camera.focal_px,
            baseline_m=self.options.ba_baseline_m,
            huber_px=self.options.ba_huber_px,
            max_iterations=self.options.ba_iterations,
            prior=self._prior,
        )
        return np.asarray(inverse_poses(T_cam_odom), dtype=np.float64)

    def _pixel_sigma(
        self, object_pts: Array, image_pts: Array, rvec: NDArray[Any], tvec: NDArray[Any]
    ) -> float:
        """Robust standard deviation (pixels, per image axis) of the inliers' reprojection
        residuals: 1.4826 · their median absolute value, floored at 0.05 px."""
        R = cv2.Rodrigues(rvec)[0]
        pc = object_pts @ R.T + tvec.ravel()
        err = pc[:, :2] / np.maximum(pc[:, 2:3], 1e-6) - image_pts
        mad = float(np.median(np.abs(err))) * self.camera.focal_px
        return max(MAD_TO_SIGMA * mad, MIN_PIXEL_SIGMA)

    def _motion_prior(
        self, T_cam_odom_pred: Array, dt_s: float, pixel_sigma: float
    ) -> MotionPrior | None:
        """The constant-velocity prior on this frame's pose (``None`` when it is switched off or
        the velocity is unknown, right after an initialisation). Its deviations are divided by
        the frame's pixel noise ``pixel_sigma``: the residuals it is weighed against are in
        pixels, so the prior keeps its meaning (a deviation of ``a · dt²`` weighs as much as a
        one-sigma reprojection residual) on sharp and on blurred images alike."""
        opts = self.options
        accel, angular = opts.motion_prior_accel_m_s2, opts.motion_prior_angular_accel_rad_s2
        if not self._velocity_known or dt_s <= 0.0 or (accel <= 0.0 and angular <= 0.0):
            return None
        loose = 1e6  # a part without a prior: a deviation that weighs nothing
        sigma_m = accel * dt_s * dt_s if accel > 0.0 else loose
        sigma_rad = angular * dt_s * dt_s if angular > 0.0 else loose
        return MotionPrior(T_cam_odom_pred, sigma_rad / pixel_sigma, sigma_m / pixel_sigma)

    def _motion_covariance(
        self, T_odom_cam: Array, data: FramePoints, feat_rows: IntArray, map_rows: IntArray
    ) -> Array:
        """Covariance of the frame's registration from its inliers (no motion prior in it)."""
        J, res, weights = pose_linearisation(
            inverse_poses(T_odom_cam),
            self.map.points_xyz[map_rows],
            data.xy_norm[feat_rows],
            1.0 / data.depth_m[feat_rows],
            self.camera.focal_px,
            baseline_m=self.options.ba_baseline_m,
            huber_px=self.options.ba_huber_px,
        )
        return motion_covariance(J, res, weights, self.options.lost_variance)

    def _add_readout_evidence(
        self,
        T_odom_cam: Array,
        data: FramePoints,
        R_step: Array,
        feat_rows: IntArray,
        map_rows: IntArray,
        readout_used: float,
    ) -> None:
        """Pool this frame's evidence on the rolling-shutter readout (:mod:`.rolling_shutter`)."""
        step, information = readout_evidence(
            inverse_poses(T_odom_cam),
            self.map.points_xyz[map_rows],
            data.xy_norm[feat_rows],
            1.0 / data.depth_m[feat_rows],
            readout_derivative(data, R_step)[feat_rows],
            self.camera.focal_px,
            baseline_m=self.options.ba_baseline_m,
            huber_px=self.options.ba_huber_px,
        )
        self.readout.add(readout_used, step, information)

    def _initialise(
        self,
        frame: RgbdFrame,
        data: FramePoints,
        timings: dict[str, float],
        clock: float,
        lost_reason: str,
        n_matches: int = 0,
        n_inliers: int = 0,
    ) -> TrackResult:
        """Build a new map from ``data`` at the current pose (first frame or after a loss)."""
        opts = self.options
        lost = bool(lost_reason) or self._index > 0
        enough = len(data.features) >= opts.min_inliers
        reason = lost_reason or ("" if enough else "few features")
        if enough:
            self.map.clear()
            world = data.points_cam @ self._pose[:3, :3].T + self._pose[:3, 3]
            ids = self.map.add_points(world, data.features.descriptors, self._index)
            self.map.add_keyframe(
                Keyframe(self._index, self._pose.copy(), ids, data.xy_norm, data.depth_m)
            )
        self._velocity = np.eye(4)
        self._velocity_known = False
        if enough:  # the held pose now stands for this frame; otherwise for the last tracked one
            self._stamp_s = frame.stamp_s
        timings["total"] = _lap(clock)
        if lost or not enough:
            status, variance = TrackStatus.LOST, opts.lost_variance
            reason = reason or "re-initialised"
        else:
            status, variance = TrackStatus.INITIALISED, opts.min_variance
        return TrackResult(
            self._index,
            frame.stamp_s,
            self._pose.copy(),
            np.eye(6) * variance,
            np.eye(6) * opts.lost_variance,
            status,
            reason=reason,
            reinitialised=enough,
            keyframe=enough,
            n_features=len(data.features),
            n_matches=n_matches,
            n_inliers=n_inliers,
            map_size=len(self.map),
            timings_ms=timings,
        )

    def _lose(
        self,
        frame: RgbdFrame,
        data: FramePoints,
        timings: dict[str, float],
        clock: float,
        reason: str,
        n_matches: int,
        n_inliers: int,
    ) -> TrackResult:
        """A frame that could not be registered: hold the pose, flag it, re-initialise."""
        if len(data.features) < self.options.min_inliers:
            reason = "few features"
        return self._initialise(frame, data, timings, clock, reason, n_matches, n_inliers)

    def _add_keyframe(
        self, data: FramePoints, T_new: Array, feat_rows: IntArray, map_rows: IntArray
    ) -> Array:
        """Add the frame as a keyframe, extend the map, bundle-adjust; return the adjusted pose."""
        opts = self.options
        unmatched = np.ones(len(data.features), dtype=bool)
        unmatched[feat_rows] = False
        new_rows = np.flatnonzero(unmatched)
        world = data.points_cam[new_rows] @ T_new[:3, :3].T + T_new[:3, 3]
        new_ids = self.map.add_points(world, data.features.descriptors[new_rows], self._index)
        old_ids = self.map.ids[map_rows]
        obs_rows = np.concatenate((feat_rows, new_rows))
        self.map.add_keyframe(
            Keyframe(
                self._index,
                T_new.copy(),
                np.concatenate((old_ids, new_ids)),
                data.xy_norm[obs_rows],
                data.depth_m[obs_rows],
            )
        )
        self.map.mark_seen(map_rows, self._index)
        if opts.ba_window >= 2 and len(self.map.keyframes) >= 2:
            T_adjusted = self._bundle_adjust(T_new)
            # The new points (observed by this keyframe alone, so not in the adjustment) were
            # placed with the pose before it: they move with the keyframe.
            moved = T_adjusted @ inverse_poses(T_new)
            self.map.set_points(new_ids, world @ moved[:3, :3].T + moved[:3, 3])
            T_new = T_adjusted
        protected = self.map.rows_of(np.concatenate((old_ids, new_ids)))
        self.map.prune(protected[protected >= 0])
        return T_new

    def _bundle_adjust(self, T_new: Array) -> Array:
        """Adjust the keyframe window and the points two or more of its keyframes observe.

        When only the newest keyframe moves (``ba_fix_past``), points it does not observe are
        decoupled from it and are left out.
        """
        keyframes = list(self.map.keyframes)
        ids = np.concatenate([kf.point_ids for kf in keyframes])
        seen_now = (
            np.isin(ids, keyframes[-1].point_ids)
            if self.options.ba_fix_past
            else np.ones(ids.size, dtype=bool)
        )
        pose_idx = np.concatenate(
            [np.full(kf.point_ids.size, i, dtype=np.intp) for i, kf in enumerate(keyframes)]
        )
        xy = np.concatenate([kf.xy_norm for kf in keyframes])
        depth = np.concatenate([kf.depth_m for kf in keyframes])
        rows = self.map.rows_of(ids)
        alive = (rows >= 0) & seen_now
        unique_ids, inverse, counts = np.unique(ids[alive], return_inverse=True, return_counts=True)
        shared = counts[inverse] >= 2
        if not np.any(shared):
            return T_new
        sel_ids = unique_ids[counts >= 2]
        point_index = np.searchsorted(sel_ids, ids[alive][shared])
        problem = BundleProblem(
            T_cam_odom=inverse_poses(np.stack([kf.T_odom_cam for kf in keyframes])),
            points_xyz=self.map.points_xyz[self.map.rows_of(sel_ids)],
            pose_index=pose_idx[alive][shared],
            point_index=point_index.astype(np.intp),
            xy_norm=xy[alive][shared],
            inv_depth=1.0 / depth[alive][shared],
        )
        result = bundle_adjust(
            problem,
            self.camera.focal_px,
            baseline_m=self.options.ba_baseline_m,
            huber_px=self.options.ba_huber_px,
            max_iterations=self.options.ba_iterations,
            n_fixed=len(keyframes) - 1 if self.options.ba_fix_past else 1,
            prior=self._prior,
        )
        self.map.set_points(sel_ids, result.points_xyz)
        poses = list(inverse_poses(result.T_cam_odom))
        self.map.replace_keyframe_poses(poses)
        return np.asarray(poses[-1], dtype=np.float64)


def _lap(start: float) -> float:
    """Milliseconds since ``start``."""
    return (time.perf_counter() - start) * 1e3
