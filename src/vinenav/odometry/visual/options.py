"""Settings of the visual odometry, with RTAB-Map's F2M defaults where it has one."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from vinenav.errors import InputError
from vinenav.recording import FRAMES, SIM_TOPICS


class FeatureType(StrEnum):
    """Detector + descriptor pairs; ``gftt-brief`` is RTAB-Map's default for odometry."""

    GFTT_BRIEF = "gftt-brief"
    GFTT_ORB = "gftt-orb"
    ORB = "orb"
    SIFT = "sift"
    AKAZE = "akaze"
    BRISK = "brisk"


@dataclass(frozen=True)
class VoOptions:
    """How the frame-to-map tracker works (pixels, metres, counts).

    Attributes:
        features: detector/descriptor pair.
        max_features: most keypoints kept per frame.
        gftt_quality: GFTT quality level (fraction of the best corner's min eigenvalue).
        gftt_min_distance_px: GFTT minimum distance between corners.
        subpixel_window_px: half window of the sub-pixel refinement of GFTT corners (0: off).
        min_depth_m, max_depth_m: depth range a keypoint must have to be used. The far limit is
            the D435's range: a nearer cut biases the scale, because a noisy depth survives it
            more often when it reads short (on the simulated rows, whose depth noise is
            0.01 z² m, a 4 m cut made the odometry 0.3 % short, 10 m 0.06 %).
        depth_noise_per_m2: the depth sensor's noise ``k`` in σ = k·z² (metres); a keypoint's
            depth is the mean of the depths of its 3x3 neighbourhood within 3 σ of their median
            (0: the single pixel's depth). The default 0.01 is a D435 at its datasheet's 2 % at
            2 m (and the simulator's camera); a Kinect v1 is about 0.0019 (Nguyen et al. 2012).
            On the simulated rows the smoothing cut RE(1 m) from 0.56-0.68 % to 0.38-0.44 %.
        max_map_points: size limit of the local map.
        window_px: radius around a map point's predicted pixel in which matches are searched.
        rematch_window_px: radius of a second search around the map points' projections with
            the registered pose (0: none). In the prediction's wide window a keypoint has tens
            of candidates, near-duplicate map points among them, and the NNDR test rejects many
            true matches; the narrow search finds them and the pose is refined on the larger
            inlier set. 4 px (twice the PnP threshold) was chosen on TUM fr1_rpy dev frames
            0-149 among 3, 4, 6, 8 and 15 px (mean over runs starting at frames 0, 30, 60, 90:
            RPE(1 frame) 3.6 -> 3.1 mm, length / true 1.51 -> 1.34, ATE unchanged within the
            runs' scatter).
        nndr: nearest-neighbour distance ratio (best / second best) a match must stay under.
        max_hamming: largest Hamming distance (bits) of a binary-descriptor match.
        pnp_reprojection_px: RANSAC PnP inlier threshold.
        pnp_iterations: most RANSAC iterations (EPnP hypotheses). The hypothesis only seeds
            the inlier set: after a refinement every match within the threshold is an inlier,
            so more iterations bought no clear accuracy on the simulated rows and cost about
            3.5 ms per hundred on TUM's ~540 matches a frame.
        min_inliers: fewest PnP inliers for a frame to count as tracked.
        keyframe_ratio: a frame becomes a keyframe when inliers / features fall below this.
        ba_window: keyframes in the local bundle adjustment (0 disables it).
        ba_iterations: most Levenberg-Marquardt iterations (rejected steps included) of one
            bundle adjustment and of the per-frame refinement; 3 kept the accuracy of 5 on the
            simulated rows at 1 ms less a keyframe.
        ba_fix_past: hold every keyframe but the newest (RTAB-Map's odometry BA); otherwise only
            the oldest is held.
        ba_huber_px: Huber loss scale of the bundle adjustment, pixels.
        ba_baseline_m: virtual stereo baseline turning depth into a disparity residual
            ``f · b · (1/z − 1/z_obs)`` pixels (in the per-frame refinement and the bundle
            adjustment); 0.5 m makes 1 cm of depth error at 1.5 m weigh about 1.2 px, which
            trusts depth more than the 7.5 cm of a Kinect would because blurred corners are
            located to a few pixels only. 0 disables the depth residual of the refinement.
        motion_prior_accel_m_s2, motion_prior_angular_accel_rad_s2: standard deviations of the
            acceleration and angular acceleration that the constant-velocity prediction ignores;
            each frame's pose gets a Gaussian prior about the prediction with deviations
            ``a · dt²`` (metres, radians) that weigh as much as one-sigma reprojection residuals
            (the frame's own robust pixel noise), 0: no prior on that part. The translational
            0.35 m/s² was tuned on TUM fr1_rpy dev frames 0-149 (0.15-1.5 tried; RPE(1 frame)
            8.4 mm without the prior, 3.9-4.2 mm for 0.15-0.7, 5.4 mm at 1.5); the rotation
            stays free, as the images fix it well (an angular prior changed nothing there).
        max_jump_m, max_jump_rad: largest distance of the registered pose from the predicted
            one; a farther registration is rejected (the frame is lost, never a silent jump).
        lost_variance: variance (m², rad²) put on every axis of a lost frame's covariance.
        min_variance: floor of the estimated variances (m², rad²).
        rolling_shutter_readout: time from the first to the last image row as a fraction of the
            frame interval (0: global shutter); with ``estimate_readout`` the starting value.
        estimate_readout: estimate the readout online from the tracked frames
            (:mod:`.rolling_shutter`), for a camera whose readout is not known.
    """

    features: FeatureType = FeatureType.GFTT_BRIEF
    max_features: int = 1000
    gftt_quality: float = 0.001
    gftt_min_distance_px: float = 7.0
    subpixel_window_px: int = 0
    min_depth_m: float = 0.1
    max_depth_m: float = 10.0
    depth_noise_per_m2: float = 0.01
    max_map_points: int = 2000
    window_px: float = 40.0
    rematch_window_px: float = 4.0  # chosen on TUM fr1_rpy dev frames 0-149
    nndr: float = 0.8
    max_hamming: int = 80
    pnp_reprojection_px: float = 2.0
    pnp_iterations: int = 30
    min_inliers: int = 20
    keyframe_ratio: float = 0.3
    ba_window: int = 10
    ba_iterations: int = 3
    ba_fix_past: bool = True
    ba_huber_px: float = 2.0
    ba_baseline_m: float = 0.5
    motion_prior_accel_m_s2: float = 0.35  # tuned on TUM fr1_rpy dev frames 0-149
    motion_prior_angular_accel_rad_s2: float = 0.0
    max_jump_m: float = 0.5
    max_jump_rad: float = 0.5
    lost_variance: float = 9999.0
    min_variance: float = 1e-6
    rolling_shutter_readout: float = 0.0
    estimate_readout: bool = False

    def __post_init__(self) -> None:
        checks = {
            "max_features": self.max_features >= 1,
            "max_map_points": self.max_map_points >= 1,
            "window_px": self.window_px > 0.0,
            "rematch_window_px": self.rematch_window_px >= 0.0,
            "nndr": 0.0 < self.nndr <= 1.0,
            "pnp_reprojection_px": self.pnp_reprojection_px > 0.0,
            "min_inliers": self.min_inliers >= 4,
            "keyframe_ratio": 0.0 <= self.keyframe_ratio <= 1.0,
            "ba_window": self.ba_window >= 0,
            "depth range": 0.0 <= self.min_depth_m < self.max_depth_m,
            "depth_noise_per_m2": self.depth_noise_per_m2 >= 0.0,
            "rolling_shutter_readout": -1.0 <= self.rolling_shutter_readout <= 1.0,
        }
        for name, ok in checks.items():
            if not ok:
                raise InputError(f"visual odometry option {name} is out of range", field=name)


@dataclass(frozen=True)
class LiveVoConfig:
    """The visual odometry of ``vinenav node`` (``--vo-params``): its topics, frames and tracker.

    Attributes:
        rgb_topic, depth_topic, camera_info_topic: the colour image, the depth image registered
            to it (``16UC1`` mm or ``32FC1`` m) and the colour camera's CameraInfo.
        odom_frame, base_frame: frame ids of the odometry published (as ``vinenav vo``'s).
        camera_frame: the optical frame looked up from ``base_frame`` in the static transforms
            (empty: the colour images' frame id).
        max_pair_diff_s: largest colour/depth stamp difference of a frame, seconds.
        max_pending: frames that may wait while the worker tracks one; a full buffer drops its
            oldest frame. 4 (0.27 s at 15 fps) rides out the worker's stalls on a loaded machine
            (a 0.56 s one once dropped 7 frames of 46 with 2; at load average 7-10 on 2 cores).
        camera: ``fx fy cx cy`` (pixels) overriding CameraInfo (empty: from CameraInfo).
        distortion: plumb-bob ``k1 k2 t1 t2 k3`` going with ``camera``.
        options: the tracker's settings (``vinenav vo``'s defaults unless given).
    """

    rgb_topic: str = SIM_TOPICS.colour
    depth_topic: str = SIM_TOPICS.depth
    camera_info_topic: str = SIM_TOPICS.camera_info
    odom_frame: str = FRAMES.odom
    base_frame: str = FRAMES.base_link
    camera_frame: str = ""
    max_pair_diff_s: float = 0.02
    max_pending: int = 4
    camera: tuple[float, ...] = ()
    distortion: tuple[float, ...] = ()
    options: VoOptions = VoOptions()

    def __post_init__(self) -> None:
        if not self.max_pair_diff_s >= 0.0:
            raise InputError("max_pair_diff_s must be >= 0", field="max_pair_diff_s")
        if self.max_pending < 1:
            raise InputError("max_pending must be at least 1", field="max_pending")
        if self.camera and len(self.camera) != 4:
            raise InputError("camera takes fx fy cx cy", field="camera")
        if self.distortion and not self.camera:
            raise InputError("distortion needs camera", field="distortion")
